"""Beyond the paper: how far do its conclusions carry off its idealised setting?

Each study charges the DFN with the closed loop, the offline surrogate and CC-CV, and
reports the DFN's capacity loss, final SOC, bound violations (the default bounds:
``voltage <= 4.2 V`` and the plating condition ``eta2 >= -0.4 V``) and each charge's
``status``: a charge that missed its target SOC (``"short: ..."``, ``"over: ..."``)
is a result of the study and stays in its tables, flagged. The charges go
through the sweep runner (:func:`agecharge_edu.studies.sweep.run_cases`): parallel, cached,
resumable, and able to run on a ``dask.distributed`` cluster.

* :func:`mismatch_study`: the surrogate is identified on the fresh 25 °C cell; the
  plant is an aged cell (less cyclable lithium, a thicker SEI film) or the cell at
  another temperature (:data:`agecharge_edu.plant.ageing.PLANT_CELLS`).
* :func:`sensor_study`: voltage-sensor noise and a current-sensor offset seen by the
  closed loop's EKF, as a seeded Monte Carlo of many charges. The offline surrogate
  and CC-CV use no measurement here (the protocol's switching is exact), so their
  single charge is the reference.
* :func:`initial_soc_study`: the controller starts from a wrong SOC. The offline
  surrogate plans from it; the closed loop's EKF corrects it; CC-CV does not use it.
* :func:`oracle_study`: every mismatched case (:data:`ORACLE_CASES`) charged by the
  closed loop, by the loop of version 0.8, by an oracle (the closed loop on the test
  cell's own surrogate) and by the offline plan; :func:`oracle_table` scores the goals
  and the share of the gap to the oracle the new loop closes. The defaults were
  tuned on :data:`TUNING_CASES` only.

The closed loops of the studies plan as ``charge("closed-loop", ...)`` does by default:
on the surrogates of several temperatures blended on the measured temperature, with
the current-sensor bias learnt at the rest before the charge.
"""

from __future__ import annotations

from agecharge_edu.charging.strategies import strategies_of
from agecharge_edu.plant.ageing import PLANT_CELLS
from agecharge_edu.studies.sweep import Case, run_cases

__all__ = [
    "ORACLE_CASES",
    "ORACLE_CHARGERS",
    "STUDY_STRATEGIES",
    "TUNING_CASES",
    "case_cell",
    "feedback_value",
    "initial_soc_study",
    "learning_charge",
    "mismatch_study",
    "oracle_charge",
    "oracle_study",
    "oracle_table",
    "sensor_study",
    "summary",
]

#: The strategies every study compares (of :data:`agecharge_edu.charging.strategies.STRATEGIES`).
STUDY_STRATEGIES = ("closed-loop", "offline-surrogate", "cccv")

_COLUMNS = (
    "status",
    "shortfall",
    "q_loss_Ah",
    "final_soc",
    "max_violation_voltage",
    "max_violation_eta2",
    "max_sn_surf",
    "fallbacks",
    "wall_time_s",
)

#: The quantities :func:`summary` describes.
_STATS = ("q_loss_mAh", "final_soc", "max_violation_voltage", "max_violation_eta2")


def _missed(status):
    """Which rows are charges that missed their target SOC (``"short: ..."``,
    ``"over: ..."``)."""
    return status.astype(str).str.startswith(("short:", "over:"))


def _infeasible(status):
    """Which rows are requests that could not be met (no charge, no results)."""
    return status.astype(str).str.startswith("infeasible")


def _table(case_list, rows):
    """The study's table; a case the sweep could not compute (its worker died twice, a
    row ``"failed: ..."``, not cached) stops the study, naming it, rather than entering
    its statistics as a missing number."""
    import dataclasses

    import pandas as pd

    failed = [
        f"{case.strategy} at {case.t_final_min:g} min ({row['status']})"
        for case, row in zip(case_list, rows, strict=True)
        if str(row.get("status", "")).startswith("failed")
    ]
    if failed:
        raise RuntimeError(
            f"{len(failed)} case(s) could not be computed: {'; '.join(failed)}; the rest "
            "is cached: run the study again to retry them"
        )
    records = []
    for case, row in zip(case_list, rows, strict=True):
        rec = dataclasses.asdict(case)  # every perturbation, defaults included
        rec.update({k: row.get(k) for k in _COLUMNS})
        rec["q_loss_mAh"] = None if rec["q_loss_Ah"] is None else 1e3 * rec["q_loss_Ah"]
        records.append(rec)
    return pd.DataFrame(records)


