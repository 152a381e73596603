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
"""

from __future__ import annotations

from agecharge_edu.charging.strategies import strategies_of
from agecharge_edu.plant.ageing import PLANT_CELLS
from agecharge_edu.studies.sweep import Case, run_cases

__all__ = [
    "STUDY_STRATEGIES",
    "feedback_value",
    "initial_soc_study",
    "mismatch_study",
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
    import dataclasses

    import pandas as pd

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
