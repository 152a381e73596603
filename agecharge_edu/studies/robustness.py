"""Beyond the paper: how far do its conclusions carry off its idealised setting?

A :class:`Mismatch` says what is wrong with a charge (the cell, the sensors, the initial
SOC guess, an earlier charge learnt from). :func:`study` charges every case with each of
``CHARGERS`` (the closed loop; the oracle, the closed loop on the test cell's own
surrogate told the true current; the offline plan; CC-CV) at every charge time;
:func:`oracle_table`, :func:`summary` and :func:`feedback_value` tabulate the rows.

Losses are compared at the target SOC
(:func:`agecharge_edu.charging.result.loss_at_target`: a short charge is extended at
its last current, and the minutes it took are reported beside its loss), and a
difference within its own noise (:func:`loss_noise`) is a tie.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.plant.ageing import PLANT_CELLS, cell_at_temperature

__all__ = [
    "ORACLE_CASES",
    "ORACLE_CHARGERS",
    "TUNING_CASES",
    "Mismatch",
    "cases",
    "charge_case",
    "feedback_value",
    "learning_charge",
    "loss_noise",
    "oracle_table",
    "study",
    "summary",
]


#: The test cells a case can name (20 °C: the closed loop's tuning cell).
_CELLS = {**PLANT_CELLS, "20 °C": lambda: cell_at_temperature(293.15)}

#: The charge each charger of ``CHARGERS`` runs, and what it is not told.
_CHARGERS = {
    "closed loop": ("closed-loop", ()),
    "oracle": ("closed-loop", ("current_bias_A", "learnt")),
    "offline": ("offline-surrogate", ()),
    "cccv": ("cccv", ()),
}
#: Who can charge a case (module docstring).
CHARGERS = tuple(_CHARGERS)
#: Who charges lecture 08's cases (:func:`study`'s default, :func:`oracle_table`'s columns).
ORACLE_CHARGERS = ("closed loop", "oracle", "offline")
#: The fields of a :class:`Mismatch` that are options of a charge, in the order passed.
_SENSORS = ("current_bias_A", "voltage_noise_V", "seed", "soc0_guess")


@dataclass(frozen=True)
class Mismatch:
    """What a robustness case gets wrong, against the nominal charge.

    Attributes
    ----------
    cell : str
        A key of :data:`agecharge_edu.plant.ageing.PLANT_CELLS`, or ``"20 °C"``.
    current_bias_A : float
        The current sensor reads this much too much [A], in (-5, 5).
    voltage_noise_V, seed : float, int
        Standard deviation [V] of the voltage sensor's white noise, in [0, 0.1), its seed.
    soc0_guess : float or None
        The controller's initial SOC, in [0, 1) (None: the truth).
    learnt : bool
        The closed loop starts from one earlier charge (:func:`learning_charge`).
    """

    cell: str = "fresh"
    current_bias_A: float = 0.0
    voltage_noise_V: float = 0.0
    seed: int = 0
    soc0_guess: float | None = None
    learnt: bool = False

    def __post_init__(self):
        if self.cell not in _CELLS:
            raise ValueError(f"cell must be one of {tuple(_CELLS)}, got {self.cell!r}")
        if not (isinstance(self.current_bias_A, (int, float)) and abs(self.current_bias_A) < 5.0):
            raise ValueError(f"current_bias_A must lie in (-5, 5) A, got {self.current_bias_A!r}")
        noise = self.voltage_noise_V
        if not (isinstance(noise, (int, float)) and 0.0 <= noise < 0.1):
            raise ValueError(f"voltage_noise_V must lie in [0, 0.1) V, got {noise!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        guess = self.soc0_guess
        if guess is not None and not (isinstance(guess, (int, float)) and 0.0 <= guess < 1.0):
            raise ValueError(f"soc0_guess must be None or lie in [0, 1), got {guess!r}")

    def plant(self):
        """The DFN of the test cell."""
        from agecharge_edu.plant.dfn import DFN

        return DFN(_CELLS[self.cell]())

    def seen_by(self, who: str) -> Mismatch:
        """The part of the case the charger ``who`` reads: the rest at its default."""
        from agecharge_edu.charging.strategies import STRATEGIES

        strategy, withheld = _charger(who)
        takes = STRATEGIES[strategy].options
        default = Mismatch()
        kept = {
            name: getattr(self, name) for name in _SENSORS if name in takes and name not in withheld
        }
        learnt = self.learnt and "learned" in takes and "learnt" not in withheld
        return dataclasses.replace(default, cell=self.cell, learnt=learnt, **kept)

    def options(self) -> dict:
        """The charge's options for what differs from the nominal charge."""
        default = Mismatch()
        return {k: getattr(self, k) for k in _SENSORS if getattr(self, k) != getattr(default, k)}