def _cases(t_final_min, gamma, n_intervals, **fields):
    return [
        Case(
            s,
            "i_min=0",
            float(t_final_min),
            gamma if s == "closed-loop" else None,
            n_intervals,
            **{k: v for k, v in fields.items() if s in _APPLIES[k]},
        )
        for s in STUDY_STRATEGIES
    ]


# which strategies each perturbation reaches
_APPLIES = {
    "plant_cell": STUDY_STRATEGIES,
    "soc0_guess": strategies_of("surrogate"),
    "voltage_noise_V": ("closed-loop",),
    "current_bias_A": ("closed-loop",),
    "seed": ("closed-loop",),
}


def mismatch_study(
    plants=tuple(PLANT_CELLS),
    t_final_min: float = 90.0,
    gamma: float = 0.999,
    n_intervals: int = 100,
    jobs=None,
    scheduler=None,
    cache_dir=None,
    progress: bool = False,
):
    """Plant-model mismatch: every strategy on every plant cell.

    Parameters
    ----------
    plants : sequence of str
        Keys of :data:`agecharge_edu.plant.ageing.PLANT_CELLS` (the table's ``plant_cell``).
    t_final_min : float
        Charge time [min].
    gamma : float
        The closed loop's forgetting factor.
    n_intervals : int
    jobs, scheduler, cache_dir, progress
        As :func:`agecharge_edu.studies.sweep.run_cases`.

    Returns
    -------
    pandas.DataFrame
        One row per (``plant_cell``, strategy), every charge kept: ``q_loss_mAh``,
        ``final_soc``, the largest violations (``max_violation_voltage``,
        ``max_violation_eta2``), ``max_sn_surf``, ``status`` (``"ok"``,
        ``"short: ..."``, ``"over: ..."`` or ``"infeasible: ..."``) and
        ``shortfall``.
    """
    case_list = [c for p in plants for c in _cases(t_final_min, gamma, n_intervals, plant_cell=p)]
    rows = run_cases(case_list, jobs, scheduler, cache_dir, progress)
    return _table(case_list, rows)


def sensor_study(
    n_runs: int = 20,
    voltage_noise_V: float = 0.005,
    current_bias_A: float = 0.05,
    t_final_min: float = 90.0,
    gamma: float = 0.999,
    seed: int = 0,
    n_intervals: int = 100,
    jobs=None,
    scheduler=None,
    cache_dir=None,
    progress: bool = False,
):
    """A seeded Monte Carlo of closed loops with noisy, offset sensors.

    Run ``k`` uses the seed ``seed + k`` for the voltage noise (white, Gaussian,
    standard deviation ``voltage_noise_V``); the current sensor reads
    ``current_bias_A`` too much throughout. The offline surrogate and CC-CV are
    charged once, as references, and so is the noise-free closed loop.

    Parameters
    ----------
    n_runs : int
        Monte Carlo charges (>= 1).
    voltage_noise_V : float
        Standard deviation of the voltage noise [V], in [0, 0.1).
    current_bias_A : float
        Current-sensor offset [A].
    t_final_min, gamma, n_intervals
        As :func:`mismatch_study`.
    seed : int
        Seed of the first run.
    jobs, scheduler, cache_dir, progress
        As :func:`agecharge_edu.studies.sweep.run_cases`.

    Returns
    -------
    pandas.DataFrame
        One row per charge (``seed`` identifies the run), with the columns of
        :func:`mismatch_study`.
    """
    if not (isinstance(n_runs, int) and n_runs >= 1):
        raise ValueError(f"n_runs must be a positive integer, got {n_runs!r}")
    if not voltage_noise_V >= 0:
        raise ValueError(f"voltage_noise_V must be >= 0, got {voltage_noise_V!r}")
    loops = [
        Case(
            "closed-loop",
            "i_min=0",
            float(t_final_min),
            gamma,
            n_intervals,
            voltage_noise_V=float(voltage_noise_V),
            current_bias_A=float(current_bias_A),
            seed=int(seed) + k,
        )
        for k in range(n_runs)
    ]
    refs = [c for c in _cases(t_final_min, gamma, n_intervals) if c.strategy != "closed-loop"]
    clean = Case("closed-loop", "i_min=0", float(t_final_min), gamma, n_intervals)
    case_list = [clean, *refs, *loops]
    rows = run_cases(case_list, jobs, scheduler, cache_dir, progress)
    return _table(case_list, rows)


