"""Plots of the plant and the surrogate: trajectories, Fig. 3, Bode and Nyquist, steps."""

from __future__ import annotations

import numpy as np

from agecharge_edu.plotting.base import pyplot

__all__ = [
    "PANELS",
    "plot_bode",
    "plot_comparison",
    "plot_excitation",
    "plot_mesh_study",
    "plot_nyquist_impedance",
    "plot_static_map",
    "plot_step",
    "plot_tradeoff",
    "plot_trajectory",
    "plot_validation",
]

#: The panels of :func:`plot_trajectory`: (field, axis label, scale to the unit shown).
PANELS = (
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
        Pass the result back in to overlay.
    label : str, optional
    **style
        Passed to ``Axes.plot``.

    Returns
    -------
    ndarray of Axes
    """
    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(4, 2, figsize=(10, 9), sharex=True, constrained_layout=True)
    axes = np.asarray(axes).ravel()
    t = trajectory.time / 60.0
    for ax, (name, ylabel, scale) in zip(axes, PANELS, strict=True):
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
    plt = pyplot()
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
    plt = pyplot()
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


_LABELS = {
    "voltage": ("voltage [V]", 1.0),
    "eta2": (r"$\bar\eta_2$ [mV]", 1e3),
    "sn_surf": (r"$\bar s_n$ [-]", 1.0),
    "sp_surf": (r"$\bar s_p$ [-]", 1.0),
    "ce0": (r"$\bar c_{e,0}$ [-]", 1.0),
    "ceL": (r"$\bar c_{e,L}$ [-]", 1.0),
    "j2": (r"$j_2(\delta_n)$ [nmol m$^{-2}$ s$^{-1}$]", 1e9),
}


def plot_validation(validation, axes=None):
    """Fig. 3: the surrogate(s) against the DFN (red), six outputs, ``j2`` and ``Q_l``.

    Parameters
    ----------
    validation : Validation or dict
        One :class:`agecharge_edu.surrogate.validation.Validation`, or ``{label: Validation}``
        of several surrogates on the same profile.
    axes : sequence of 8 Axes, optional
    """
    plt = pyplot()
    runs = validation if isinstance(validation, dict) else {"surrogate": validation}
    if axes is None:
        _, axes = plt.subplots(4, 2, figsize=(10, 9), sharex=True, constrained_layout=True)
    axes = np.asarray(axes).ravel()
    first = next(iter(runs.values()))
    dfn = first.dfn
    t = dfn.time / 60.0
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
    for k, (ax, name) in enumerate(zip(axes, _LABELS, strict=False)):
        ylabel, scale = _LABELS[name]
        ax.plot(t, getattr(dfn, name) * scale, color="tab:red", lw=2.2, alpha=0.7, label="DFN")
        for (label, run), color in zip(runs.items(), colors, strict=False):
            ax.plot(t, getattr(run.surrogate, name) * scale, color=color, lw=1.1, label=label)
        if name != "j2":
            ax.plot(t, first.h_only[:, k] * scale, color="grey", ls=":", label="h(s) only")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    ax = axes[7]
    ax.plot(t, dfn.q_loss * 1e3, color="tab:red", lw=2.2, alpha=0.7, label="DFN")
    for (label, run), color in zip(runs.items(), colors, strict=False):
        ax.plot(t, run.surrogate.q_loss * 1e3, color=color, lw=1.1, label=f"{label}, eq. (13)")
        ax.plot(t, run.corrected.q_loss * 1e3, color=color, lw=1.1, ls="--", label="corrected")
    ax.set_ylabel(r"$Q_l$ [mAh]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    axes[0].legend(fontsize=8)
    for ax in axes[-2:]:
        ax.set_xlabel("time [min]")
    return axes


def _default_omega(dt, low, n):
    """``n`` log-spaced frequencies [rad/s] from ``10**low`` to just below Nyquist."""
    return np.logspace(low, np.log10(np.pi / dt) - 1e-3, n)


def plot_bode(systems, labels, output, omega=None, axes=None, styles=None):
    """Bode magnitude and phase of one or several output channels for several systems.

    Parameters
    ----------
    systems : sequence of control.StateSpace
        Discrete systems with a ``"current"`` input (the first) and named outputs.
    labels : sequence of str
    output : str or sequence of str
        Output name(s): one column of plots each.
    omega : ndarray, optional
        Frequencies [rad/s]; default 200 from 1e-4 up to the Nyquist frequency.
    axes : ndarray of Axes, optional
        ``(2, len(output))`` (magnitude row, phase row), or 2 for one output.
    styles : sequence of dict, optional
        Passed to ``Axes.plot`` for each system.

    Returns
    -------
    ndarray of Axes
        ``(2,)`` for one output, ``(2, len(output))`` for several.
    """
    from agecharge_edu.surrogate.analysis import frequency_response

    plt = pyplot()
    names = (output,) if isinstance(output, str) else tuple(output)
    if axes is None:
        _, axes = plt.subplots(
            2,
            len(names),
            figsize=(5 * len(names), 4.5),
            sharex=True,
            constrained_layout=True,
            squeeze=False,
        )
    axes = np.asarray(axes).reshape(2, len(names))
    omega = _default_omega(systems[0].dt, -4, 200) if omega is None else omega
    styles = styles or [{} for _ in systems]
    for sys, label, style in zip(systems, labels, styles, strict=True):
        resp = frequency_response(sys, omega)
        for col, name in enumerate(names):
            h = resp[list(sys.output_labels).index(name)]
            axes[0, col].loglog(omega, np.abs(h), label=label, **style)
            axes[1, col].semilogx(omega, np.degrees(np.unwrap(np.angle(h))), **style)
    for col, name in enumerate(names):
        axes[0, col].set_ylabel(f"|{name} / current|")
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel(r"$\omega$ [rad/s]")
    for ax in axes.ravel():
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    return axes[:, 0] if isinstance(output, str) else axes


def plot_nyquist_impedance(systems, labels, omega=None, ax=None, styles=None):
    """Impedance-style Nyquist plot of the voltage channel ``Z = dV/dI``: -Im Z against Re Z."""
    from agecharge_edu.surrogate.analysis import frequency_response

    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4), constrained_layout=True)
    omega = _default_omega(systems[0].dt, -3.5, 300) if omega is None else omega
    styles = styles or [{} for _ in systems]
    for sys, label, style in zip(systems, labels, styles, strict=True):
        k = list(sys.output_labels).index("voltage")
        z = frequency_response(sys, omega)[k]
        ax.plot(z.real * 1e3, -z.imag * 1e3, label=label, **style)
    ax.set_xlabel(r"Re $Z$ [m$\Omega$]")
    ax.set_ylabel(r"$-$Im $Z$ [m$\Omega$]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_step(system, t_final_s=1800.0, axes=None, amplitude=1.0):
    """Response of every output to a current step of ``amplitude`` A."""
    import control

    plt = pyplot()
    n = system.noutputs
    if axes is None:
        _, axes = plt.subplots(
            (n + 1) // 2,
            2,
            figsize=(10, 2.2 * ((n + 1) // 2)),
            sharex=True,
            constrained_layout=True,
        )
    axes = np.asarray(axes).ravel()
    t = np.arange(0.0, t_final_s + system.dt / 2, system.dt)
    resp = control.step_response(system, T=t)
    for k, ax in enumerate(axes[:n]):
        name = system.output_labels[k]
        ylabel, scale = _LABELS.get(name, (name, 1.0))
        ax.plot(t / 60.0, amplitude * resp.outputs[k, 0] * scale)
        ax.set_ylabel(ylabel.replace("[", "per A ["))
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time [min]")
    return axes


def plot_static_map(surrogate, axes=None, soc=None):
    """Phase 1: the equilibrium map ``h(s)`` of the six outputs against SOC."""
    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 3, figsize=(11, 5), sharex=True, constrained_layout=True)
    axes = np.asarray(axes).ravel()
    soc = np.linspace(0.02, 1.0, 300) if soc is None else soc
    h = surrogate.h(soc)
    for k, (ax, name) in enumerate(zip(axes, list(_LABELS)[:6], strict=True)):
        ylabel, scale = _LABELS[name]
        ax.plot(soc, h[:, k] * scale)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[-3:]:
        ax.set_xlabel("SOC [-]")
    return axes


def plot_excitation(soc0, currents, capacity_Ah, dt=1.0, axes=None):
    """Phase 2's input: the current of each identification experiment and its SOC."""
    plt = pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(9, 4.5), sharex=True, constrained_layout=True)
    for k, (s0, cur) in enumerate(zip(soc0, currents, strict=True)):
        t = np.arange(cur.size + 1) * dt / 60.0
        axes[0].step(t[1:], cur, where="pre", lw=0.8, label=f"experiment {k + 1}")
        axes[1].plot(t, s0 + np.r_[0.0, np.cumsum(cur)] * dt / (capacity_Ah * 3600.0), lw=1.0)
    axes[0].set_ylabel("current [A]")
    axes[1].set_ylabel("SOC [-]")
    axes[1].set_xlabel("time [min]")
    axes[0].legend(fontsize=8, ncol=4)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes
