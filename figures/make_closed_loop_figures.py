"""Regenerate the closed-loop figures of issue 5: Figs. 5-8 at 67 min and their table.

    python figures/make_closed_loop_figures.py      (about 3 minutes on 2 cores)

Writes ``fig5-closed-loop-soc.png``, ``fig6-closed-loop-voltage.png``,
``fig7-current-profiles.png``, ``fig8-current-profiles-1C.png`` and
``charges-67min.csv`` next to this file, and prints the table. ``agecharge-edu
reproduce`` will take this over.
"""

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from agecharge_edu import DFN, plotting  # noqa: E402
from agecharge_edu.experiments import charge_table, current_profiles, protocol_charge  # noqa: E402
from agecharge_edu.mpc import ChargingProblem  # noqa: E402
from agecharge_edu.surrogate import identify  # noqa: E402

OUT = pathlib.Path(__file__).parent


def save(fig, name):
    fig.savefig(OUT / name, dpi=120)
    plt.close(fig)


def main():
    plant = DFN()
    surrogate = identify(plant)
    one_c = plant.cell.nominal_capacity_Ah
    free = current_profiles(plant, surrogate)
    capped = current_profiles(plant, surrogate, i_max_A=one_c)
    cccv = protocol_charge(plant, ChargingProblem(67 * 60.0), "cccv")
    mscc = protocol_charge(plant, ChargingProblem(67 * 60.0), "mscc")
    cccv_capped = protocol_charge(plant, ChargingProblem(67 * 60.0, i_max_A=one_c), "cccv")
    ax = plotting.plot_current_profiles([cccv] + free, one_c, title="Fig. 7: 67 min, I >= 0")
    save(ax.figure, "fig7-current-profiles.png")
    ax = plotting.plot_current_profiles(
        [cccv_capped] + capped, one_c, title="Fig. 8: 67 min, 0 <= I <= 1C"
    )
    save(ax.figure, "fig8-current-profiles-1C.png")
    for quantity, name in (
        ("soc", "fig5-closed-loop-soc.png"),
        ("voltage", "fig6-closed-loop-voltage.png"),
    ):
        axes = plotting.plot_estimates(free[1:] + [free[0]], quantity)
        save(axes[0].figure, name)
    table = charge_table([cccv, mscc] + free + [cccv_capped] + capped, plant.capacity_Ah)
    tmp = OUT / "charges-67min.csv.tmp"
    table.to_csv(tmp, index=False)
    tmp.replace(OUT / "charges-67min.csv")
    pd.set_option("display.width", 250)
    print(table.round(5).to_string())
    for res in free + capped:
        if res.strategy == "closed-loop":
            print(
                f"{res.label}, i_max {res.problem.i_max_A}: SOC RMSE {res.soc_rmse:.4f}, "
                f"V RMSE {1e3 * res.voltage_rmse:.2f} mV, median plan "
                f"{1e3 * np.median(res.plan_times_s):.0f} ms, fallbacks {res.fallbacks}"
            )


if __name__ == "__main__":
    main()
