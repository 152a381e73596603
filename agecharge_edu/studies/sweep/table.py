"""The sweep as a table: Fig. 4's Pareto data, a finished charge read back, and the
paper's claims checked against the table.

:func:`pareto` runs (or reads) the paper's sweep as a tidy ``pandas.DataFrame``;
:func:`view` reads one finished case back as a
:class:`~agecharge_edu.charging.result.ChargeResult`; :func:`claims` checks the paper's
comparisons on a table of delivered charges.
"""

from __future__ import annotations

import numpy as np

from agecharge_edu.charging.result import SOC_TOLERANCE
from agecharge_edu.charging.strategies import STRATEGIES, strategies_of
from agecharge_edu.storage import atomic_write
from agecharge_edu.studies.sweep.cases import (
    GAMMAS,
    SCENARIOS,
    T_FINALS_MIN,
    Case,
    cases,
)
from agecharge_edu.studies.sweep.runner import cached_row, load_series, run_cases

__all__ = [
    "CLAIM_MARGIN",
    "OPTIMAL",
    "claims",
    "label",
    "loss",
    "pareto",
    "verdict_threshold",
    "view",
]


def pareto(
    t_finals_min=T_FINALS_MIN,
    scenarios=tuple(SCENARIOS),
    strategies=tuple(STRATEGIES),
    gammas=GAMMAS,
    jobs: int | None = None,
    scheduler=None,
    cache_dir=None,
    csv=None,
    progress: bool = True,
):
    """The sweep of Fig. 4 as a tidy DataFrame (and optionally a CSV).

    Returns
    -------
    pandas.DataFrame
        One row per case: ``strategy``, ``scenario``, ``t_final_min``, ``gamma``,
        ``q_loss_Ah``, ``q_loss_pct`` (of capacity), ``final_soc``,
        ``charge_time_min``, ``max_violation_voltage``, ``max_violation_eta2``,
        ``max_sn_surf``, ``shortfall``, ``observer`` (closed loops), ``surrogate``
        (the kind the surrogate strategies planned on), ``fallbacks``,
        ``wall_time_s``, ``status`` and ``n_intervals``.
    """
    import pandas as pd

    rows = run_cases(
        cases(t_finals_min, scenarios, strategies, gammas), jobs, scheduler, cache_dir, progress
    )
    table = pd.DataFrame(rows)
    if csv is not None:
        atomic_write(csv, lambda tmp: table.to_csv(tmp, index=False))
    return table


def view(case: Case, cache_dir=None):
    """A finished case read back from the cache, as a :class:`~agecharge_edu.charging.result.ChargeResult`.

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
    """Each row's strategy label: the strategy, with the closed loop's gamma
    (``"closed-loop 0.995"``), as the claims and lecture 06's tables name them.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`pareto` (columns ``strategy`` and ``gamma``).

    Returns
    -------
    pandas.Series
    """
    import pandas as pd

    gamma = table["gamma"].map(lambda g: "" if pd.isna(g) else f" {g:g}")
    out = table["strategy"] + gamma
    if "observer" in table:  # DFN* as the paper ran it: from its own closed loop
        paper = (table["strategy"] == "offline-dfn-star") & table["observer"].eq("paper")
        out = out.where(~paper, "offline-dfn-star-paper")
    return out


def loss(table, at_target: bool = True):
    """Each row's capacity loss [A h] to compare: at exactly the target SOC
    (``q_loss_at_target_Ah``, :func:`agecharge_edu.charging.result.loss_at_target`)
    where the table has it, else as made (``q_loss_Ah``).

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`pareto`.
    at_target : bool
        False: the loss as made.

    Returns
    -------
    pandas.Series
    """
    import pandas as pd

    made = pd.to_numeric(table["q_loss_Ah"], errors="coerce").astype(float)
    if not at_target or "q_loss_at_target_Ah" not in table:
        return made
    at = pd.to_numeric(table["q_loss_at_target_Ah"], errors="coerce").astype(float)
    return at.where(np.isfinite(at), made)


def verdict_threshold(marginal_a, marginal_b, tolerance: float = SOC_TOLERANCE):
    """The smallest loss difference [A h] a claim may call a verdict.

    A charge is delivered when its DFN ends within ``tolerance`` of the target SOC,
    so "the same charge" means any end point in ``[target - tolerance, target +
    tolerance]``. Near the target, ``Q_l`` grows with the SOC at the marginal cost of
    charge ``m = dQ_l/dSOC`` (:attr:`agecharge_edu.charging.result.LossAtTarget.marginal_Ah`),
    so charge ``a``'s loss over that window spans ``Q_a +- tolerance * m_a``, and
    likewise ``b``'s. Two losses whose windows overlap,

    ``|Q_a - Q_b| <= tolerance * (m_a + m_b)``,

    could swap order by moving either end point within the tolerance: that is a
    tie, not a verdict. (Comparing losses as made, the charges' own end points are
    up to ``2 * tolerance`` apart and the same bound is the first-order size of the
    stopping noise.)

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


