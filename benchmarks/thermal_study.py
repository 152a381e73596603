"""The thermal study (``studies.thermal``) printed row by row, and written as CSV.

Every strategy at every point: the loss at the target SOC on the thermal DFN, the final
SOC, the peak temperature, and the excursions past the voltage, plating and temperature
bounds; then each point's closed loop against the offline DFN optimum.

    python benchmarks/thermal_study.py [--minutes 60 90 120] [--ambient 10 25 40]
        [--cooling poor good] [--csv thermal.csv] [--jobs 2]
    python benchmarks/thermal_study.py --one 60 25 poor thermal   # one charge
"""

from __future__ import annotations

import argparse

from agecharge_edu.studies.thermal import (
    AMBIENTS_C,
    BOUND_READERS,
    COOLING,
    STRATEGIES,
    T_FINALS_MIN,
    TEMPERATURE_MAX_C,
    thermal_point,
    thermal_study,
)


def _print(row):
    if row["final_soc"] is None:  # the plant could not take the charge
        print(f"{row['t_final_min']:4.0f} {row['ambient_C']:4.0f} {row['cooling']:>5} "
              f"{row['strategy']:<12} {row['status']}", flush=True)  # fmt: skip
        return
    loss = row["q_loss_at_target_Ah"]
    loss = "   missed" if loss is None else f"{1e3 * loss:9.4f}"
    print(
        f"{row['t_final_min']:4.0f} {row['ambient_C']:4.0f} {row['cooling']:>5} "
        f"{row['strategy']:<12} {row['final_soc']:7.4f} {loss} {row['extension_s']:6.0f} "
        f"{row['peak_temperature_C']:6.2f} {row['over_temperature_K']:5.2f} "
        f"{row['over_voltage_mV']:6.2f} {row['plating_mV']:6.2f} {row['wall_time_s']:6.1f}"
        + ("" if row["status"] == "ok" else f"  {row['status']}"),
        flush=True,
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=list(T_FINALS_MIN))
    parser.add_argument("--ambient", type=float, nargs="+", default=list(AMBIENTS_C))
    parser.add_argument("--cooling", nargs="+", default=list(COOLING), choices=list(COOLING))
    parser.add_argument("--csv", default=None, help="write the rows here")
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--one", nargs=4, metavar=("MIN", "AMBIENT", "COOLING", "STRATEGY"))
    args = parser.parse_args()
    print(f"the temperature bound: {TEMPERATURE_MAX_C:g} °C; strategies {STRATEGIES}")
    if args.one:
        minutes, ambient, cooling, strategy = args.one
        _print(thermal_point(float(minutes), float(ambient), cooling, strategy))
        return
    print(
        f"{'min':>4} {'amb':>4} {'cool':>5} {'strategy':<12} {'SOC':>7} {'Ql mAh':>9} "
        f"{'ext s':>6} {'peak C':>6} {'overK':>5} {'overmV':>6} {'platmV':>6} {'wall s':>6}"
    )
    table = thermal_study(args.minutes, args.ambient, args.cooling, jobs=args.jobs, progress=_print)
    if args.csv:
        table.to_csv(args.csv, index=False)
        print(f"wrote {args.csv}")
    print(f"the bound's cost (with it against without it), for {BOUND_READERS}:")
    for key, group in table.groupby(["t_final_min", "ambient_C", "cooling", "strategy"]):
        if key[3] not in BOUND_READERS or group["bounded"].nunique() < 2:
            continue
        by = group.set_index("bounded")["q_loss_at_target_Ah"]
        if by.isna().any():
            print(f"  {key}: not compared (a charge missed its target)")
        else:
            print(f"  {key}: {100.0 * (by[True] / by[False] - 1.0):+.2f} %")
    table = table[table["bounded"]]
    print("closed loop (thermal) against the offline DFN optimum, at the target SOC:")
    for key, group in table.groupby(["t_final_min", "ambient_C", "cooling"]):
        by = group.set_index("strategy")["q_loss_at_target_Ah"]
        loop, best = by.get("thermal"), by.get("offline-dfn")
        offline = group.set_index("strategy").loc["offline-dfn"]
        kept = offline["over_temperature_K"] <= 0.5 and offline["final_soc"] >= 0.898
        if loop is None or best is None or loop != loop or best != best:
            print(f"  {key}: not compared (a charge missed its target)")
        else:
            gap = 100.0 * (loop / best - 1.0)
            print(f"  {key}: {gap:+.2f} %" + ("" if kept else " (the optimum breaks a bound)"))


if __name__ == "__main__":
    main()