def _charger(who):
    if who not in _CHARGERS:
        raise ValueError(f"who must be one of {CHARGERS}, got {who!r}")
    return _CHARGERS[who]


#: The cases of lecture 08 (:func:`study`), by name.
ORACLE_CASES = {
    "fresh": Mismatch(),
    "cold 10 °C": Mismatch("cold"),
    "hot 35 °C": Mismatch("hot"),
    "aged 0.25 Ah": Mismatch("aged"),
    "aged 0.25 Ah, learnt": Mismatch("aged", learnt=True),
    "sensor +50 mA": Mismatch(current_bias_A=0.05),
    "sensor -50 mA": Mismatch(current_bias_A=-0.05),
    "noise 5 mV": Mismatch(voltage_noise_V=0.005, seed=1),
    "SOC guess 0.3": Mismatch(soc0_guess=0.3),
    "SOC guess 0.1": Mismatch(soc0_guess=0.1),
}
#: The cases the closed loop's defaults were tuned on (held out of every goal).
TUNING_CASES = {
    "tuned: 20 °C": Mismatch("20 °C"),
    "tuned: sensor +30 mA": Mismatch(current_bias_A=0.03),
}


def cases(cells=("fresh",), soc0_guesses=(None,), seeds=(0,), **sensors) -> dict:
    """Every combination of cells, initial SOC guesses and seeds, by name.

    Parameters
    ----------
    cells : sequence of str
    soc0_guesses : sequence of float or None
    seeds : sequence of int
        Seeds of the voltage noise (a Monte Carlo: ``range(n)``).
    **sensors
        ``current_bias_A``, ``voltage_noise_V``: the same for every case.

    Returns
    -------
    dict
        Name -> :class:`Mismatch`.
    """
    out = {}
    for cell in cells:
        for guess in soc0_guesses:
            for seed in seeds:
                name = cell
                if guess is not None:
                    name += f", SOC guess {guess:g}"
                if len(seeds) > 1:
                    name += f", seed {seed}"
                out[name] = Mismatch(cell, soc0_guess=guess, seed=int(seed), **sensors)
    return out


def learning_charge(plant, problem, rest_min: float = 30.0, **options):
    """A charge the charger learns the cell from: the closed loop, then a rest
    (:func:`agecharge_edu.estimation.drift.learn_from_rests`).

    Parameters
    ----------
    plant : DFN
    problem : ChargingProblem
    rest_min : float
        The rest after the charge [min] (> 0).
    **options
        The closed loop's options.

    Returns
    -------
    agecharge_edu.estimation.drift.DriftEstimate
    """
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.estimation.drift import learn_from_rests
    from agecharge_edu.plant.bench import rest_after
    from agecharge_edu.plant.cells import chen2020

    if not (isinstance(rest_min, (int, float)) and rest_min > 0):
        raise ValueError(f"rest_min must be a positive number of minutes, got {rest_min!r}")
    first = charge("closed-loop", plant, problem, **options)
    rest_s = int(round(60 * rest_min))
    _, _, v_rest = rest_after(plant, first.trajectory.final_state, rest_s)
    bias = options.get("current_bias_A", 0.0)
    return learn_from_rests(first.learned, chen2020(), first.trajectory, v_rest, rest_s, bias)


def _charge(who, mismatch, plant, problem):
    from agecharge_edu.charging.strategies import charge

    strategy, _ = _charger(who)
    seen = mismatch.seen_by(who)
    options = seen.options()
    if seen.learnt:
        options["learned"] = learning_charge(plant, problem, **options)
    if who == "oracle":  # the test cell's own surrogate
        from agecharge_edu.surrogate.identification import identify

        options["surrogate"] = identify(plant)
    return charge(strategy, plant, problem, **options)


