"""The paper's Fig. 2, the closed loop, drawn as a block diagram."""

import matplotlib

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402

from agecharge_edu import plotting  # noqa: E402
from agecharge_edu.plotting import loop_diagram  # noqa: E402


def _labels(ax):
    return " ".join(t.get_text() for t in ax.texts)


def test_the_loop_diagram_draws_the_three_blocks_and_the_signals_between_them():
    ax = loop_diagram()
    text = _labels(ax)
    for label in ("MPC", "DFN", "EKF", "current $I_k$", "$V_t$, $I$", "state estimate"):
        assert label in text, label
    assert {p.get_gid() for p in ax.patches} >= {"mpc", "plant", "ekf"}
    arrows = [c for c in ax.get_children() if type(c).__name__ == "Annotation"]
    assert len(arrows) >= 4  # MPC -> battery -> EKF -> MPC, and the request into the MPC
    ax.figure.canvas.draw()  # renders (the mathtext parses)
    plotting.pyplot().close(ax.figure)


def test_the_loop_diagram_draws_on_a_given_axes():
    fig = Figure()
    ax = fig.subplots()
    assert loop_diagram(ax) is ax
    assert plotting.loop_diagram is loop_diagram
    fig.canvas.draw()
