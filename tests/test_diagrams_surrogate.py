"""The paper's Fig. 1, the surrogate, drawn as a block diagram."""

import matplotlib

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402

from agecharge_edu import plotting  # noqa: E402
from agecharge_edu.plotting import surrogate_diagram  # noqa: E402


def _labels(ax):
    return " ".join(t.get_text() for t in ax.texts)


def test_the_surrogate_diagram_draws_both_branches_and_their_sum():
    ax = surrogate_diagram()
    text = _labels(ax)
    for label in ("ARX model (eq. 10)", "Coulomb count (eq. 9)", "static map", "(eq. 8)", "+"):
        assert label in text, label
    for symbol in (r"$I_k$", r"$s_k$", r"$\bar{\mathbf{y}}_k$", r"$\mathbf{h}(s_k)$"):
        assert symbol in text, symbol
    gids = {p.get_gid() for p in ax.patches}
    assert {"arx", "coulomb", "map", "sum"} <= gids
    arrows = [c for c in ax.get_children() if type(c).__name__ == "Annotation"]
    assert len(arrows) >= 6  # I -> ARX, I -> count, s -> h, ybar -> sum, h -> sum, sum -> y
    ax.figure.canvas.draw()  # renders (the mathtext parses)
    plotting.pyplot().close(ax.figure)


def test_the_surrogate_diagram_draws_on_a_given_axes():
    fig = Figure()
    ax = fig.subplots()
    assert surrogate_diagram(ax) is ax
    assert plotting.surrogate_diagram is surrogate_diagram
    fig.canvas.draw()
