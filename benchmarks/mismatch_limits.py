"""The numbers behind lecture 08's verdicts on the closed loop's limits under mismatch.

1. Can anyone charge the cell at 10 °C to SOC 0.9 within the bounds? The offline DFN
   optimum on the 10 °C DFN itself, at 60 and 90 min (its violations say no at 60).
2. The plating margin's factor, tuned on the 20 °C cell only: the 90th percentile of
   ``-e_eta2 / e_V`` (the surrogate's errors against the DFN along the 60-min closed
   loop) over the seconds within 10 mV of the plating bound with ``e_V > 1 mV``.
3. What each margin does at 20 °C (tuned on) and 10 °C (held out), 60 and 90 min:
   none, the inter-sample dip alone, and the default (dip and the factor).
4. How the 10 °C, 90-min plating depends on the plan grid (50 and 100 intervals).

    python benchmarks/mismatch_limits.py
"""

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.ageing import cell_at_temperature
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.thermal import thermal_surrogate


def plating_mV(res):
    return 1e3 * max(0.0, -0.4 - float(np.min(res.trajectory.eta2)))


def over_mV(res):
    return 1e3 * max(0.0, float(np.max(res.trajectory.voltage)) - 4.2)


def main():
    cold = DFN(cell_at_temperature(283.15))
    print("1. offline DFN optimum at 10 °C")
    for t in (60.0, 90.0):
        r = charge("offline-dfn", cold, ChargingProblem.from_minutes(t))
        print(
            f"   {t:g} min: SOC {r.final_soc:.4f}, {over_mV(r):.1f} mV over 4.2 V, "
            f"{plating_mV(r):.1f} mV of plating ({r.status[:40]})"
        )

    print("2. the plating margin's factor, from the 20 °C cell's 60-min closed loop")
    warm = DFN(cell_at_temperature(293.15))
    res = charge("closed-loop", warm, ChargingProblem.from_minutes(60.0), plating_margin=0.0)
    traj = res.trajectory
    pred = thermal_surrogate().at(293.15).simulate(traj.current[1:], soc0=0.2)
    e_v, e_eta = traj.voltage - pred.voltage, traj.eta2 - pred.eta2
    near = (traj.eta2 < -0.39) & (e_v > 1e-3)
    print(
        f"   90th percentile of -e_eta2/e_V near the bound: "
        f"{np.percentile(-e_eta[near] / e_v[near], 90):.2f} ({near.sum()} seconds)"
    )

    print("3. the margins (final SOC, mV over 4.2 V, mV of plating, Q_l mAh)")
    margins = {
        "none": dict(intersample=False, plating_margin=0.0),
        "dip only": dict(plating_margin=0.0),
        "default": {},
    }
    for celsius in (20.0, 10.0):
        plant = DFN(cell_at_temperature(273.15 + celsius))
        for t in (60.0, 90.0):
            for name, kw in margins.items():
                r = charge("closed-loop", plant, ChargingProblem.from_minutes(t), **kw)
                print(
                    f"   {celsius:g} °C {t:g} min {name:8s}: {r.final_soc:.4f}, "
                    f"{over_mV(r):.1f}, {plating_mV(r):.2f}, {1e3 * r.q_loss_Ah:.4f}"
                )

    print("4. 10 °C, 90 min, by plan intervals")
    for n in (50, 100):
        r = charge("closed-loop", cold, ChargingProblem.from_minutes(90.0, n_intervals=n))
        print(f"   n = {n}: SOC {r.final_soc:.4f}, {plating_mV(r):.2f} mV of plating")


if __name__ == "__main__":
    main()
