"""The lectures' exercises and their self-checks.

Each lecture ends with two or three exercises. A student computes an answer with
the toolkit and calls ``check("05.1", answer)``: the reference answer is computed
here, by the toolkit, and compared within the exercise's tolerance. The check says
"correct", or raises an ``AssertionError`` with a hint (never the answer); ``None``
(not attempted yet) prints the question. Teachers get the reference value with
:func:`solution`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["EXERCISES", "Exercise", "check", "solution"]


@dataclass(frozen=True)
class Exercise:
    """One exercise.

    Attributes
    ----------
    key : str
        ``"NN.k"``: lecture ``NN``, exercise ``k``.
    question : str
    unit : str
        The unit the answer is expected in.
    reference : callable
        Computes the answer with the toolkit (no argument).
    rel, abs : float
        Tolerance: ``|answer - reference| <= max(rel |reference|, abs)``.
    hint : str
        Shown when an answer is wrong.
    """

    key: str
    question: str
    unit: str
    reference: Callable[[], float]
    rel: float = 0.0
    abs: float = 0.0
    hint: str = ""


@functools.lru_cache(maxsize=1)
def _plant():
    from agecharge_edu.plant.dfn import DFN

    return DFN()


@functools.lru_cache(maxsize=1)
def _surrogate():
    """The paper's surrogate (the one lectures 02-05 build and the exercises ask about)."""
    from agecharge_edu.surrogate.identification import identify

    return identify(_plant(), kind="paper")


@functools.lru_cache(maxsize=1)
def _cc_1c():
    """A 1C (5 A) constant-current charge of the DFN from SOC 0.2, one hour long."""
    plant = _plant()
    return plant.simulate(np.full(3600, plant.cell.nominal_capacity_Ah), soc0=0.2)


def _crossing(time, values, level):
    k = int(np.argmax(values >= level))
    if values[k] < level:
        raise RuntimeError(f"the series never reaches {level}")
    t0, t1, v0, v1 = time[k - 1], time[k], values[k - 1], values[k]
    return t0 + (level - v0) / (v1 - v0) * (t1 - t0)


def _ref_01_1():
    traj = _cc_1c()
    return _crossing(traj.time, traj.soc, 0.9) / 60.0


def _ref_01_2():
    traj = _cc_1c()
    t = _crossing(traj.time, traj.soc, 0.9)
    return 1e3 * float(np.interp(t, traj.time, traj.q_loss))


def _ref_02_1():
    return float(_surrogate().h(0.5)[0])


def _ref_02_2():
    return float(_surrogate().model.nstates)


def _ref_03_1():
    from agecharge_edu.surrogate.analysis import pole_table

    tau = pole_table(_surrogate().model)["time_constant_s"]
    return float(tau[np.isfinite(tau)].max())


def _ref_03_2():
    sur = _surrogate()
    rest = sur.simulate(np.zeros(600), soc0=0.5)
    step = sur.simulate(np.ones(600), soc0=0.5)
    return 1e3 * float(step.voltage[-1] - rest.voltage[-1])


@functools.lru_cache(maxsize=1)
def _wrong_start():
    from agecharge_edu.estimation.designs import estimate

    traj = _plant().simulate(np.full(1800, 5.0), soc0=0.2)
    return estimate(_surrogate(), traj, gamma=1.0, soc0_guess=0.4)


def _ref_04_1():
    return float(_wrong_start().soc_est[-1])


def _ref_04_2():
    res = _wrong_start()
    err = np.abs(np.asarray(res.soc_est) - np.asarray(res.soc_true))
    return float(res.time[int(np.argmax(err < 0.01))]) / 60.0


@functools.lru_cache(maxsize=1)
def _plan_90():
    from agecharge_edu.charging.mpc import ShrinkingHorizonMPC
    from agecharge_edu.charging.problem import ChargingProblem

    mpc = ShrinkingHorizonMPC(_surrogate(), ChargingProblem(90 * 60.0, n_intervals=30))
    return mpc.plan(_surrogate().rest_state(0.2), 0)


def _ref_05_1():
    return 1e3 * float(_plan_90().predicted.q_loss[-1])


def _ref_05_2():
    return float(np.max(_plan_90().currents)) / _plant().cell.nominal_capacity_Ah


def _pareto():
    """The committed sweep's uncapped rows, every status (``"ok"``, ``"short: ..."``,
    ``"over: ..."``, ``"infeasible: ..."``): each exercise filters what it needs."""
    import pandas as pd

    from agecharge_edu.config import figures_dir

    table = pd.read_csv(figures_dir() / "pareto.csv")
    return table[table["scenario"] == "i_min=0"]


def _ref_06_1():
    # the charge as made: a charge that missed SOC 0.9 still has a loss (only an
    # infeasible row has none)
    t = _pareto()
    row = t[(t["strategy"] == "offline-dfn") & (t["t_final_min"] == 100.0)]
    row = row[~row["status"].astype(str).str.startswith("infeasible")]
    if row.empty:
        raise RuntimeError("pareto.csv has no offline-DFN charge at t_f = 100 min (no cap)")
    return 1e3 * float(row["q_loss_Ah"].iloc[0])


def _ref_06_2():
    # losses compare only between charges that delivered the same SOC: delivered
    # charges only (status "ok"), at the charge times where both strategies delivered
    t = _pareto()
    ok = t[(t["status"] == "ok") & t["gamma"].isna()]
    pivot = ok.pivot_table(index="t_final_min", columns="strategy", values="q_loss_Ah")
    long = pivot.loc[pivot.index >= 100, ["cccv", "offline-dfn"]].dropna()
    if long.empty:
        raise RuntimeError("pareto.csv has no t_f >= 100 min where CC-CV and the DFN delivered")
    return float(np.median(100.0 * (long["cccv"] - long["offline-dfn"]) / long["cccv"]))


@functools.lru_cache(maxsize=1)
def _explorer():
    from agecharge_edu.course.explorer import Explorer

    return Explorer(_plant())


#: Exercise 07's strategy and intervals; 07.1 charges in 90 min, 07.2 in 60 min, where
#: the plating bound binds (at 90 min the DFN's eta2 stays above -0.38 V whatever the
#: bound), and tightens the bound to this [V].
_SETTING_07 = dict(strategy="offline-surrogate", n_intervals=20)
_TIGHT_V_MAX_V = 4.18


def _charge_07(t_final_min, v_max_V=None):
    """The explorer's charge of exercise 07 in ``t_final_min`` with the voltage bound
    ``v_max_V`` (default the default bound; every other field at its default: the
    shared explorer keeps its last setting). It must be a delivered charge."""
    from dataclasses import asdict

    from agecharge_edu.course.explorer import Setting

    bound = {} if v_max_V is None else {"v_max_V": v_max_V}
    setting = Setting(**_SETTING_07, t_final_min=t_final_min, **bound)
    snap = _explorer().update(**asdict(setting))
    if not snap.delivered:
        raise RuntimeError(f"exercise 07: the explorer's charge is not delivered: {snap.status}")
    return snap


def _ref_07_1():
    return 1e3 * _charge_07(90.0).q_loss_Ah  # the default bounds


def _ref_07_2():
    default = _charge_07(60.0).q_loss_Ah
    tight = _charge_07(60.0, _TIGHT_V_MAX_V).q_loss_Ah
    return 100.0 * (tight - default) / default


def _ref_08_1():
    from agecharge_edu.plant.ageing import aged_cell

    return aged_cell(lithium_loss_Ah=0.25).window.capacity_Ah


def _ref_08_2():
    from agecharge_edu.plant.ageing import film_growth_Ohm_m2
    from agecharge_edu.plant.cells import chen2020

    return 1e3 * film_growth_Ohm_m2(chen2020(), 0.010)