def charge_case(case: str, mismatch: Mismatch, who: str, t_final_min: float, n_intervals=100):
    """One charge of :func:`study`, judged on the DFN.

    Parameters
    ----------
    case : str
        The case's name.
    mismatch : Mismatch
    who : str
        One of ``CHARGERS``.
    t_final_min : float
    n_intervals : int

    Returns
    -------
    dict
        ``case``, ``who``, the fields of ``mismatch``, the charge's
        :meth:`~agecharge_edu.charging.result.ChargeResult.summary` and its loss at the
        target SOC (:meth:`~agecharge_edu.charging.result.LossAtTarget.as_row`, and
        ``extension_min``, the minutes a short charge was run on to reach it); None
        where infeasible.
    """
    from agecharge_edu.charging.problem import ChargingProblem, InfeasibleProblemError

    plant = mismatch.plant()
    problem = ChargingProblem.from_minutes(t_final_min, n_intervals=n_intervals)
    row = {"case": case, "who": who, **dataclasses.asdict(mismatch)}
    try:
        res = _charge(who, mismatch, plant, problem)
    except InfeasibleProblemError as exc:
        results = ("final_soc", "q_loss_Ah", "q_loss_mAh", "shortfall", "max_sn_surf")
        bounds = ("max_violation_voltage", "max_violation_eta2")
        return {
            **row,
            "t_final_min": float(t_final_min),
            "status": f"infeasible: {exc}",
            **dict.fromkeys(results + bounds + _AT_TARGET),
        }
    row.update(res.summary(plant.capacity_Ah), t_final_min=float(t_final_min))
    at = res.loss_at_target(plant)
    row.update(q_loss_mAh=1e3 * res.q_loss_Ah, **at.as_row(), extension_min=at.extension_s / 60)
    return row


#: The columns :func:`charge_case` adds for the loss at the target SOC.
_AT_TARGET = ("q_loss_at_target_Ah", "dq_loss_dsoc_Ah", "at_target", "extension_min")


def _task(args):
    return charge_case(*args)


def study(
    cases=ORACLE_CASES,
    t_finals_min=(60.0, 90.0),
    chargers=ORACLE_CHARGERS,
    n_intervals: int = 100,
    jobs: int | None = None,
    progress=None,
):
    """Every case by every charger at every charge time, judged on the DFN.

    Parameters
    ----------
    cases : dict
        Name -> :class:`Mismatch`.
    t_finals_min : sequence of float
    chargers : sequence of str
        Of ``CHARGERS``.
    n_intervals : int
    jobs : int, optional
        Processes to charge in (default 1: in this one).
    progress : callable, optional
        Called with 1 after each charge.

    Returns
    -------
    pandas.DataFrame
        One row per (charge time, case, charger), :func:`charge_case`'s.
    """
    import pandas as pd

    for who in chargers:
        _charger(who)
    if jobs is not None and not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be None or a positive integer, got {jobs!r}")
    tasks = [
        (name, m, who, float(t))
        for t in t_finals_min
        for name, m in cases.items()
        for who in chargers
    ]
    unique = {}
    for name, m, who, t in tasks:
        unique.setdefault((who, m.seen_by(who), t), (name, m.seen_by(who), who, t, n_intervals))
    if jobs is None or jobs == 1:
        done = {}
        for key, task in unique.items():
            done[key] = _task(task)
            if progress is not None:
                progress(1)
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs) as pool:
            done = dict(zip(unique, pool.map(_task, unique.values()), strict=True))
    rows = []
    for name, m, who, t in tasks:
        row = done[(who, m.seen_by(who), t)]
        rows.append({**row, "case": name, **dataclasses.asdict(m)})
    return pd.DataFrame(rows)


def _missed(status):
    """Which rows are charges that missed their target SOC."""
    return status.astype(str).str.startswith(("short:", "over:"))


def _infeasible(status):
    """Which rows are requests that could not be met."""
    return status.astype(str).str.startswith("infeasible")


#: The quantities :func:`summary` describes.
_STATS = ("q_loss_mAh", "final_soc", "max_violation_voltage", "max_violation_eta2")


