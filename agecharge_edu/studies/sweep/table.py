"""The sweep as a table: Fig. 4's Pareto data (:func:`pareto`), a finished charge read
back (:func:`view`), and the paper's claims checked on delivered charges (:func:`claims`).
"""

from __future__ import annotations

import re

import numpy as np

from agecharge_edu.charging.result import SOC_TOLERANCE, Status, loss_to_compare
from agecharge_edu.charging.strategies import STRATEGIES, reference_strategy, strategies_of
from agecharge_edu.storage import atomic_write
from agecharge_edu.studies.sweep.cases import GAMMAS, SCENARIOS, T_FINALS_MIN, Case, cases
from agecharge_edu.studies.sweep.runner import cached_row, load_series, run_cases

__all__ = [
    "CLAIM_MARGIN",
    "claims",
    "extension_minutes",
    "label",
    "optimal_labels",
    "pareto",
    "verdict_threshold",
    "view",
]


def pareto(
    t_finals_min=T_FINALS_MIN,
    scenarios=tuple(SCENARIOS),
    strategies=None,
    gammas=GAMMAS,
    csv=None,
    **run,
):
    """The sweep of Fig. 4 as a tidy DataFrame (and optionally a CSV).

    Parameters
    ----------
    t_finals_min, scenarios, strategies, gammas
        The cases (:func:`~agecharge_edu.studies.sweep.cases`).
    csv : str, optional
        Also write the table there.
    **run
        Options of :func:`~agecharge_edu.studies.sweep.run_cases`.

    Returns
    -------
    pandas.DataFrame
        One row per case: its labels, losses, final SOC, charge time, violations,
        ``status`` and ``wall_time_s``.
    """
    import pandas as pd

    rows = run_cases(cases(t_finals_min, scenarios, strategies, gammas), **run)
    table = pd.DataFrame(rows)
    if csv is not None:
        atomic_write(csv, lambda tmp: table.to_csv(tmp, index=False))
    return table


def view(case: Case, cache_dir=None):
    """A finished case read back from the cache.

    Parameters
    ----------
    case : Case
    cache_dir : str, optional
        The sweep's cache folder.

    Returns
    -------
    ChargeResult
        The DFN's series and the estimates (no final state or plans).

    Raises
    ------
    FileNotFoundError
        If the case has not been run (or was infeasible).
    """
    from agecharge_edu.charging.result import ChargeResult

    row = cached_row(case, cache_dir)
    series = load_series(case, cache_dir)
    return ChargeResult.from_series(
        case.strategy,
        case.problem(),
        series,
        gamma=case.gamma,
        observer=None if row is None else row.get("observer"),
        wall_time_s=0.0 if row is None else float(row.get("wall_time_s") or 0.0),
    )


def label(table):
    """Each row's strategy label (:meth:`~agecharge_edu.charging.strategies.Strategy.key`),
    e.g. ``"closed-loop 0.995"``, ``"offline-dfn-star-paper"``.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`pareto`.

    Returns
    -------
    pandas.Series
    """
    import pandas as pd

    observer = table["observer"] if "observer" in table else pd.Series(None, index=table.index)

    def key(strategy, gamma, obs):
        gamma = None if pd.isna(gamma) else gamma
        entry = STRATEGIES.get(strategy)
        if entry is None:  # a table of a strategy no longer registered
            return strategy if gamma is None else f"{strategy} {gamma:g}"
        return entry.key(gamma, None if pd.isna(obs) else obs)

    keys = [key(*row) for row in zip(table["strategy"], table["gamma"], observer, strict=True)]
    return pd.Series(keys, index=table.index, dtype=object)


def optimal_labels() -> tuple:
    """The labels (:func:`label`) of the optimising strategies and compared variants."""
    out = []
    for entry in STRATEGIES.values():
        if entry.kind == "protocol":
            continue
        gammas = GAMMAS if "gamma" in entry.case_fields else (None,)
        out += [entry.key(g) for g in gammas]
        out += [entry.key(None, o) for o, v in entry.variants.items() if v.compared]
    return tuple(out)


#: How :func:`~agecharge_edu.charging.result.loss_at_target` writes an extension's length.
_EXTENDED_BY = re.compile(r"^extended .* by ([0-9.eE+-]+) s at ")


def _extension_of(reason) -> float | None:
    """How long [s] a charge was run on to reach its target SOC, read off its ``at_target``
    text (a row written before the ``extension_s`` column): 0 for a charge interpolated
    where it crossed the target, None where the target was not reached or no charge ran.

    Parameters
    ----------
    reason : str
        A row's ``at_target`` (:attr:`~agecharge_edu.charging.result.LossAtTarget.reason`).

    Returns
    -------
    float or None
    """
    text = str(reason)
    if text.startswith("interpolated"):
        return 0.0
    found = _EXTENDED_BY.match(text)
    return float(found.group(1)) if found else None