_LIST = [
    Exercise(
        "01.1",
        "Charge the DFN at a constant 1C (5 A) from rest at SOC 0.2. After how many "
        "minutes does its SOC reach 0.9?",
        "min",
        _ref_01_1,
        abs=0.2,
        hint="simulate np.full(3600, 5.0) from soc0=0.2 and find where traj.soc crosses 0.9",
    ),
    Exercise(
        "01.2",
        "How much capacity [mAh] has that 1C charge lost to the side reaction when the "
        "SOC reaches 0.9?",
        "mAh",
        _ref_01_2,
        rel=0.02,
        hint="traj.q_loss is in A h; read it where the SOC crosses 0.9",
    ),
    Exercise(
        "02.1",
        "What open-circuit voltage [V] does the surrogate's static map h(s) give at SOC 0.5?",
        "V",
        _ref_02_1,
        abs=2e-3,
        hint="h(s) returns all six outputs; the voltage is the first",
    ),
    Exercise(
        "02.2",
        "How many states has the paper-order surrogate's state-space model (eq. 12)?",
        "states",
        _ref_02_2,
        abs=0.0,
        hint="surrogate.model is a control.StateSpace",
    ),
    Exercise(
        "03.1",
        "What is the time constant [s] of the surrogate's slowest pole inside the unit "
        "circle (not the SOC integrator)?",
        "s",
        _ref_03_1,
        rel=0.01,
        hint="a pole p of a 1-s model has the time constant -1 / ln|p|",
    ),
    Exercise(
        "03.2",
        "Start the surrogate at rest at SOC 0.5 and apply 1 A for 600 s. By how many mV "
        "is its voltage then above that of the same model left at rest?",
        "mV",
        _ref_03_2,
        rel=0.01,
        hint="surrogate.simulate(np.ones(600), soc0=0.5) against np.zeros(600)",
    ),
    Exercise(
        "04.1",
        "Charge the DFN at 5 A for 30 min from SOC 0.2 and run the EKF (gamma = 1) on it, "
        "started wrongly at SOC 0.4. What SOC does it estimate at the end?",
        "-",
        _ref_04_1,
        abs=0.005,
        hint="agecharge_edu.estimation.designs.estimate(surrogate, trajectory, gamma, soc0_guess)",
    ),
    Exercise(
        "04.2",
        "In that run, after how many minutes is the SOC error first below 0.01?",
        "min",
        _ref_04_2,
        abs=0.1,
        hint="the result has soc_est, soc_true and time [s]",
    ),
    Exercise(
        "05.1",
        "Plan a 90-min charge with 30 intervals on the surrogate from rest at SOC 0.2 "
        "(one plan, I >= 0, the default bounds). What capacity loss [mAh] does the "
        "plan predict?",
        "mAh",
        _ref_05_1,
        rel=0.01,
        hint="ShrinkingHorizonMPC(surrogate, ChargingProblem(5400, n_intervals=30)).plan(x0)",
    ),
    Exercise(
        "05.2",
        "What is that plan's peak current as a C-rate (of the nominal 5 Ah)?",
        "C",
        _ref_05_2,
        rel=0.01,
        hint="plan.currents is in A",
    ),
    Exercise(
        "06.1",
        "From the committed figures/pareto.csv: what is the offline DFN's capacity loss "
        "[mAh] at t_f = 100 min without the current cap? (Its status column says whether "
        "the charge delivered SOC 0.9; the loss is that of the charge as made.)",
        "mAh",
        _ref_06_1,
        rel=1e-3,
        hint="filter strategy, scenario 'i_min=0' and t_final_min",
    ),
    Exercise(
        "06.2",
        "For t_f >= 100 min (no cap), by what median percentage does the offline DFN "
        "lose less than CC-CV? Use delivered charges only (status 'ok'): the charge "
        "times at which both delivered SOC 0.9.",
        "%",
        _ref_06_2,
        abs=0.05,
        hint="keep rows with status == 'ok'; 100 (Q_cccv - Q_dfn) / Q_cccv at each t_f where "
        "both are present, then the median",
    ),
    Exercise(
        "07.1",
        "With the explorer: the offline surrogate at 90 min and 20 intervals, default "
        "bounds (voltage <= 4.2 V, no plating: eta2 >= -0.4 V). What is the DFN's "
        "capacity loss [mAh]?",
        "mAh",
        _ref_07_1,
        rel=0.005,
        hint="explorer.update(strategy='offline-surrogate', t_final_min=90, n_intervals=20)",
    ),
    Exercise(
        "07.2",
        "The same strategy and intervals at t_f = 60 min, where the voltage bound binds at "
        "the end of the charge: tighten it to 4.18 V (v_max_V = 4.18). By how many per "
        "cent does the loss change against 60 min with the default bound (both charges "
        "deliver SOC 0.9)?",
        "%",
        _ref_07_2,
        abs=0.2,
        hint="explorer.update(t_final_min=60, v_max_V=4.2), then v_max_V=4.18; "
        "100 (Q_tight - Q_default) / Q_default; it can be either sign",
    ),
    Exercise(
        "08.1",
        "What is the SOC-window capacity [Ah] of the cell that lost 250 mAh of cyclable "
        "lithium (agecharge_edu.plant.ageing.aged_cell)?",
        "Ah",
        _ref_08_1,
        abs=1e-3,
        hint="a Cell's window.capacity_Ah; it is not simply 5.153 - 0.25 (the window moves)",
    ),
    Exercise(
        "08.2",
        "How much film resistance [mOhm m^2] does the loss of 10 mAh of lithium to the "
        "SEI add to the fresh cell?",
        "mOhm m^2",
        _ref_08_2,
        rel=0.01,
        hint="agecharge_edu.plant.ageing.film_growth_Ohm_m2(cell, lithium_loss_Ah), in Ohm m^2",
    ),
]

#: Every exercise, by key.
EXERCISES = {e.key: e for e in _LIST}


def _exercise(key) -> Exercise:
    if key not in EXERCISES:
        raise ValueError(f"no exercise {key!r}; the exercises are {sorted(EXERCISES)}")
    return EXERCISES[key]


def solution(key: str) -> float:
    """The reference answer of exercise ``key`` (computed by the toolkit)."""
    return float(_exercise(key).reference())


def check(key: str, answer) -> bool:
    """Self-check an answer.

    Parameters
    ----------
    key : str
        The exercise, e.g. ``"05.1"``.
    answer : float or None
        ``None``: not attempted yet (prints the question, returns False).

    Returns
    -------
    bool
        True if the answer is within the tolerance.

    Raises
    ------
    AssertionError
        If the answer is wrong (with a hint, not the answer).
    ValueError
        Unknown ``key``, or an answer that is not a finite number.
    """
    ex = _exercise(key)
    if answer is None:
        print(f"Exercise {key} (not attempted yet): {ex.question} [{ex.unit}]")
        return False
    try:
        value = float(answer)
    except (TypeError, ValueError):
        raise ValueError(f"answer must be a number in {ex.unit}, got {answer!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"answer must be a finite number in {ex.unit}, got {answer!r}")
    ref = solution(key)
    tol = max(ex.rel * abs(ref), ex.abs)
    if abs(value - ref) > tol:
        raise AssertionError(
            f"Exercise {key}: {value:g} {ex.unit} is not within {tol:.3g} {ex.unit} of the "
            f"reference. Hint: {ex.hint}"
        )
    print(f"Exercise {key}: correct ({value:g} {ex.unit}).")
    return True