def summary(table, by=("who",)):
    """Statistics of the loss, final SOC and violations over each group of charges.

    Parameters
    ----------
    table : pandas.DataFrame
        A study's rows; infeasible requests are counted, not described.
    by : sequence of str
        The grouping columns.

    Returns
    -------
    pandas.DataFrame
        One row per group, columns ``(quantity, statistic)`` (``mean``, ``std``,
        ``min``, ``max``, ``count``), ``("missed target", "count")`` and
        ``("infeasible", "count")``.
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


def _target():
    from agecharge_edu.charging.problem import ChargingProblem

    return ChargingProblem.__dataclass_fields__["soc_final"].default  # the studies' target


def feedback_value(table, group: str):
    """What the feedback buys in each group of a study: the closed loop beside the
    offline plan.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`study`'s rows.
    group : str
        The column that tells the groups apart (``"cell"``, ``"soc0_guess"``).

    Returns
    -------
    pandas.DataFrame
        One row per group: ``SOC miss, closed loop``, ``SOC miss, offline`` and
        ``loss, closed loop / offline`` (at the target SOC where a row has it, as made
        where it has none, as :func:`~agecharge_edu.charging.result.loss_to_compare`).
    """
    import pandas as pd

    if group not in table:
        raise ValueError(f"group must be a column of the table, got {group!r}")
    target = _target()
    rows = []
    ran = table[~_infeasible(table["status"])]
    ran = ran.assign(compared=_compared_mAh(ran))
    for key, part in ran.groupby(group, sort=False):
        by = part.set_index("who")
        if {"closed loop", "offline"} <= set(by.index):
            cl, off = by.loc["closed loop"], by.loc["offline"]
            rows.append(
                {
                    group: key,
                    "SOC miss, closed loop": round(abs(cl.final_soc - target), 4),
                    "SOC miss, offline": round(abs(off.final_soc - target), 4),
                    "loss, closed loop / offline": round(cl.compared / off.compared, 3),
                }
            )
    return pd.DataFrame(rows)


def _compared_mAh(table):
    """Each row's loss to compare [mAh]: at the target SOC where it has one, else as made."""
    import pandas as pd

    made = pd.to_numeric(table["q_loss_mAh"], errors="coerce").astype(float)
    if "q_loss_at_target_Ah" not in table:
        return made
    at = 1e3 * pd.to_numeric(table["q_loss_at_target_Ah"], errors="coerce").astype(float)
    return at.where(at.notna(), made)


def loss_noise(q_a, q_b):
    """The noise of a difference of two losses at the target SOC [A h].

    ``margin max(Q_a, Q_b) + tol_merit (Q_a + Q_b)``. Both losses are the cost of the
    same charge, to exactly the target SOC, so the tolerance of "delivered" drops out
    of the comparison (lecture 06, *Comparing at exactly the target charge*); what is
    left is numerical: the claims' margin
    (:func:`agecharge_edu.studies.sweep.table.claims`, 0.1 %), which holds the
    interpolation and the extension of a short charge (they move a loss by a few
    hundredths of a per cent), and each plan's stopping tolerance
    (:attr:`~agecharge_edu.charging.mpc.MPCSettings.tol_merit` of its merit).

    Parameters
    ----------
    q_a, q_b : float
        The two losses at the target [A h], >= 0.

    Returns
    -------
    float
    """
    from agecharge_edu.charging.mpc import MPCSettings
    from agecharge_edu.studies.sweep.table import CLAIM_MARGIN

    for name, q in (("q_a", q_a), ("q_b", q_b)):
        if not (isinstance(q, (int, float)) and q >= 0):
            raise ValueError(f"{name} must be a loss >= 0 A h, got {q!r}")
    return float(CLAIM_MARGIN * max(q_a, q_b) + MPCSettings().tol_merit * (q_a + q_b))


#: The closed loop's loss at the target may exceed the oracle's by this, beyond the noise.
_LOSS_GOAL = 0.03


def _at_target(r):
    """A row's loss at the target [A h], or None where it has none (unreached)."""
    try:
        q = float(r.get("q_loss_at_target_Ah"))
    except (TypeError, ValueError):
        return None
    return q if q == q else None  # NaN: unreached