def extension_minutes(table):
    """How many minutes each row's charge was run on past its end to reach the target SOC.

    :func:`~agecharge_edu.charging.result.loss_at_target` completes a charge that stopped
    short by running the DFN on at its last current; its loss at the target is the loss
    of a charge that many minutes longer. Read from ``extension_s``, or, in a table from
    before that column, from the ``at_target`` text.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`pareto` (columns ``extension_s`` or ``at_target``).

    Returns
    -------
    pandas.Series
        Minutes: 0 for a charge that went past the target, NaN where it was not reached
        (or the table says neither).
    """
    import pandas as pd

    seconds = pd.Series(np.nan, index=table.index)
    if "extension_s" in table:
        seconds = pd.to_numeric(table["extension_s"], errors="coerce").astype(float)
    if "at_target" in table:  # rows from before the column (a cache may mix both)
        said = table["at_target"].map(_extension_of).astype(float)
        seconds = seconds.where(np.isfinite(seconds), said)
    if "q_loss_at_target_Ah" in table:  # no loss at the target: no extension to report
        at = pd.to_numeric(table["q_loss_at_target_Ah"], errors="coerce")
        seconds = seconds.where(np.isfinite(at))
    return seconds / 60.0


def verdict_threshold(marginal_a, marginal_b, tolerance: float = SOC_TOLERANCE):
    """The smallest loss difference [A h] a claim may call a verdict:
    ``tolerance * (m_a + m_b)``, where ``m = dQ_l/dSOC`` at the target.

    Parameters
    ----------
    marginal_a, marginal_b : float or ndarray
        The marginal costs of charge at the target [A h per unit SOC], >= 0.
    tolerance : float
        The SOC tolerance of a delivered charge.

    Returns
    -------
    float or ndarray
    """
    a, b = np.asarray(marginal_a, float), np.asarray(marginal_b, float)
    if np.any(a < 0) or np.any(b < 0):
        raise ValueError("the marginal costs of charge must be >= 0")
    if not 0.0 < tolerance < 0.1:
        raise ValueError(f"tolerance must lie in (0, 0.1), got {tolerance!r}")
    out = tolerance * (a + b)
    return float(out) if out.ndim == 0 else out


#: Better by more than this fraction counts as better; within it, a tie.
CLAIM_MARGIN = 1e-3


def claims(table, margin: float = CLAIM_MARGIN, at_target: bool = True):
    """The paper's comparisons of §4.2, checked on a sweep table.

    Each claim pairs two delivered charges' losses at the same scenario and charge
    time; it holds in a pair when the first loses less by more than the pair's
    threshold (within it, a tie).

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`pareto`.
    margin : float
        Relative margin for "better" and for a tie, in [0, 0.1).
    at_target : bool
        True: compare the losses at the target SOC (threshold ``margin``); False: the
        losses as made, threshold also :func:`verdict_threshold`.

    Returns
    -------
    pandas.DataFrame
        One row per claim: ``claim``, ``holds_in`` (``"n/m"``), ``ties`` (pairs within
        their threshold), ``reversed`` (pairs where the second loses less by more than
        it), ``median_gain_pct``, ``threshold_pct``, ``verdict`` (``"reproduced"``,
        ``"partly"``, ``"tie"`` when every pair is within its threshold, ``"not
        reproduced"``, or ``"not compared (no pairs)"``) and ``basis``.
    """
    import pandas as pd

    if not 0.0 <= margin < 0.1:
        raise ValueError(f"margin must lie in [0, 0.1), got {margin!r}")
    losses = _Losses(table, margin, at_target)
    return pd.DataFrame([losses.check(name, pairs) for name, pairs in _paper_claims(losses)])


