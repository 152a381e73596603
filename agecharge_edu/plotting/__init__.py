"""All of the package's plotting (the only package that imports matplotlib).

Every function takes ``ax=None`` (or ``axes=None``) and returns what it drew on;
times are shown in minutes and currents in A, at this edge only.
"""

from agecharge_edu.plotting.base import explorer_figure, png_bytes, pyplot, save
from agecharge_edu.plotting.diagrams import loop_diagram, surrogate_diagram
from agecharge_edu.plotting.models import (
    PANELS,
    plot_bode,
    plot_comparison,
    plot_excitation,
    plot_mesh_study,
    plot_nyquist_impedance,
    plot_static_map,
    plot_step,
    plot_tradeoff,
    plot_trajectory,
    plot_validation,
)
from agecharge_edu.plotting.results import (
    ExplorerFigure,
    plot_charges,
    plot_current_profiles,
    plot_estimates,
    plot_explorer,
    plot_lifetime,
    plot_pareto,
    plot_thermal_fronts,
)

__all__ = [
    "PANELS",
    "ExplorerFigure",
    "explorer_figure",
    "loop_diagram",
    "plot_bode",
    "plot_charges",
    "plot_comparison",
    "plot_current_profiles",
    "plot_estimates",
    "plot_excitation",
    "plot_explorer",
    "plot_lifetime",
    "plot_mesh_study",
    "plot_nyquist_impedance",
    "plot_pareto",
    "plot_static_map",
    "plot_step",
    "plot_thermal_fronts",
    "plot_tradeoff",
    "plot_trajectory",
    "plot_validation",
    "png_bytes",
    "pyplot",
    "save",
    "surrogate_diagram",
]