def _versus_oracle(new, orc):
    """The closed loop's loss at the target against the oracle's: the numbers and verdict."""
    from agecharge_edu.charging.result import Status

    mine, theirs = _at_target(new), _at_target(orc)
    if mine is None or theirs is None:
        who = "closed loop" if mine is None else "oracle"
        return {"vs oracle": f"not compared: the {who} never reached the target", "loss ok": False}
    qa, qb = mine, theirs
    diff, noise = qa - qb, loss_noise(qa, qb)
    if not Status.parse(new.status).ok:
        verdict = f"missed ({Status.parse(new.status).kind})"
    elif not Status.parse(orc.status).ok:
        verdict = f"oracle missed ({Status.parse(orc.status).kind})"
    else:
        verdict = "tie" if abs(diff) <= noise else ("lower" if diff < 0 else "higher")
    return {
        "loss vs oracle [%]": round(100 * diff / qb, 2),
        "noise [%]": round(100 * noise / qb, 2),
        "vs oracle": verdict,
        "loss ok": Status.parse(new.status).ok and diff - noise <= _LOSS_GOAL * qb,
    }


def _scores(by, target):
    """The goals of :func:`oracle_table` for one (case, charge time)."""
    rec = {}
    new = by.loc["closed loop"]
    over, plating = 1e3 * new.max_violation_voltage, 1e3 * new.max_violation_eta2
    if "oracle" in by.index:
        rec.update(_versus_oracle(new, by.loc["oracle"]))
    miss = abs(new.final_soc - target)
    rec["SOC ok"] = bool(miss <= SOC_TOLERANCE)
    rec["over ok"] = bool(over <= 5.0)
    rec["plating ok"] = bool(plating <= 2.0)
    if "offline" in by.index:
        off = by.loc["offline"]
        rec["beats offline"] = bool(
            miss <= max(abs(off.final_soc - target), SOC_TOLERANCE)
            and over <= max(1e3 * off.max_violation_voltage, 5.0)
            and plating <= max(1e3 * off.max_violation_eta2, 2.0)
        )
    return rec


def oracle_table(rows):
    """The closed loop against the oracle and the offline plan, per case and charge time.

    Losses are compared at the target SOC (:func:`charge_case`'s
    ``q_loss_at_target_Ah``); a difference within :func:`loss_noise` is a tie, and a
    charge that missed its target says so instead of a loss verdict.

    Parameters
    ----------
    rows : pandas.DataFrame or sequence of dict
        :func:`study`'s.

    Returns
    -------
    pandas.DataFrame
        One row per (case, ``t_f``): each charger's final SOC, violations [mV], loss as
        made and at the target [mAh] and ``extension [min]`` (how long a short charge
        was run on to reach the target); ``loss vs oracle [%]`` (at the target),
        ``noise [%]``, ``vs oracle`` (``"tie"``, ``"lower"``, ``"higher"``, ``"missed
        (short)"``, ``"missed (over)"``, ``"oracle missed (...)"`` or ``"not compared:
        ..."``) and the goals ``SOC ok`` (within ``SOC_TOLERANCE``), ``over ok`` (<= 5
        mV), ``plating ok`` (<= 2 mV), ``loss ok`` (delivered, and at most 3 % above the
        oracle's loss beyond the noise) and ``beats offline`` (no further from the
        target, no further over the bounds).
    """
    import pandas as pd

    target = _target()
    df = pd.DataFrame(rows)
    for column in _AT_TARGET:
        if column not in df:
            df[column] = None
    out = []
    for (case, t), part in df.groupby(["case", "t_final_min"], sort=False):
        by = part.set_index("who")
        rec = {"case": case, "t_f [min]": t}
        for who in CHARGERS:
            if who in by.index:
                rec.update(_charger_columns(who, by.loc[who]))
        if "closed loop" in by.index:
            rec.update(_scores(by, target))
        out.append(rec)
    return pd.DataFrame(out)


def _charger_columns(who, r):
    """One charger's columns of :func:`oracle_table`."""
    at = _at_target(r)
    extension = r.get("extension_min")
    return {
        f"SOC, {who}": round(r.final_soc, 4),
        f"over [mV], {who}": round(1e3 * r.max_violation_voltage, 1),
        f"plating [mV], {who}": round(1e3 * r.max_violation_eta2, 1),
        f"Q_l [mAh], {who}": round(r.q_loss_mAh, 4),
        f"Q_l at target [mAh], {who}": None if at is None else round(1e3 * at, 4),
        f"extension [min], {who}": None if extension is None else round(float(extension), 2),
    }
