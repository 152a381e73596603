"""Feedback under mismatch: the closed loop against an oracle and the offline plan.

Every case of lecture 08 (the cell at 10 and 35 °C; aged by 0.25 Ah of lithium; a
current sensor reading +-50 mA off; 5 mV of voltage noise; a wrong initial SOC) and
the cases the defaults were tuned on (20 °C and +30 mA), at 60 and 90 min, charged by

* ``closed loop``: ``charge("closed-loop", plant, problem)``, every option default
  (it blends the surrogates of several temperatures on the temperature it measures,
  and learns the current sensor's bias at the rest before the charge);
* ``loop 0.8``: the loop of version 0.8, the fresh 25 °C surrogate and no learning
  (``surrogate="scheduled", learn=False``);
* ``oracle``: the closed loop on the surrogate identified on the test cell itself,
  told the true current (the sensor's bias removed), with the same voltage noise;
* ``offline``: the offline plan on the fresh 25 °C surrogate (it measures nothing).

Judged on the DFN: final SOC (goal: within 2e-3 of 0.9), the worst voltage over
4.2 V (goal <= 5 mV), the worst plating (``eta2`` below ``-U2``; goal <= 2 mV), the loss
against the oracle's (goal <= +3 %), and the share of the gap between the 0.8 loop
and the oracle that the new loop closes (``|new - oracle| / |old - oracle|`` on the
final SOC miss, 1 - that = closed). Every charge goes to ``benchmarks/out/`` as it
ends, so an interrupted run resumes.

    python benchmarks/mismatch.py [--jobs N] [--times 60 90] [--cases ...]
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pandas as pd

OUT = os.path.join(os.path.dirname(__file__), "out", "mismatch")

#: case -> (cell factory name and argument, sensor settings); "tuned" marks the cases
#: the defaults were tuned on (reported apart: held-out discipline).
CASES = {
    "fresh": dict(cell=("fresh",)),
    "cold 10 °C": dict(cell=("temperature", 283.15)),
    "hot 35 °C": dict(cell=("temperature", 308.15)),
    "aged 0.25 Ah": dict(cell=("aged", 0.25)),
    "sensor +50 mA": dict(cell=("fresh",), current_bias_A=0.05),
    "sensor -50 mA": dict(cell=("fresh",), current_bias_A=-0.05),
    "noise 5 mV": dict(cell=("fresh",), voltage_noise_V=0.005, seed=1),
    "SOC guess 0.3": dict(cell=("fresh",), soc0_guess=0.3),
    "SOC guess 0.1": dict(cell=("fresh",), soc0_guess=0.1),
    "tuned: 20 °C": dict(cell=("temperature", 293.15)),
    "tuned: sensor +30 mA": dict(cell=("fresh",), current_bias_A=0.03),
}
WHO = ("closed loop", "loop 0.8", "oracle", "offline")
SENSOR = ("current_bias_A", "voltage_noise_V", "seed", "soc0_guess")


def _cell(spec):
    from agecharge_edu.plant.ageing import aged_cell, cell_at_temperature
    from agecharge_edu.plant.cells import chen2020

    kind, *arg = spec
    if kind == "fresh":
        return chen2020()
    if kind == "temperature":
        return cell_at_temperature(arg[0])
    return aged_cell(lithium_loss_Ah=arg[0])


def _oracle_surrogate(spec):
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.identification import identify

    return identify(DFN(_cell(spec)))


def run_one(case: str, who: str, t_final_min: float) -> dict:
    """One charge, judged on the DFN; stored as JSON."""
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.plant.dfn import DFN

    spec = CASES[case]
    plant = DFN(_cell(spec["cell"]))
    problem = ChargingProblem.from_minutes(t_final_min)
    sensors = {k: spec[k] for k in SENSOR if k in spec}
    if who == "closed loop":
        res = charge("closed-loop", plant, problem, **sensors)
    elif who == "loop 0.8":
        res = charge("closed-loop", plant, problem, surrogate="scheduled", learn=False, **sensors)
    elif who == "oracle":
        told = {k: v for k, v in sensors.items() if k != "current_bias_A"}
        res = charge(
            "closed-loop", plant, problem, surrogate=_oracle_surrogate(spec["cell"]), **told
        )
    else:
        told = {k: v for k, v in sensors.items() if k == "soc0_guess"}
        res = charge("offline-surrogate", plant, problem, **told)
    viol = res.max_violation
    row = dict(
        case=case,
        who=who,
        t_final_min=t_final_min,
        final_soc=res.final_soc,
        status=res.status,
        q_loss_mAh=1e3 * res.q_loss_Ah,
        over_4V2_mV=1e3 * viol.get("voltage", 0.0),
        plating_mV=1e3 * viol.get("eta2", 0.0),
        wall_s=res.wall_time_s,
    )
    return row


def _path(case, who, t):
    safe = "".join(c if c.isalnum() else "_" for c in f"{case}-{who}-{t:g}")
    return os.path.join(OUT, f"{safe}.json")


def _task(args):
    case, who, t = args
    path = _path(case, who, t)
    if os.path.exists(path):
        with open(path) as fh:
            return json.load(fh)
    row = run_one(case, who, t)
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(row, fh)
    os.replace(tmp, path)
    return row


def table(rows) -> pd.DataFrame:
    """The goals, case by case: one row per (case, t_f) with every strategy's numbers."""
    df = pd.DataFrame(rows)
    out = []
    for (case, t), part in df.groupby(["case", "t_final_min"], sort=False):
        by = part.set_index("who")
        rec = {"case": case, "t_f [min]": t}
        for who in WHO:
            if who in by.index:
                r = by.loc[who]
                rec[f"SOC {who}"] = round(r.final_soc, 4)
                rec[f"over mV {who}"] = round(r.over_4V2_mV, 1)
                rec[f"plating mV {who}"] = round(r.plating_mV, 1)
                rec[f"Q_l {who}"] = round(r.q_loss_mAh, 3)
        if {"closed loop", "oracle", "loop 0.8"} <= set(by.index):
            new, orc, old = (by.loc[w] for w in ("closed loop", "oracle", "loop 0.8"))
            rec["loss vs oracle [%]"] = round(100 * (new.q_loss_mAh / orc.q_loss_mAh - 1), 2)
            gap_old = abs(old.final_soc - orc.final_soc)
            gap_new = abs(new.final_soc - orc.final_soc)
            rec["SOC gap closed [%]"] = (
                round(100 * (1 - gap_new / gap_old), 0) if gap_old > 2e-4 else np.nan
            )
        out.append(rec)
    return pd.DataFrame(out)