def initial_soc_study(
    guesses=(0.1, 0.15, 0.2, 0.25, 0.3),
    t_final_min: float = 90.0,
    gamma: float = 0.999,
    n_intervals: int = 100,
    jobs=None,
    scheduler=None,
    cache_dir=None,
    progress: bool = False,
):
    """The controller believes the charge starts at ``guess`` (the truth is 0.2).

    Parameters
    ----------
    guesses : sequence of float
        The controller's initial SOC, each in [0, 1).
    t_final_min, gamma, n_intervals
        As :func:`mismatch_study`.
    jobs, scheduler, cache_dir, progress
        As :func:`agecharge_edu.studies.sweep.run_cases`.

    Returns
    -------
    pandas.DataFrame
        One row per (guess, strategy); CC-CV, which uses no SOC estimate, once. The
        columns of :func:`mismatch_study`: a wrong start that leaves the charge
        short of its target is a row with a ``"short: ..."`` status.
    """
    case_list, seen = [], set()
    for g in guesses:
        for c in _cases(t_final_min, gamma, n_intervals, soc0_guess=float(g)):
            if c not in seen:
                seen.add(c)
                case_list.append(c)
    rows = run_cases(case_list, jobs, scheduler, cache_dir, progress)
    return _table(case_list, rows)


def summary(table, by=("strategy",)):
    """Mean, standard deviation, minimum and maximum of the loss, the final SOC and
    the voltage and plating violations over the charges of each group (e.g. the
    Monte Carlo runs), with how many of them missed their target SOC.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's rows. Every charge counts, also one that missed its target SOC
        (status ``"short: ..."`` or ``"over: ..."``); only infeasible requests,
        which have no results, are left out of the statistics (and counted).
    by : sequence of str
        The grouping columns.

    Returns
    -------
    pandas.DataFrame
        One row per group, columns ``(quantity, statistic)`` for ``q_loss_mAh``,
        ``final_soc``, ``max_violation_voltage`` and ``max_violation_eta2``
        (``mean``, ``std``, ``min``, ``max``, ``count``), then
        ``("missed target", "count")``: the charges whose status is not ``"ok"``
        (short or over), and ``("infeasible", "count")``.
    """
    import pandas as pd

    by = list(by)
    status = table["status"]
    charged = table[~_infeasible(status)].astype({k: float for k in _STATS})
    stats = charged.groupby(by, dropna=False)[list(_STATS)].agg(
        ["mean", "std", "min", "max", "count"]
    )
    flags = table[by].assign(missed=_missed(status), infeasible=_infeasible(status))
    counts = flags.groupby(by, dropna=False)[["missed", "infeasible"]].sum().astype(int)
    counts.columns = pd.MultiIndex.from_tuples(
        [("missed target", "count"), ("infeasible", "count")]
    )
    out = stats.join(counts, how="outer")  # a group of infeasible requests only: no stats
    whole = [c for c in out.columns if c[1] == "count"]
    out[whole] = out[whole].fillna(0).astype(int)
    return out.round(4)


