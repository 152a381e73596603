"""All of the package's plotting (the only module that imports matplotlib).

Every function takes ``ax=None`` (or ``axes=None``) and returns what it drew on;
times are shown in minutes and currents in A, at this edge only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_trajectory", "plot_comparison", "plot_tradeoff", "plot_mesh_study"]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower().startswith("qt"):  # pragma: no cover
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_PANELS = (
    ("current", "current [A]", 1.0),
    ("voltage", "voltage [V]", 1.0),
    ("soc", "SOC [-]", 1.0),
    ("eta2", r"$\bar\eta_2$ [mV]", 1e3),
    ("sn_surf", r"$\bar s_n$ [-]", 1.0),
    ("sp_surf", r"$\bar s_p$ [-]", 1.0),
    ("ce0", r"$\bar c_{e,0}$, $\bar c_{e,L}$ [-]", 1.0),
    ("q_loss", r"$Q_l$ [mAh]", 1e3),
)


def plot_trajectory(trajectory, axes=None, label=None, **style):
    """Current, voltage, SOC and the virtual outputs of a trajectory, vs minutes.

    Parameters
    ----------
    trajectory : PlantTrajectory
    axes : array of 8 matplotlib Axes, optional
        Created (a 4 x 2 figure) when omitted; pass the result back in to overlay.
    label : str, optional
    **style
        Passed to ``Axes.plot``.

    Returns
    -------
    ndarray of Axes
    """
    plt = _plt()
    if axes is None:
        _, axes = plt.subplots(4, 2, figsize=(10, 9), sharex=True, constrained_layout=True)
    axes = np.asarray(axes).ravel()
    t = trajectory.time / 60.0
    for ax, (name, ylabel, scale) in zip(axes, _PANELS, strict=True):
        ax.plot(t, getattr(trajectory, name) * scale, label=label, **style)
        if name == "ce0":
            ax.plot(
                t, trajectory.ceL * scale, ls="--", **{k: v for k, v in style.items() if k != "ls"}
            )
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time [min]")
    if label is not None:
        axes[0].legend()
    return axes


def plot_comparison(ours, reference, labels=("agecharge-edu", "PyBaMM"), axes=None):
    """Overlay two trajectories (e.g. the plant against PyBaMM's DFN)."""
    axes = plot_trajectory(
        reference, axes=axes, label=labels[1], color="tab:red", lw=2.5, alpha=0.6
    )
    return plot_trajectory(ours, axes=axes, label=labels[0], color="tab:blue", lw=1.2)


def plot_tradeoff(charge_time_s, q_loss_Ah, capacity_Ah, ax=None, label=None, **style):
    """Capacity loss (% of capacity) against charge time (min)."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
    ax.plot(
        np.asarray(charge_time_s) / 60.0,
        100.0 * np.asarray(q_loss_Ah) / capacity_Ah,
        marker="o",
        label=label,
        **style,
    )
    ax.set_xlabel("charge time [min]")
    ax.set_ylabel(r"$Q_l$ [% of capacity]")
    ax.grid(True, alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def plot_mesh_study(n_points, errors, ax=None, labels=None):
    """Error of each quantity against the number of unknowns, log-log."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
    errors = np.atleast_2d(np.asarray(errors, dtype=float))
    for k, row in enumerate(errors):
        ax.loglog(n_points, row, marker="o", label=None if labels is None else labels[k])
    ax.set_xlabel("unknowns per time step")
    ax.set_ylabel("error against the finest mesh")
    ax.grid(True, which="both", alpha=0.3)
    if labels is not None:
        ax.legend()
    return ax
