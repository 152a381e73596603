"""The surrogate's heat model against the thermal DFN, per cooling setting: the 0.3-K goal.

For each ambient and heat-transfer coefficient, :func:`identify_heat_model` fits the
heat balance on :func:`heat_identification_profile`; :func:`validate_heat_model` then
predicts the temperature of the validation profile (the back-off's error range) and of
:func:`heat_heldout_profile` (used for no fitting or selection), on the voltage of the
surrogates at :data:`VOLTAGE_GRID_C` (:func:`voltage_rows`) and on the DFN's own voltage.

    python benchmarks/heat_model.py [--ambient 10 25 40] [--h 5 10 50]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.thermal import LumpedThermal
from agecharge_edu.surrogate.heat_model import (
    VOLTAGE_GRID_C,
    heat_heldout_profile,
    heat_identification_profile,
    identify_heat_model,
    validate_heat_model,
)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ambient", type=float, nargs="+", default=[10.0, 25.0, 40.0])
    parser.add_argument("--h", type=float, nargs="+", default=[5.0, 10.0, 50.0])
    args = parser.parse_args()
    soc0, fitting = heat_identification_profile(DFN())
    print(
        f"fitted on a {fitting.size} s staircase from SOC {soc0:g} (levels up to "
        f"{fitting.max():.2f} A); voltage rows at {VOLTAGE_GRID_C} °C"
    )
    print(
        f"{'ambient':>8} {'h':>5} {'G W/K':>8} {'hA W/K':>8} {'kappa':>7} {'tau_E s':>8} "
        f"{'profile':>10} {'rise K':>7} {'RMSE K':>7} {'(meas. V)':>9} {'over/under K':>13} {'s':>6}"
    )
    held_out = heat_heldout_profile(DFN())
    for ambient in args.ambient:
        for h in args.h:
            thermal = LumpedThermal(ambient_K=ambient + 273.15, h_W_m2K=h)
            start = time.perf_counter()
            model = identify_heat_model(thermal)
            for name, current in (("validation", None), ("held-out", held_out)):
                v = validate_heat_model(model, thermal, current)
                over, under = v.error_range()["temperature_K"]
                print(
                    f"{ambient:8.0f} {h:5.0f} {model.conductance_W_K:8.5f} "
                    f"{thermal.conductance_W_K:8.5f} {model.storage_J_A2:7.3f} "
                    f"{model.storage_time_s:8.0f} {name:>10} {np.ptp(v.dfn_K):7.1f} "
                    f"{v.rmse_K:7.3f} {v.rmse_measured_voltage_K:9.3f} "
                    f"{over:6.2f}/{under:5.2f} {time.perf_counter() - start:6.1f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