def feedback_value(table, group: str):
    """What the feedback buys in each group of a study: the closed loop against the
    offline surrogate, side by side.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's table (:func:`mismatch_study`, :func:`initial_soc_study`, ...).
    group : str
        The column that tells the groups apart (``"plant_cell"``, ``"soc0_guess"``).

    Returns
    -------
    pandas.DataFrame
        One row per group with both strategies charged (short charges included:
        their miss is the point; infeasible requests left out): ``SOC miss, closed
        loop`` and ``SOC miss, offline`` (``|final SOC - target|``, the target from
        the case's problem, SOC 0.9) and ``loss, closed loop / offline``.
    """
    import pandas as pd

    from agecharge_edu.charging.problem import ChargingProblem

    if group not in table:
        raise ValueError(f"group must be a column of the table, got {group!r}")
    target = ChargingProblem.__dataclass_fields__["soc_final"].default  # the studies' target
    rows = []
    ran = ~_infeasible(table["status"])
    for key, part in table[ran].groupby(group, sort=False):
        by = part.set_index("strategy")
        if {"closed-loop", "offline-surrogate"} <= set(by.index):
            cl, off = by.loc["closed-loop"], by.loc["offline-surrogate"]
            rows.append(
                {
                    group: key,
                    "SOC miss, closed loop": round(abs(cl.final_soc - target), 4),
                    "SOC miss, offline": round(abs(off.final_soc - target), 4),
                    "loss, closed loop / offline": round(cl.q_loss_mAh / off.q_loss_mAh, 3),
                }
            )
    return pd.DataFrame(rows)


#: The cases of :func:`oracle_study`, by name: the test cell (``("fresh",)``,
#: ``("temperature", T_K)`` or ``("aged", lithium_loss_Ah)``) and the sensors.
#: ``"learnt"``: the charger has seen one charge of this cell before (a charge, a
#: 30-min rest; :func:`learning_charge`).
ORACLE_CASES = {
    "fresh": dict(cell=("fresh",)),
    "cold 10 °C": dict(cell=("temperature", 283.15)),
    "hot 35 °C": dict(cell=("temperature", 308.15)),
    "aged 0.25 Ah": dict(cell=("aged", 0.25)),
    "aged 0.25 Ah, learnt": dict(cell=("aged", 0.25), learnt=True),
    "sensor +50 mA": dict(cell=("fresh",), current_bias_A=0.05),
    "sensor -50 mA": dict(cell=("fresh",), current_bias_A=-0.05),
    "noise 5 mV": dict(cell=("fresh",), voltage_noise_V=0.005, seed=1),
    "SOC guess 0.3": dict(cell=("fresh",), soc0_guess=0.3),
    "SOC guess 0.1": dict(cell=("fresh",), soc0_guess=0.1),
}
#: The cases the closed loop's defaults were tuned on (held out of every goal).
TUNING_CASES = {
    "tuned: 20 °C": dict(cell=("temperature", 293.15)),
    "tuned: sensor +30 mA": dict(cell=("fresh",), current_bias_A=0.03),
}
#: Who :func:`oracle_study` charges each case with (module docstring of
#: :func:`oracle_study`).
ORACLE_CHARGERS = ("closed loop", "loop 0.8", "oracle", "offline")
_SENSORS = ("current_bias_A", "voltage_noise_V", "seed", "soc0_guess")


def case_cell(spec):
    """The test cell of a case of :data:`ORACLE_CASES` (its ``cell`` entry)."""
    from agecharge_edu.plant.ageing import aged_cell, cell_at_temperature
    from agecharge_edu.plant.cells import chen2020

    kind, *arg = spec
    if kind == "fresh":
        return chen2020()
    if kind == "temperature":
        return cell_at_temperature(arg[0])
    if kind == "aged":
        return aged_cell(lithium_loss_Ah=arg[0])
    raise ValueError(f"a case's cell must be fresh, temperature or aged, got {spec!r}")


