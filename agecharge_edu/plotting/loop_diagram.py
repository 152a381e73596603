"""The paper's Fig. 2 as a block diagram: the closed loop, drawn locally."""

from __future__ import annotations

from agecharge_edu.plotting.base import pyplot

__all__ = ["loop_diagram"]

#: The blocks of the diagram: name -> (x centre, y centre, width, height, text).
_BLOCKS = {
    "mpc": (
        3.2,
        3.9,
        4.0,
        1.5,
        "shrinking-horizon MPC\n"
        "on the surrogate (eqs. 12-16)\n"
        r"re-plans $I_k, \dots, I_{n-1}$ every $t_f / n$",
    ),
    "plant": (
        9.4,
        3.9,
        3.4,
        1.5,
        "battery\n(the DFN plant, eqs. 1-7)\nsteps every $\\delta_t$ = 1 s",
    ),
    "ekf": (
        6.3,
        1.2,
        4.0,
        1.5,
        "EKF with forgetting $\\gamma$\non the surrogate (§3.2)\nupdates every $\\delta_t$",
    ),
}


def loop_diagram(ax=None):
    """Draw the closed loop of the paper's Fig. 2 as a block diagram.

    The battery (the DFN plant) is charged with the current :math:`I_k`; its
    measured voltage and current feed the EKF with forgetting, whose state estimate
    :math:`\\hat{\\mathbf x}_k = [\\hat s_k; \\hat{\\bar{\\mathbf x}}_k]` (SOC and ARX
    states of the surrogate) is the initial state of the shrinking-horizon MPC, which
    re-plans the rest of the charge on the surrogate and applies its first current.
    The charge time :math:`t_f`, the target SOC :math:`s_f` and the bounds enter the
    MPC from outside. Drawn with matplotlib only (no network, no image file).

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Drawn on; a new 10 x 4.2 in figure when omitted.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on (``ax.figure`` is its figure); the blocks are its
        ``patches`` (gids ``"mpc"``, ``"plant"``, ``"ekf"``), the blocks' and signals'
        labels its ``texts``.
    """
    from matplotlib.patches import FancyBboxPatch

    if ax is None:
        _, ax = pyplot().subplots(figsize=(10, 4.2), constrained_layout=True)
    ax.set_xlim(-0.6, 11.6)
    ax.set_ylim(-0.1, 5.3)
    ax.set_aspect("equal")
    ax.axis("off")
    colours = {"mpc": "#dbe8f6", "plant": "#f6e3d4", "ekf": "#e6f2e0"}
    for name, (x, y, w, h, text) in _BLOCKS.items():
        ax.add_patch(
            FancyBboxPatch(
                (x - w / 2, y - h / 2),
                w,
                h,
                boxstyle="round,pad=0.05",
                facecolor=colours[name],
                edgecolor="0.25",
                gid=name,
            )
        )
        ax.text(x, y, text, ha="center", va="center", fontsize=9.5)

    def arrow(start, end):
        ax.annotate(
            "",
            xy=end,
            xytext=start,
            arrowprops=dict(arrowstyle="-|>", color="0.2", lw=1.4, shrinkA=0, shrinkB=0),
        )

    def line(points):
        xs, ys = zip(*points, strict=True)
        ax.plot(xs, ys, color="0.2", lw=1.4)

    mpc, plant, ekf = _BLOCKS["mpc"], _BLOCKS["plant"], _BLOCKS["ekf"]
    gap = 0.08  # arrows stop short of the rounded boxes
    # MPC -> battery: the current
    arrow((mpc[0] + mpc[2] / 2 + gap, mpc[1]), (plant[0] - plant[2] / 2 - gap, plant[1]))
    ax.text(
        (mpc[0] + mpc[2] / 2 + plant[0] - plant[2] / 2) / 2,
        mpc[1] + 0.15,
        "current $I_k$",
        ha="center",
        va="bottom",
        fontsize=11,
    )
    # battery -> EKF: the measurements
    bottom = plant[1] - plant[3] / 2 - gap
    line([(plant[0], bottom), (plant[0], ekf[1])])
    arrow((plant[0], ekf[1]), (ekf[0] + ekf[2] / 2 + gap, ekf[1]))
    ax.text(
        plant[0] + 0.15,
        (bottom + ekf[1]) / 2 + 0.2,
        "measured\n$V_t$, $I$",
        ha="left",
        va="center",
        fontsize=11,
    )
    # EKF -> MPC: the state estimate
    line([(ekf[0] - ekf[2] / 2 - gap, ekf[1]), (mpc[0], ekf[1])])
    arrow((mpc[0], ekf[1]), (mpc[0], mpc[1] - mpc[3] / 2 - gap))
    ax.text(
        mpc[0] - 0.15,
        (ekf[1] + mpc[1] - mpc[3] / 2) / 2 + 0.1,
        "state estimate\n"
        r"$\hat{\mathbf{x}}_k = [\hat s_k;\ \hat{\bar{\mathbf{x}}}_k]$",
        ha="right",
        va="center",
        fontsize=11,
    )
    # the request, from outside the loop
    top = mpc[1] + mpc[3] / 2 + gap
    arrow((mpc[0], 5.25), (mpc[0], top))
    ax.text(
        mpc[0] + 0.15,
        (5.25 + top) / 2,
        r"$t_f$, $s_f$, bounds",
        ha="left",
        va="center",
        fontsize=10,
        color="0.3",
    )
    ax.set_title("The closed loop (the paper's Fig. 2)", fontsize=11)
    return ax
