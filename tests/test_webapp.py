"""``agecharge-edu explore`` refuses what it cannot serve before it starts a server (the
server itself is tested in a real browser: tests/test_browser.py)."""

import socket
import sys

import pytest

from agecharge_edu.cli import main
from agecharge_edu.course.webapp import _HOST, _app_notebook


@pytest.mark.parametrize("port", ["0", "70000"])
def test_a_port_out_of_range_is_refused(port, capsys):
    assert main(["explore", "--port", port, "--no-browser"]) == 2
    assert f"port must be an integer in [1, 65535], got {port}" in capsys.readouterr().err


def test_a_port_in_use_is_refused_with_a_hint(capsys):
    with socket.socket() as busy:
        busy.bind((_HOST, 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["explore", "--port", str(port), "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert f"port {port} on 127.0.0.1 is in use: choose another with --port" in err


def test_bad_initial_settings_are_refused_before_serving(capsys):
    assert main(["explore", "--intervals", "5", "--no-browser", "--port", "1"]) == 2
    assert "n_intervals must be an integer in [10, 100], got 5" in capsys.readouterr().err


def test_the_app_notebook_shows_the_dashboard_with_its_settings():
    pytest.importorskip("nbformat")  # the course extra
    nb = _app_notebook({"n_intervals": 20, "t_final_min": 90.0})
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    assert code == [
        "from agecharge_edu.course.dashboard import Dashboard\n\n"
        "dashboard = Dashboard.standalone(**{'n_intervals': 20, 't_final_min': 90.0}).show()"
    ]
    with pytest.raises(ValueError, match="unknown"):
        _app_notebook({"t_final": 90.0})
    (cell,) = [c.source for c in _app_notebook({}, figures="/clone/figures").cells[1:]]
    assert "Dashboard.standalone(figures='/clone/figures', **{}).show()" in cell


def test_a_port_the_user_may_not_open_is_a_clear_error(capsys, monkeypatch):
    def refuse(self, address):  # what a port below 1024 gives a user who is not root
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(socket.socket, "bind", refuse)
    assert main(["explore", "--port", "80", "--no-browser"]) == 2
    assert "cannot listen on 127.0.0.1:80: Permission denied" in capsys.readouterr().err


def test_without_voila_the_command_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "voila.app", None)  # the import fails
    with socket.socket() as probe:
        probe.bind((_HOST, 0))
        port = probe.getsockname()[1]  # free once closed
    assert main(["explore", "--port", str(port), "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert "agecharge-edu explore needs voila" in err  # and whatever else is missing
    assert "pip install 'agecharge-edu[course]'" in err


def test_the_surrogate_is_identified_before_the_server_starts(monkeypatch):
    """On an empty cache the first page load would wait for the identification: the
    command identifies the initial setting's surrogate (into the disk cache the
    kernel reads) before it serves."""
    pytest.importorskip("voila")  # the course extra
    from agecharge_edu.course import webapp
    from agecharge_edu.course.explorer import Explorer, Setting

    class Identified(Exception):
        pass

    asked = []

    def surrogate(self, choice):
        asked.append(choice)
        raise Identified  # stop before a server starts

    monkeypatch.setattr(Explorer, "surrogate", surrogate)
    with socket.socket() as probe:
        probe.bind((_HOST, 0))
        port = probe.getsockname()[1]
    lines = []
    with pytest.raises(Identified):
        webapp.serve(port=port, open_browser=False, log=lines.append)
    assert asked == [Setting().surrogate]
    assert "identifying once (then cached on disk)" in lines[0]


def test_an_observer_the_surrogate_cannot_carry_is_refused_before_serving():
    pytest.importorskip("nbformat")  # the course extra
    with pytest.raises(ValueError, match=r"observer 'paper' is tuned by the paper ARX"):
        _app_notebook({"strategy": "closed-loop", "observer": "paper"})
    settings = {"strategy": "closed-loop", "observer": "paper", "surrogate": "paper (eq. 24)"}
    (cell,) = [c.source for c in _app_notebook(settings).cells if c.cell_type == "code"]
    assert "'observer': 'paper'" in cell