def goals(rows) -> pd.DataFrame:
    """Each goal of the closed loop, per case and charge time: met or not."""
    df = pd.DataFrame(rows).set_index(["case", "t_final_min", "who"])
    recs = []
    for case, t in dict.fromkeys((c, t) for c, t, _ in df.index):
        new = df.loc[(case, t, "closed loop")]
        rec = dict(
            case=case,
            t_final_min=t,
            soc_miss=round(abs(new.final_soc - 0.9), 4),
            soc_ok=abs(new.final_soc - 0.9) <= 2e-3,
            over_ok=new.over_4V2_mV <= 5.0,
            plating_ok=new.plating_mV <= 2.0,
        )
        if (case, t, "oracle") in df.index:
            rec["loss_ok"] = new.q_loss_mAh <= 1.03 * df.loc[(case, t, "oracle")].q_loss_mAh
        if (case, t, "offline") in df.index:
            off = df.loc[(case, t, "offline")]
            rec["beats_offline"] = bool(
                abs(new.final_soc - 0.9) <= max(abs(off.final_soc - 0.9), 2e-3)
                and new.over_4V2_mV <= max(off.over_4V2_mV, 5.0)
                and new.plating_mV <= max(off.plating_mV, 2.0)
            )
        recs.append(rec)
    return pd.DataFrame(recs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--times", type=float, nargs="+", default=[60.0, 90.0])
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--who", nargs="+", default=list(WHO))
    args = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    for case in args.cases:  # identify every model once, before the parallel charges
        spec = CASES[case]["cell"]
        if "oracle" in args.who:
            _oracle_surrogate(spec)
        if "closed loop" in args.who and spec[0] == "temperature":
            from agecharge_edu.surrogate.thermal import thermal_surrogate

            thermal_surrogate().at(spec[1])
    tasks = [(c, w, t) for t in args.times for c in args.cases for w in args.who]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(_task, tasks))
    pd.set_option("display.width", 250)
    pd.set_option("display.max_columns", 40)
    print(table(rows).to_string(index=False))
    print()
    print(goals(rows).to_string(index=False))


if __name__ == "__main__":
    main()
