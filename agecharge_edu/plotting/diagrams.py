"""The paper's Figs. 1 (the surrogate) and 2 (the closed loop) as block diagrams."""

from __future__ import annotations

from agecharge_edu.plotting.base import pyplot

__all__ = ["loop_diagram", "surrogate_diagram"]


class _Diagram:
    """A block diagram on ``ax`` (a new figure of ``figsize`` when None), without axes."""

    def __init__(self, ax, figsize, xlim, ylim, lw):
        if ax is None:
            _, ax = pyplot().subplots(figsize=figsize, constrained_layout=True)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal")
        ax.axis("off")
        self.ax, self.lw = ax, lw

    def blocks(self, blocks: dict, colours: dict, fontsize: float):
        """Each block ``name -> (x, y, width, height, text)``: a rounded box (gid ``name``)."""
        from matplotlib.patches import FancyBboxPatch

        for name, (x, y, w, h, text) in blocks.items():
            self.ax.add_patch(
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
            self.ax.text(x, y, text, ha="center", va="center", fontsize=fontsize)

    def arrow(self, start, end):
        """An arrow from ``start`` to ``end``."""
        self.ax.annotate(
            "",
            xy=end,
            xytext=start,
            arrowprops=dict(arrowstyle="-|>", color="0.2", lw=self.lw, shrinkA=0, shrinkB=0),
        )

    def line(self, points):
        """A plain line through ``points``."""
        xs, ys = zip(*points, strict=True)
        self.ax.plot(xs, ys, color="0.2", lw=self.lw)


#: The blocks of Fig. 1: name -> (x centre, y centre, width, height, text).
_SURROGATE_BLOCKS = {
    "arx": (
        4.6,
        3.7,
        3.6,
        1.3,
        "ARX model (eq. 10)\n"
        r"$\hat{\bar{\mathbf{y}}}_k = \mathbf{B}_{\rm ARX}(q)\,I_k"
        r" - \mathbf{A}_{\rm ARX}(q)\,\bar{\mathbf{y}}_k$",
    ),
    "coulomb": (
        3.6,
        1.3,
        2.9,
        1.3,
        "Coulomb count (eq. 9)\n"
        r"$s_{k+1} = s_k + \delta_t I_k / C_b$",
    ),
    "map": (6.55, 1.3, 1.9, 1.3, "static map\n" r"$\mathbf{h}(s_k)$"),
}


def surrogate_diagram(ax=None):
    """Draw the surrogate of the paper's Fig. 1 (eqs. 8-10) as a block diagram.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Drawn on; a new 10 x 3.8 in figure when omitted.

    Returns
    -------
    matplotlib.axes.Axes
    """
    from matplotlib.patches import Circle

    d = _Diagram(ax, (10, 3.8), (0.0, 11.9), (0.2, 4.8), lw=1.3)
    ax, arrow, line = d.ax, d.arrow, d.line
    d.blocks(_SURROGATE_BLOCKS, {"arx": "#dbe8f6", "coulomb": "#e6f2e0", "map": "#e6f2e0"}, 10)
    arx, cou, hmap = (
        _SURROGATE_BLOCKS["arx"],
        _SURROGATE_BLOCKS["coulomb"],
        _SURROGATE_BLOCKS["map"],
    )
    split = 1.35  # where the current branches
    ax.text(0.15, 2.5, r"$I_k$", ha="left", va="center", fontsize=13)
    ax.text(0.15, 2.05, "current", ha="left", va="center", fontsize=9, color="0.35")
    line([(0.65, 2.5), (split, 2.5)])
    ax.plot([split], [2.5], "o", color="0.2", ms=4)
    line([(split, 2.5), (split, arx[1])])
    arrow((split, arx[1]), (arx[0] - arx[2] / 2 - 0.05, arx[1]))
    line([(split, 2.5), (split, cou[1])])
    arrow((split, cou[1]), (cou[0] - cou[2] / 2 - 0.05, cou[1]))
    start, end = (cou[0] + cou[2] / 2 + 0.05, cou[1]), (hmap[0] - hmap[2] / 2 - 0.05, hmap[1])
    arrow(start, end)
    mid = ((start[0] + end[0]) / 2 + 0.0, (start[1] + end[1]) / 2 + 0.18)
    ax.text(*mid, r"$s_k$", ha="center", va="bottom", fontsize=11)
    # the sum, eq. (8)
    sx, sy, r = 8.45, 2.5, 0.28
    ax.add_patch(Circle((sx, sy), r, facecolor="white", edgecolor="0.2", lw=1.3, gid="sum"))
    ax.text(sx, sy, "+", ha="center", va="center", fontsize=14)
    line([(arx[0] + arx[2] / 2 + 0.05, arx[1]), (sx, arx[1])])
    arrow((sx, arx[1]), (sx, sy + r))
    ax.text(sx + 0.1, (arx[1] + sy + r) / 2, r"$\bar{\mathbf{y}}_k$", ha="left", fontsize=12)
    line([(hmap[0] + hmap[2] / 2 + 0.05, hmap[1]), (sx, hmap[1])])
    arrow((sx, hmap[1]), (sx, sy - r))
    ax.text(sx + 0.1, (hmap[1] + sy - r) / 2, r"$\mathbf{h}(s_k)$", ha="left", fontsize=12)
    arrow((sx + r, sy), (10.0, sy))
    ax.text(10.05, sy, r"$\mathbf{y}_k$", ha="left", va="center", fontsize=13)
    ax.text(
        10.75,
        sy - 0.4,
        r"$\mathbf{y}_k = \bar{\mathbf{y}}_k + \mathbf{h}(s_k)$ (eq. 8)",
        ha="center",
        va="top",
        fontsize=9,
    )
    ax.text(
        10.75,
        sy - 0.85,
        "[voltage, eta2, sn_surf,\nsp_surf, ce0, ceL]",
        ha="center",
        va="top",
        fontsize=8,
        color="0.35",
    )
    ax.set_title("The surrogate (the paper's Fig. 1)", fontsize=11)
    return ax


#: The blocks of Fig. 2: name -> (x centre, y centre, width, height, text).
_LOOP_BLOCKS = {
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
    """Draw the closed loop of the paper's Fig. 2 (MPC, battery, EKF) as a block diagram.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Drawn on; a new 10 x 4.2 in figure when omitted.

    Returns
    -------
    matplotlib.axes.Axes
        The blocks are its ``patches`` (gids ``"mpc"``, ``"plant"``, ``"ekf"``).
    """
    d = _Diagram(ax, (10, 4.2), (-0.6, 11.6), (-0.1, 5.3), lw=1.4)
    ax, arrow, line = d.ax, d.arrow, d.line
    d.blocks(_LOOP_BLOCKS, {"mpc": "#dbe8f6", "plant": "#f6e3d4", "ekf": "#e6f2e0"}, 9.5)
    mpc, plant, ekf = _LOOP_BLOCKS["mpc"], _LOOP_BLOCKS["plant"], _LOOP_BLOCKS["ekf"]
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
