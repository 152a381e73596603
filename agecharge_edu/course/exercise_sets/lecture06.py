"""Lecture 06's exercises: the Pareto fronts."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets.base import Discussion, Exercise


def _pareto():
    """The committed sweep's uncapped rows, every status."""
    import pandas as pd

    from agecharge_edu.config import figures_dir

    table = pd.read_csv(figures_dir() / "pareto.csv")
    return table[table["scenario"] == "i_min=0"]


@functools.lru_cache(maxsize=1)
def cccv_at_target():
    """CC-CV at 60 min on the DFN, and its loss at exactly SOC 0.9, computed once."""
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.course.exercise_sets._shared import plant

    result = charge("cccv", plant(), ChargingProblem.from_minutes(60.0))
    return result, result.loss_at_target(plant())


def _ref_06_1():
    # stopping at the top of the tolerance instead of at 0.9 costs, to first order, the
    # marginal cost of charge times the extra SOC
    from agecharge_edu.charging.result import SOC_TOLERANCE

    _, at = cccv_at_target()
    return 100.0 * SOC_TOLERANCE * at.marginal_Ah / at.q_loss_Ah


def _ref_06_2():
    # losses compare only between charges that delivered the same SOC: delivered
    # charges only (status "ok"), at the charge times where both strategies delivered,
    # each at exactly the target SOC where the table has it
    from agecharge_edu.charging.result import loss_to_compare

    t = _pareto()
    ok = t[(t["status"] == "ok") & t["gamma"].isna()]
    ok = ok.assign(q=loss_to_compare(ok))
    pivot = ok.pivot_table(index="t_final_min", columns="strategy", values="q")
    long = pivot.loc[pivot.index >= 100, ["cccv", "offline-dfn"]].dropna()
    if long.empty:
        raise RuntimeError("pareto.csv has no t_f >= 100 min where CC-CV and the DFN delivered")
    return float(np.median(100.0 * (long["cccv"] - long["offline-dfn"]) / long["cccv"]))


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "06.1",
        "A charge counts as delivered anywhere within SOC_TOLERANCE = 0.002 of SOC 0.9. "
        "Predict, before computing it: had CC-CV at t_f = 60 min stopped at SOC 0.902, "
        "the top of the tolerance, instead of at 0.9, by how many per cent of its loss at "
        "SOC 0.9 would its loss as made be larger? Use the marginal cost of charge "
        "dQ_l/dSOC and the loss at SOC 0.9 that the lecture prints for that charge.",
        "%",
        _ref_06_1,
        rel=0.03,
        hint="to first order, the extra loss is (dQ_l/dSOC) x (extra SOC); divide by the "
        "loss at the target",
        worked="Near the target the loss grows with the SOC at the marginal cost m = "
        "dQ_l/dSOC, the secant over the last 0.002 of SOC that loss_at_target reports "
        "(marginal_Ah). Stopping 0.002 later adds about 0.002 m, so the answer is "
        "100 x 0.002 x m / Q_l(0.9). Two charges can each be anywhere in the band, so "
        "their losses as made can differ by SOC_TOLERANCE x (m_a + m_b) for no reason of "
        "strategy: about twice this number, the threshold a comparison as made needs "
        "(sweep.table.verdict_threshold), and the reason to compare at exactly SOC 0.9.",
    ),
    Exercise(
        "06.2",
        "For t_f >= 100 min (no cap), by what median percentage does the offline DFN "
        "lose less than CC-CV? Use delivered charges only (status 'ok'): the charge "
        "times at which both delivered SOC 0.9, and the loss at exactly SOC 0.9 "
        "(q_loss_at_target_Ah; a table without that column: q_loss_Ah).",
        "%",
        _ref_06_2,
        abs=0.05,
        hint="keep rows with status == 'ok'; 100 (Q_cccv - Q_dfn) / Q_cccv at each t_f where "
        "both are present, then the median",
        worked="Filter the uncapped rows with status 'ok', take the loss at the target "
        "(loss_to_compare), pivot by charge time, keep t_f >= 100 min where both CC-CV "
        "and the offline DFN delivered, and take the median of 100 (Q_cccv - Q_dfn) / "
        "Q_cccv. Compare it with the claims' threshold: a gap of several per cent is "
        "far above it, so this verdict does not depend on where the charges stopped.",
    ),
    Discussion(
        "06.3",
        "Where a plain protocol (MSCC) beats the surrogate strategies, why can it? Check "
        "the table first: with the SOC-scheduled surrogate, does MSCC still beat any of "
        "them? Then explain why it did with the paper's ARX, from the gap split of this "
        "lecture.",
        "With the SOC-scheduled surrogate it no longer does: the lecture prints MSCC "
        "above the worst surrogate strategy at every charge time and scenario, by more "
        "than the threshold. The surrogate strategies sit within a fraction of a per cent "
        "of the offline DFN, MSCC a few per cent above it. A protocol can beat an "
        "optimiser only when the optimiser optimises the wrong thing, and the gap split "
        "says what was wrong with the paper's ARX: not the loss model (its part is a "
        "small fraction of a per cent, the same for both surrogates, because eq. (13)'s "
        "error is mostly a scale, which does not move an optimum) but the dynamics. The "
        "ARX's eta2 and voltage along a charge are not the DFN's, so its plan keeps the "
        "wrong bound margins at the wrong time and spends current where the DFN pays "
        "most; it even misranks, pricing the DFN's optimum above its own plan. That "
        "dynamics part was several per cent, larger than MSCC's margin over the DFN at "
        "long charges, where the optimum gains little over a well-chosen constant-ish "
        "current. A three-stage CC that is simply near-constant and keeps away from the "
        "bounds then beats a plan that is optimal for a model whose dynamics are off.",
    ),
]