#: The labels (:func:`label`) of the optimising strategies: the offline surrogate, the
#: closed loops at every forgetting factor of :data:`GAMMAS`, the offline DFN, DFN* from
#: the fair closed loop and DFN* as the paper ran it (from its own closed loop).
OPTIMAL = (
    "offline-surrogate",
    *(f"closed-loop {g:g}" for g in GAMMAS),
    "offline-dfn",
    "offline-dfn-star",
    "offline-dfn-star-paper",
)

#: Better by more than this fraction counts as better; within it, a tie.
CLAIM_MARGIN = 1e-3


def claims(table, margin: float = CLAIM_MARGIN, at_target: bool = True):
    """The paper's comparisons of §4.2, checked on a sweep table.

    Each claim pairs two capacity losses at the same scenario and charge time (for
    the cap, the same strategy and charge time in both scenarios). Only delivered
    charges (``status == "ok"``) are compared, and of the paper's own filter only DFN*
    started from it (``"offline-dfn-star-paper"``): a charge that missed its target
    SOC is not comparable, and pairs with a missing side are left out (``holds_in``
    counts the pairs compared). A claim holds in a pair when the first loses less by
    more than the pair's threshold; within it the pair is a tie. What the threshold
    is depends on which losses are compared:

    * ``at_target=True`` (the default): the DFN's losses at exactly the target SOC
      (:func:`loss`), where the table has them. Both sides are the cost of the same
      charge, so where the charges stopped no longer enters; what is left is the
      comparison's numerical noise, far below the relative ``margin``, which is the
      threshold.
    * ``at_target=False``: the losses as made (``q_loss_Ah``). Two delivered charges
      may end anywhere within :data:`~agecharge_edu.charging.result.SOC_TOLERANCE` of
      the target, so the threshold is the larger of ``margin`` and
      :func:`verdict_threshold` of the two marginal costs of charge
      (``dq_loss_dsoc_Ah``, where the table has it): the difference that moving either
      end point within the tolerance could undo.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`pareto` (e.g. ``pd.read_csv("figures/pareto.csv")``).
    margin : float
        Relative margin for "better" and for a tie (beside the tolerance's threshold
        when the losses are compared as made).
    at_target : bool
        False: compare the losses as made (``q_loss_Ah``), with the tolerance's
        threshold.

    Returns
    -------
    pandas.DataFrame
        One row per claim: ``claim``, ``holds_in`` (``"n/m"``), ``ties``,
        ``median_gain_pct`` (of the second loss), ``threshold_pct`` (the median
        pair's threshold, in % of the second loss), ``verdict`` (``"reproduced"``,
        ``"partly"``, ``"not reproduced"``, or ``"not compared (no pairs)"``) and
        ``basis`` (which loss and which threshold were compared).
    """
    import pandas as pd

    if not 0.0 <= margin < 0.1:
        raise ValueError(f"margin must lie in [0, 0.1), got {margin!r}")
    labels = label(table)
    own = table["observer"].eq("paper") if "observer" in table else False
    kept = ~own | labels.eq("offline-dfn-star-paper")
    ok = table.assign(label=labels, loss=loss(table, at_target))[kept & (table["status"] == "ok")]
    same_charge = at_target and "q_loss_at_target_Ah" in table
    has_marginal = not same_charge and "dq_loss_dsoc_Ah" in table
    if has_marginal:
        ok = ok.assign(marginal=pd.to_numeric(ok["dq_loss_dsoc_Ah"], errors="coerce"))
    else:
        ok = ok.assign(marginal=0.0)
    keyed = ok.set_index(["label", "scenario", "t_final_min"])
    loss_of, marginal_of = keyed["loss"].to_dict(), keyed["marginal"].to_dict()

    def q(name, scenario, t):
        key = (name, scenario, t)
        return (loss_of.get(key, np.nan), marginal_of.get(key, np.nan))

    def best(sides):
        """The lowest-loss side of several (loss, marginal) pairs."""
        sides = [x for x in sides if np.isfinite(x[0])]
        return min(sides, key=lambda x: x[0]) if sides else (np.nan, np.nan)

    def check(name, pairs):
        pairs = [
            (a, b, max(margin * b, verdict_threshold(ma, mb) if has_marginal else 0.0))
            for (a, ma), (b, mb) in pairs
            if np.isfinite(a) and np.isfinite(b) and np.isfinite(ma) and np.isfinite(mb)
        ]
        n = sum(a < b - tol for a, b, tol in pairs)
        ties = sum(abs(a - b) <= tol for a, b, tol in pairs)
        gain = float(np.median([100 * (b - a) / b for a, b, _ in pairs])) if pairs else np.nan
        thr = float(np.median([100 * tol / b for _, b, tol in pairs])) if pairs else np.nan
        if not pairs:
            verdict = "not compared (no pairs)"
        else:
            verdict = "reproduced" if n == len(pairs) else ("partly" if n else "not reproduced")
        return dict(
            claim=name,
            holds_in=f"{n}/{len(pairs)}",
            ties=ties,
            median_gain_pct=round(gain, 2),
            threshold_pct=round(thr, 2),
            verdict=verdict,
            basis=basis,
        )

    if same_charge:
        basis = f"loss at the target SOC; threshold {margin:g} relative"
    elif has_marginal:
        basis = f"loss as made; threshold max({margin:g} relative, SOC_TOLERANCE x (m_a + m_b))"
    else:
        basis = f"loss as made; threshold {margin:g} relative (no marginal costs in the table)"
    times = sorted(set(ok["t_final_min"]))
    grid = [(s, t) for s in SCENARIOS if s in set(ok["scenario"]) for t in times]
    loops = tuple(f"closed-loop {g:g}" for g in GAMMAS)  # gamma = 1, 0.999, 0.995
    surrogate_based = ("offline-surrogate", *loops)
    optimal = OPTIMAL
    capped = next((s for s, cap in SCENARIOS.items() if cap is not None), None)
    uncapped = next(s for s, cap in SCENARIOS.items() if cap is None)
    rows = [
        check(
            f"closed loop (gamma = {GAMMAS[0]:g}) beats the offline surrogate",
            [(q(loops[0], s, t), q("offline-surrogate", s, t)) for s, t in grid],
        ),
        check(
            f"closed loop (gamma = {GAMMAS[-1]:g}) beats the offline surrogate",
            [(q(loops[-1], s, t), q("offline-surrogate", s, t)) for s, t in grid],
        ),
    ]
    rows += [
        check(
            f"gamma {GAMMAS[i + 1]:g} loses less than gamma {GAMMAS[i]:g}",
            [(q(loops[i + 1], s, t), q(loops[i], s, t)) for s, t in grid],
        )
        for i in range(len(GAMMAS) - 1)
    ]
    rows += [
        check(
            "offline DFN beats every surrogate-based strategy",
            [
                (q("offline-dfn", s, t), best(q(name, s, t) for name in surrogate_based))
                for s, t in grid
            ],
        ),
        check(
            "offline DFN is the lowest-loss delivered charge",
            [
                (
                    q("offline-dfn", s, t),
                    best(q(name, s, t) for name in (*strategies_of("protocol"), *surrogate_based)),
                )
                for s, t in grid
            ],
        ),
        check(
            "DFN* improves on the offline DFN",
            [(q("offline-dfn-star", s, t), q("offline-dfn", s, t)) for s, t in grid],
        ),
        check(
            "DFN* as the paper ran it improves on the offline DFN",
            [(q("offline-dfn-star-paper", s, t), q("offline-dfn", s, t)) for s, t in grid],
        ),
        check(
            "every optimal profile beats CC-CV",
            [(q(name, s, t), q("cccv", s, t)) for s, t in grid for name in optimal],
        ),
        check(
            "every optimal profile beats MSCC",
            [(q(name, s, t), q("mscc", s, t)) for s, t in grid for name in optimal],
        ),
    ]
    if capped is not None:
        rows.append(
            check(
                "the 1C cap raises Q_l",
                [(q(name, uncapped, t), q(name, capped, t)) for t in times for name in optimal],
            )
        )
    return pd.DataFrame(rows)
