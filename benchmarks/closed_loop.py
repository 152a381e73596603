"""What the closed loop must show, measured on the DFN's own trajectories.

1. Nominal cell: the closed loop's DFN loss against the offline surrogate plan's at
   every charge time of the sweep, both scenarios, every gamma; both must deliver SOC
   0.9 within 2e-3 and keep the bounds. With nothing wrong, feedback must not cost
   capacity (goal: at most 1 % above the offline plan).
2. Mismatch (lecture 08's route, :func:`agecharge_edu.studies.robustness.study`): the
   aged cell, 10 °C and 35 °C, a wrong initial SOC, and voltage noise with a current
   offset. The closed loop should deliver its charge where the offline plan cannot,
   and keep the bounds better.

The nominal charges go through the sweep runner and its cache (``$AGECHARGE_CACHE``),
so a run after ``agecharge-edu reproduce`` only computes the studies.

    python benchmarks/closed_loop.py [--runs N] [--jobs N]
"""

import argparse

import pandas as pd

from agecharge_edu.plant.ageing import PLANT_CELLS
from agecharge_edu.studies import robustness
from agecharge_edu.studies.sweep import GAMMAS, SCENARIOS, T_FINALS_MIN, cases, run_cases

COLUMNS = ["final_soc", "q_loss_mAh", "max_violation_voltage", "max_violation_eta2", "status"]


def nominal(jobs):
    case_list = cases(T_FINALS_MIN, tuple(SCENARIOS), ("offline-surrogate", "closed-loop"), GAMMAS)
    table = pd.DataFrame(run_cases(case_list, jobs=jobs, progress=False))
    table["q_loss_mAh"] = 1e3 * table["q_loss_Ah"]
    table["who"] = table["strategy"] + table["gamma"].map(lambda g: "" if pd.isna(g) else f" {g:g}")
    loss = table.pivot_table(index=["scenario", "t_final_min"], columns="who", values="q_loss_mAh")
    excess = pd.DataFrame(
        {
            f"gamma {g:g}": 100 * (loss[f"closed-loop {g:g}"] / loss["offline-surrogate"] - 1)
            for g in GAMMAS
        }
    )
    print("1. Nominal cell: closed-loop DFN loss above the offline plan's [%] (goal <= 1 %)")
    print(excess.round(2).to_string())
    print(f"   largest: {excess.max().max():+.2f} %, median {excess.stack().median():+.2f} %")
    soc = table.pivot_table(index=["scenario", "t_final_min"], columns="who", values="final_soc")
    print("   final SOC on the DFN, smallest and largest per strategy:")
    print(soc.agg(["min", "max"]).round(4).to_string())
    viol = table.groupby("who")[["max_violation_voltage", "max_violation_eta2"]].max()
    print("   worst DFN violation over the sweep [V]:")
    print((viol).round(4).to_string())
    bad = table[table["status"] != "ok"]
    print(f"   charges not delivered: {len(bad)}")
    for _, row in bad.iterrows():
        print(f"     {row['who']} {row['scenario']} {row['t_final_min']:g} min: {row['status']}")


def show(title, table, by):
    print(title)
    print(table[[*by, *COLUMNS]].round(4).to_string(index=False))


def mismatch(jobs, runs):
    everyone = ("closed loop", "offline", "cccv")

    def study(grid, chargers=everyone):
        return robustness.study(grid, (90.0,), chargers, jobs=jobs)

    cells = study(robustness.cases(tuple(PLANT_CELLS)))
    show("\n2a. Plant mismatch, 90 min", cells, ["cell", "who"])
    print(robustness.feedback_value(cells, "cell").to_string(index=False))
    guesses = study(robustness.cases(soc0_guesses=(0.1, 0.3, 0.35)))
    show("\n2b. Wrong initial SOC (the truth is 0.2), 90 min", guesses, ["soc0_guess", "who"])
    print(robustness.feedback_value(guesses, "soc0_guess").to_string(index=False))
    show("\n2c. Sensors: the references", study(robustness.cases()), ["who"])
    mc = robustness.cases(seeds=range(runs), voltage_noise_V=0.005, current_bias_A=0.05)
    loops = study(mc, ("closed loop",))
    print(robustness.summary(loops).to_string())
    print(
        f"    {len(loops)} closed loops with 5 mV voltage noise and a 0.05 A current offset: "
        f"final SOC {loops['final_soc'].min():.4f}-{loops['final_soc'].max():.4f}, "
        f"Q_l {loops['q_loss_mAh'].mean():.4f} +- {loops['q_loss_mAh'].std():.4f} mAh, "
        f"worst voltage violation {loops['max_violation_voltage'].max():.4f} V, "
        f"delivered {int((loops['status'] == 'ok').sum())}/{len(loops)}"
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10, help="Monte Carlo runs of the sensor study")
    ap.add_argument("--jobs", type=int, default=None)
    args = ap.parse_args()
    nominal(args.jobs)
    mismatch(args.jobs, args.runs)