def learning_charge(plant, problem, rest_min: float = 30.0, **options):
    """A charge the charger learns the cell from: the closed loop, then a rest.

    The lithium lost is learnt from the rest voltage before the charge, the relaxed
    voltage at the end of the rest after it and the charge counted between them
    (:func:`agecharge_edu.estimation.drift.learn_ageing`), on top of the current-sensor
    bias the loop learnt at its own rest.

    Parameters
    ----------
    plant : DFN
    problem : ChargingProblem
    rest_min : float
        The rest after the charge [min] (> 0).
    **options
        The closed loop's options (its sensors).

    Returns
    -------
    agecharge_edu.estimation.drift.DriftEstimate
        What the next charge starts from (``charge(..., learned=...)``).
    """
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.plant.cells import chen2020
    from agecharge_edu.studies.lifetime import learn_from_rests, rest_after

    if not (isinstance(rest_min, (int, float)) and rest_min > 0):
        raise ValueError(f"rest_min must be a positive number of minutes, got {rest_min!r}")
    first = charge("closed-loop", plant, problem, **options)
    rest_s = int(round(60 * rest_min))
    _, _, v_rest = rest_after(plant, first.trajectory.final_state, rest_s)
    bias = options.get("current_bias_A", 0.0)
    return learn_from_rests(
        first.info["learned"], chen2020(), first.trajectory, v_rest, rest_s, bias
    )


def oracle_charge(case: str, who: str, t_final_min: float, n_intervals: int = 100) -> dict:
    """One charge of :func:`oracle_study`, judged on the DFN.

    Parameters
    ----------
    case : str
        A key of :data:`ORACLE_CASES` or :data:`TUNING_CASES`.
    who : str
        One of :data:`ORACLE_CHARGERS`.
    t_final_min : float
    n_intervals : int

    Returns
    -------
    dict
        ``case``, ``who``, ``t_final_min``, ``final_soc``, ``status``, ``q_loss_mAh``,
        ``over_4V2_mV`` (the worst voltage above its bound), ``plating_mV`` (the worst
        ``eta2`` below its bound) and ``wall_s``.
    """
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.surrogate.identification import identify

    spec = {**ORACLE_CASES, **TUNING_CASES}.get(case)
    if spec is None:
        raise ValueError(f"case must be one of {(*ORACLE_CASES, *TUNING_CASES)}, got {case!r}")
    if who not in ORACLE_CHARGERS:
        raise ValueError(f"who must be one of {ORACLE_CHARGERS}, got {who!r}")
    plant = DFN(case_cell(spec["cell"]))
    problem = ChargingProblem.from_minutes(t_final_min, n_intervals=n_intervals)
    sensors = {k: spec[k] for k in _SENSORS if k in spec}
    if who == "closed loop":
        if spec.get("learnt"):
            sensors["learned"] = learning_charge(plant, problem, **sensors)
        res = charge("closed-loop", plant, problem, **sensors)
    elif who == "loop 0.8":  # the fresh 25 °C surrogate itself (its kind would blend)
        old = dict(learn=False, intersample=False, plating_margin=0.0)
        res = charge("closed-loop", plant, problem, surrogate=identify(DFN()), **old, **sensors)
    elif who == "oracle":  # the test cell's own surrogate, told the true current
        told = {k: v for k, v in sensors.items() if k != "current_bias_A"}
        res = charge("closed-loop", plant, problem, surrogate=identify(plant), **told)
    else:
        told = {k: v for k, v in sensors.items() if k == "soc0_guess"}
        res = charge("offline-surrogate", plant, problem, **told)
    viol = res.max_violation
    return dict(
        case=case,
        who=who,
        t_final_min=float(t_final_min),
        final_soc=res.final_soc,
        status=res.status,
        q_loss_mAh=1e3 * res.q_loss_Ah,
        over_4V2_mV=1e3 * viol.get("voltage", 0.0),
        plating_mV=1e3 * viol.get("eta2", 0.0),
        wall_s=res.wall_time_s,
    )


