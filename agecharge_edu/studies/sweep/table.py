"""The sweep as a table: Fig. 4's Pareto data, a finished charge read back, and the
paper's claims checked against the table.

:func:`pareto` runs (or reads) the paper's sweep as a tidy ``pandas.DataFrame``;
:func:`view` reads one finished case back as a
:class:`~agecharge_edu.charging.result.ChargeResult`; :func:`claims` checks the paper's
comparisons on a table of delivered charges.
"""

from __future__ import annotations

import numpy as np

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

__all__ = ["CLAIM_MARGIN", "OPTIMAL", "claims", "label", "pareto", "view"]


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
    return table["strategy"] + gamma


#: The labels (:func:`label`) of the optimising strategies: the offline surrogate, the
#: closed loops at every forgetting factor of :data:`GAMMAS`, the offline DFN and DFN*.
OPTIMAL = (
    "offline-surrogate",
    *(f"closed-loop {g:g}" for g in GAMMAS),
    "offline-dfn",
    "offline-dfn-star",
)

#: Better by more than this fraction counts as better; within it, a tie.
CLAIM_MARGIN = 1e-3


def claims(table, margin: float = CLAIM_MARGIN):
    """The paper's comparisons of §4.2, checked on a sweep table.

    Each claim pairs two capacity losses at the same scenario and charge time (for
    the cap, the same strategy and charge time in both scenarios); it holds in a
    pair when the first loses less by more than ``margin`` (relative). Only
    delivered charges (``status == "ok"``) of the default observer are compared: a
    charge that missed its target SOC is not comparable, and pairs with a missing
    side are left out (``holds_in`` counts the pairs compared).

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`pareto` (e.g. ``pd.read_csv("figures/pareto.csv")``).
    margin : float
        Relative margin for "better" and for a tie.

    Returns
    -------
    pandas.DataFrame
        One row per claim: ``claim``, ``holds_in`` (``"n/m"``), ``ties``,
        ``median_gain_pct`` (of the second loss) and ``verdict``
        (``"reproduced"``, ``"partly"`` or ``"not reproduced"``).
    """
    import pandas as pd

    if not 0.0 <= margin < 0.1:
        raise ValueError(f"margin must lie in [0, 0.1), got {margin!r}")
    own = table["observer"].eq("paper") if "observer" in table else False
    ok = table[~own & (table["status"] == "ok")].assign(label=lambda t: label(t))
    loss = ok.set_index(["label", "scenario", "t_final_min"])["q_loss_Ah"].to_dict()

    def q(name, scenario, t):
        return loss.get((name, scenario, t), np.nan)

    def check(name, pairs):
        pairs = [(a, b) for a, b in pairs if np.isfinite(a) and np.isfinite(b)]
        n = sum(a < b * (1 - margin) for a, b in pairs)
        ties = sum(abs(a - b) <= margin * b for a, b in pairs)
        gain = float(np.median([100 * (b - a) / b for a, b in pairs])) if pairs else np.nan
        verdict = (
            "reproduced" if pairs and n == len(pairs) else ("partly" if n else "not reproduced")
        )
        return dict(
            claim=name,
            holds_in=f"{n}/{len(pairs)}",
            ties=ties,
            median_gain_pct=round(gain, 2),
            verdict=verdict,
        )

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
                (q("offline-dfn", s, t), min(q(name, s, t) for name in surrogate_based))
                for s, t in grid
            ],
        ),
        check(
            "offline DFN is the lowest-loss delivered charge",
            [
                (
                    q("offline-dfn", s, t),
                    np.nanmin(
                        [q(name, s, t) for name in (*strategies_of("protocol"), *surrogate_based)]
                    ),
                )
                for s, t in grid
            ],
        ),
        check(
            "DFN* improves on the offline DFN",
            [(q("offline-dfn-star", s, t), q("offline-dfn", s, t)) for s, t in grid],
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