class _Losses:
    """A sweep table's delivered charges, and the verdict of a claim on pairs of them."""

    def __init__(self, table, margin: float, at_target: bool):
        import pandas as pd

        labels = label(table)
        compared = _compared_rows(table)
        delivered = np.array([Status.parse(s).ok for s in table["status"]], dtype=bool)
        ok = table.assign(label=labels, loss=loss_to_compare(table, at_target))
        ok = ok[compared & delivered]
        same_charge = at_target and "q_loss_at_target_Ah" in table
        self.has_marginal = not same_charge and "dq_loss_dsoc_Ah" in table
        if self.has_marginal:
            ok = ok.assign(marginal=pd.to_numeric(ok["dq_loss_dsoc_Ah"], errors="coerce"))
        else:
            ok = ok.assign(marginal=0.0)
        keyed = ok.set_index(["label", "scenario", "t_final_min"])
        self.loss_of, self.marginal_of = keyed["loss"].to_dict(), keyed["marginal"].to_dict()
        self.margin = margin
        self.times = sorted(set(ok["t_final_min"]))
        self.grid = [(s, t) for s in SCENARIOS if s in set(ok["scenario"]) for t in self.times]
        rel = f"{margin:g} relative"
        if same_charge:
            self.basis = f"loss at the target SOC; threshold {rel}"
        elif self.has_marginal:
            self.basis = f"loss as made; threshold max({rel}, SOC_TOLERANCE x (m_a + m_b))"
        else:
            self.basis = f"loss as made; threshold {rel} (no marginal costs in the table)"

    def q(self, name, scenario, t):
        """One charge's (loss, marginal cost); NaN where the table has no such charge."""
        key = (name, scenario, t)
        return (self.loss_of.get(key, np.nan), self.marginal_of.get(key, np.nan))

    @staticmethod
    def best(sides):
        """The lowest-loss side of several (loss, marginal) pairs."""
        sides = [x for x in sides if np.isfinite(x[0])]
        return min(sides, key=lambda x: x[0]) if sides else (np.nan, np.nan)

    def check(self, name, pairs) -> dict:
        """A claim's row: in how many of ``pairs`` (first, second) the first loses less."""
        margin, has_marginal = self.margin, self.has_marginal
        pairs = [
            (a, b, max(margin * b, verdict_threshold(ma, mb) if has_marginal else 0.0))
            for (a, ma), (b, mb) in pairs
            if np.isfinite(a) and np.isfinite(b) and np.isfinite(ma) and np.isfinite(mb)
        ]
        n = sum(a < b - tol for a, b, tol in pairs)
        ties = sum(abs(a - b) <= tol for a, b, tol in pairs)
        gain = float(np.median([100 * (b - a) / b for a, b, _ in pairs])) if pairs else np.nan
        thr = float(np.median([100 * tol / b for _, b, tol in pairs])) if pairs else np.nan
        return dict(
            claim=name,
            holds_in=f"{n}/{len(pairs)}",
            ties=ties,
            reversed=len(pairs) - n - ties,
            median_gain_pct=round(gain, 2),
            threshold_pct=round(thr, 2),
            verdict=_verdict(n, ties, len(pairs)),
            basis=self.basis,
        )


def _verdict(holds: int, ties: int, pairs: int) -> str:
    """A claim's verdict from its pairs' counts: ``"reproduced"`` (holds in every pair),
    ``"tie"`` (no pair beyond its threshold either way: within the comparison's noise),
    ``"not reproduced"`` (holds in none, the reverse in some), ``"partly"`` (the rest)."""
    if pairs == 0:
        return "not compared (no pairs)"
    if holds == pairs:
        return "reproduced"
    if holds == 0:
        return "tie" if ties == pairs else "not reproduced"
    return "partly"


def _compared_rows(table) -> np.ndarray:
    """Which rows the claims may compare: all but uncompared variants'."""
    if "observer" not in table:
        return np.ones(len(table), dtype=bool)

    def compared(strategy, observer):
        entry = STRATEGIES.get(strategy)
        variant = None if entry is None else entry.variants.get(observer)
        return variant is None or variant.compared

    pairs = zip(table["strategy"], table["observer"], strict=True)
    return np.array([compared(s, o) for s, o in pairs], dtype=bool)


def _paper_claims(losses: _Losses) -> list:
    """The paper's claims of §4.2 (its strategies, by label): ``(claim, pairs)`` each."""
    q, best, grid, times = losses.q, losses.best, losses.grid, losses.times
    loops = tuple(f"closed-loop {g:g}" for g in GAMMAS)  # gamma = 1, 0.999, 0.995
    plan, star = "offline-surrogate", "offline-dfn-star"
    surrogate_based = (plan, *loops)
    dfn = reference_strategy()
    optimal = optimal_labels()
    capped = next((s for s, cap in SCENARIOS.items() if cap is not None), None)
    uncapped = next(s for s, cap in SCENARIOS.items() if cap is None)

    def vs(a, b):  # a against b (a tuple: the best of them) at every scenario and charge time
        bs = b if isinstance(b, tuple) else None
        return [(q(a, s, t), best(q(n, s, t) for n in bs) if bs else q(b, s, t)) for s, t in grid]

    out = [
        (f"closed loop (gamma = {GAMMAS[0]:g}) beats the offline surrogate", vs(loops[0], plan)),
        (f"closed loop (gamma = {GAMMAS[-1]:g}) beats the offline surrogate", vs(loops[-1], plan)),
    ]
    out += [
        (f"gamma {GAMMAS[i + 1]:g} loses less than gamma {GAMMAS[i]:g}", vs(loops[i + 1], loops[i]))
        for i in range(len(GAMMAS) - 1)
    ]
    protocols = strategies_of("protocol")
    out += [
        ("offline DFN beats every surrogate-based strategy", vs(dfn, surrogate_based)),
        (
            "offline DFN is the lowest-loss delivered charge",
            vs(dfn, (*protocols, *surrogate_based)),
        ),
        ("DFN* improves on the offline DFN", vs(star, dfn)),
        ("DFN* as the paper ran it improves on the offline DFN", vs(f"{star}-paper", dfn)),
    ]
    out += [
        (
            f"every optimal profile beats {name}",
            [(q(n, s, t), q(protocol, s, t)) for s, t in grid for n in optimal],
        )
        for protocol, name in (("cccv", "CC-CV"), ("mscc", "MSCC"))
    ]
    if capped is not None:
        out.append(
            (
                "the 1C cap raises Q_l",
                [(q(n, uncapped, t), q(n, capped, t)) for t in times for n in optimal],
            )
        )
    return out