def oracle_table(rows):
    """The closed loop against the oracle and the offline plan, per case and charge time.

    Parameters
    ----------
    rows : sequence of dict
        :func:`oracle_charge`'s.

    Returns
    -------
    pandas.DataFrame
        One row per (case, ``t_f``): each charger's final SOC, worst voltage over 4.2 V
        and plating [mV] and loss [mAh]; ``loss vs oracle [%]``; ``SOC gap closed
        [%]``, the share of the 0.8 loop's distance to the oracle's final SOC that the
        new loop closes (``1 - |new - oracle| / |old - oracle|``; empty where the 0.8
        loop was within 2e-4 of the oracle already); and the goals, each ``True`` or
        ``False``: ``SOC ok`` (within 2e-3 of 0.9), ``over ok`` (<= 5 mV), ``plating
        ok`` (<= 2 mV), ``loss ok`` (<= 3 % above the oracle) and ``beats offline``
        (no worse than the offline plan on any of the first three).
    """
    import numpy as np
    import pandas as pd

    from agecharge_edu.charging.problem import ChargingProblem

    target = ChargingProblem.__dataclass_fields__["soc_final"].default
    df = pd.DataFrame(list(rows))
    out = []
    for (case, t), part in df.groupby(["case", "t_final_min"], sort=False):
        by = part.set_index("who")
        rec = {"case": case, "t_f [min]": t}
        for who in ORACLE_CHARGERS:
            if who in by.index:
                r = by.loc[who]
                rec[f"SOC, {who}"] = round(r.final_soc, 4)
                rec[f"over [mV], {who}"] = round(r.over_4V2_mV, 1)
                rec[f"plating [mV], {who}"] = round(r.plating_mV, 1)
                rec[f"Q_l [mAh], {who}"] = round(r.q_loss_mAh, 4)
        new = by.loc["closed loop"] if "closed loop" in by.index else None
        if new is not None and {"oracle", "loop 0.8"} <= set(by.index):
            orc, old = by.loc["oracle"], by.loc["loop 0.8"]
            rec["loss vs oracle [%]"] = round(100 * (new.q_loss_mAh / orc.q_loss_mAh - 1), 2)
            gap_old = abs(old.final_soc - orc.final_soc)
            gap_new = abs(new.final_soc - orc.final_soc)
            rec["SOC gap closed [%]"] = (
                round(100 * (1 - gap_new / gap_old)) if gap_old > 2e-4 else np.nan
            )
            rec["loss ok"] = bool(new.q_loss_mAh <= 1.03 * orc.q_loss_mAh)
        if new is not None:
            miss = abs(new.final_soc - target)
            rec["SOC ok"] = bool(miss <= 2e-3)
            rec["over ok"] = bool(new.over_4V2_mV <= 5.0)
            rec["plating ok"] = bool(new.plating_mV <= 2.0)
            if "offline" in by.index:
                off = by.loc["offline"]
                rec["beats offline"] = bool(
                    miss <= max(abs(off.final_soc - target), 2e-3)
                    and new.over_4V2_mV <= max(off.over_4V2_mV, 5.0)
                    and new.plating_mV <= max(off.plating_mV, 2.0)
                )
        out.append(rec)
    return pd.DataFrame(out)


def oracle_study(
    cases=tuple(ORACLE_CASES),
    t_finals_min=(60.0, 90.0),
    chargers=ORACLE_CHARGERS,
    n_intervals: int = 100,
    progress=None,
):
    """Feedback under mismatch, against an oracle: every case by every charger.

    The chargers (:data:`ORACLE_CHARGERS`):

    * ``"closed loop"``: ``charge("closed-loop", plant, problem)`` with every option
      default (it blends the surrogates of several temperatures on the temperature
      it measures and learns the sensor's bias at its rest; ``"learnt"`` cases start
      from a :func:`learning_charge`);
    * ``"loop 0.8"``: the loop of version 0.8: the fresh 25 °C surrogate, nothing learnt,
      the plating bound at the samples only and with no margin;
    * ``"oracle"``: the closed loop on the surrogate identified on the test cell
      itself, told the true current (its sensor's bias removed), with the same noise;
    * ``"offline"``: the offline plan on the fresh 25 °C surrogate (it measures nothing).

    Parameters
    ----------
    cases : sequence of str
        Keys of :data:`ORACLE_CASES` or :data:`TUNING_CASES`.
    t_finals_min : sequence of float
        Charge times [min].
    chargers : sequence of str
        Of :data:`ORACLE_CHARGERS`.
    n_intervals : int
    progress : callable, optional
        Called with 1 after each charge.

    Returns
    -------
    rows : list of dict
        :func:`oracle_charge`'s, for :func:`oracle_table`.
    """
    rows = []
    for t in t_finals_min:
        for case in cases:
            for who in chargers:
                rows.append(oracle_charge(case, who, t, n_intervals))
                if progress is not None:
                    progress(1)
    return rows
