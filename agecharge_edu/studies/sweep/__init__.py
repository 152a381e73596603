"""The Pareto sweep of §4.2 (Fig. 4): every strategy at every charge time, on the DFN:
its cases (``cases``), a cached parallel runner (``runner``) and its tables (``table``)."""

from agecharge_edu.charging.result import loss_to_compare
from agecharge_edu.studies.sweep.cases import GAMMAS, SCENARIOS, T_FINALS_MIN, Case, cases
from agecharge_edu.studies.sweep.runner import cached_row, load_series, run_case, run_cases
from agecharge_edu.studies.sweep.table import (
    claims,
    extension_minutes,
    label,
    optimal_labels,
    pareto,
    verdict_threshold,
    view,
)

__all__ = [
    "GAMMAS",
    "SCENARIOS",
    "T_FINALS_MIN",
    "Case",
    "cached_row",
    "cases",
    "claims",
    "extension_minutes",
    "label",
    "load_series",
    "loss_to_compare",
    "optimal_labels",
    "pareto",
    "run_case",
    "run_cases",
    "verdict_threshold",
    "view",
]
