"""The paper's Fig. 1 as a block diagram: the surrogate, eqs. (8)-(10), drawn locally."""

from __future__ import annotations

from agecharge_edu.plotting.base import pyplot

__all__ = ["surrogate_diagram"]

#: The blocks of the diagram: name -> (x centre, y centre, width, height, text).
_BLOCKS = {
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
    """Draw the surrogate of the paper's Fig. 1 as a block diagram.

    The current :math:`I_k` drives two branches: the ARX model of eq. (10), whose
    output is the dynamic part :math:`\\bar{\\mathbf y}_k`, and the Coulomb count of
    eq. (9), whose SOC :math:`s_k` feeds the static map :math:`\\mathbf h(s)`. Their
    sum is the surrogate's output, eq. (8): the voltage and the five virtual outputs.
    Drawn with matplotlib only (no network, no image file).

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Drawn on; a new 10 x 3.8 in figure when omitted.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on (``ax.figure`` is its figure); the blocks' and signals'
        labels are its ``texts``.
    """
    from matplotlib.patches import Circle, FancyBboxPatch

    if ax is None:
        _, ax = pyplot().subplots(figsize=(10, 3.8), constrained_layout=True)
    ax.set_xlim(0.0, 11.9)
    ax.set_ylim(0.2, 4.8)
    ax.set_aspect("equal")
    ax.axis("off")
    for name, (x, y, w, h, text) in _BLOCKS.items():
        colour = "#dbe8f6" if name == "arx" else "#e6f2e0"
        ax.add_patch(
            FancyBboxPatch(
                (x - w / 2, y - h / 2),
                w,
                h,
                boxstyle="round,pad=0.05",
                facecolor=colour,
                edgecolor="0.25",
                gid=name,
            )
        )
        ax.text(x, y, text, ha="center", va="center", fontsize=10)

    def arrow(start, end, label=None, offset=(0.0, 0.18), ha="center"):
        ax.annotate(
            "",
            xy=end,
            xytext=start,
            arrowprops=dict(arrowstyle="-|>", color="0.2", lw=1.3, shrinkA=0, shrinkB=0),
        )
        if label:
            mx, my = (start[0] + end[0]) / 2 + offset[0], (start[1] + end[1]) / 2 + offset[1]
            ax.text(mx, my, label, ha=ha, va="bottom", fontsize=11)

    def line(points):
        xs, ys = zip(*points, strict=True)
        ax.plot(xs, ys, color="0.2", lw=1.3)

    arx, cou, hmap = _BLOCKS["arx"], _BLOCKS["coulomb"], _BLOCKS["map"]
    split = 1.35  # where the current branches
    ax.text(0.15, 2.5, r"$I_k$", ha="left", va="center", fontsize=13)
    ax.text(0.15, 2.05, "current", ha="left", va="center", fontsize=9, color="0.35")
    line([(0.65, 2.5), (split, 2.5)])
    ax.plot([split], [2.5], "o", color="0.2", ms=4)
    line([(split, 2.5), (split, arx[1])])
    arrow((split, arx[1]), (arx[0] - arx[2] / 2 - 0.05, arx[1]))
    line([(split, 2.5), (split, cou[1])])
    arrow((split, cou[1]), (cou[0] - cou[2] / 2 - 0.05, cou[1]))
    arrow((cou[0] + cou[2] / 2 + 0.05, cou[1]), (hmap[0] - hmap[2] / 2 - 0.05, hmap[1]), r"$s_k$")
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
