"""``agecharge-edu explore``: lecture 08's explorer as a local web app.

:func:`serve` writes a one-cell notebook that shows
:meth:`agecharge_edu.course.dashboard.Dashboard.standalone` and serves it with Voila on
``127.0.0.1`` only, each tab in its own kernel. A kernel runs any code it is sent, so the
URL carries a random token and a request whose ``Host`` is not the loopback is refused.
"""

from __future__ import annotations

import errno
import secrets
import signal
import socket
import sys
import tempfile
import threading

from agecharge_edu.lazy import require

__all__ = ["serve"]

#: The only address the app listens on.
_HOST = "127.0.0.1"


def _app_notebook(settings: dict | None = None, figures=None):
    """The notebook Voila serves: a title and one cell showing the dashboard with
    ``settings`` (validated) and the ``pareto.csv`` of ``figures`` (default: the kernel's)."""
    settings = _checked_settings(settings)
    import nbformat

    where = "" if figures is None else f"figures={str(figures)!r}, "
    nb = nbformat.v4.new_notebook()
    nb.metadata["title"] = "agecharge-edu explorer"
    nb.cells = [
        nbformat.v4.new_markdown_cell(
            "# agecharge-edu: the explorer\n\n"
            "Lecture 08's dashboard: change a control and the DFN charges again with that "
            "setting (a closed loop takes a few seconds). The figure shows the current, the "
            "SOC and voltage (DFN and estimate), the plating overpotential against its "
            "bound and the charge on the Pareto front of the sweep; the summary compares "
            "losses at the target SOC, with the minutes a short charge was run on past "
            "t_f. The observer control chooses the closed loop's filter: the forgetting "
            "factor gamma acts where it forgets (the paper's filter, on the paper's "
            "surrogate, forgets every state; the default, offset-free one only its voltage "
            "disturbance)."
        ),
        nbformat.v4.new_code_cell(
            "from agecharge_edu.course.dashboard import Dashboard\n\n"
            f"dashboard = Dashboard.standalone({where}**{settings!r}).show()"
        ),
    ]
    return nb


def _checked_settings(settings: dict | None) -> dict:
    """The dashboard's initial settings, checked before any server or optional package."""
    from agecharge_edu.course.dashboard import CONTROL_NAMES
    from agecharge_edu.course.explorer import Setting

    settings = dict(settings or {})
    unknown = set(settings) - set(CONTROL_NAMES)
    if unknown:
        raise ValueError(f"unknown setting(s) {sorted(unknown)}; use {list(CONTROL_NAMES)}")
    Setting(**settings).check_observer()
    return settings


def _check_port(port) -> None:
    if not (isinstance(port, int) and not isinstance(port, bool) and 1 <= port <= 65535):
        raise ValueError(f"port must be an integer in [1, 65535], got {port!r}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((_HOST, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ValueError(
                    f"port {port} on {_HOST} is in use: choose another with --port"
                ) from exc
            raise ValueError(f"cannot listen on {_HOST}:{port}: {exc.strerror}") from exc


def serve(port: int = 8866, open_browser: bool = True, settings: dict | None = None, log=print):
    """Serve the explorer on ``http://127.0.0.1:<port>/?token=...`` until Ctrl-C or SIGTERM.

    Parameters
    ----------
    port : int
        TCP port, 1-65535, free on 127.0.0.1.
    open_browser : bool
        Open the page in the default browser once the server listens.
    settings : dict, optional
        Initial values of the dashboard's controls.
    log : callable
        Receives the progress lines and the URL.

    Raises
    ------
    ValueError
        A setting is invalid, or ``port`` is out of range, in use or not allowed.
    ImportError
        Voila, ipywidgets or ipykernel is not installed (the ``course`` extra).
    """
    from agecharge_edu.config import figures_dir

    settings = _checked_settings(settings)
    _check_port(port)
    # before anything imports them: one message names them all
    require(("voila.app", "ipywidgets", "ipykernel", "nbformat"), "agecharge-edu explore")
    import nbformat
    from voila.app import Voila

    nb = _app_notebook(settings, figures=figures_dir())  # the clone's, seen from here
    # identified here, into the disk cache the kernel reads (a first page would wait)
    from agecharge_edu.course.explorer import Explorer, Setting
    from agecharge_edu.plant.dfn import DFN

    choice = Setting(**settings).surrogate
    log(f"surrogate {choice!r}: identifying once (then cached on disk) ...")
    Explorer(DFN()).surrogate(choice)

    token = secrets.token_urlsafe(24)
    url = f"http://{_HOST}:{port}/?token={token}"
    with tempfile.TemporaryDirectory(prefix="agecharge-explore-") as folder:
        path = f"{folder}/explorer.ipynb"
        nbformat.write(nb, path)
        app = Voila()
        try:
            app.initialize(
                [
                    path,
                    f"--port={port}",
                    f"--Voila.ip={_HOST}",
                    "--Voila.port_retries=0",
                    "--Voila.open_browser=False",  # Voila's would open the URL without the token
                    f"--Voila.token={token}",
                    "--show_tracebacks=True",
                    "--theme=light",
                ]
            )
            # Voila allows any Host header; the loopback names only (no DNS rebinding)
            app.tornado_settings = {**app.tornado_settings, "allow_remote_access": False}
            log(f"agecharge-edu explore: serving at {url} (Ctrl-C to stop)")
            sys.stdout.flush()  # the URL shows at once, also through a pipe
            if open_browser:
                import webbrowser

                threading.Timer(1.0, webbrowser.open, [url]).start()
            previous = signal.signal(signal.SIGINT, _stop_on_ctrl_c(app))
            try:
                app.start()  # returns after Ctrl-C or SIGTERM, its kernels shut down
            finally:
                signal.signal(signal.SIGINT, previous)
        except KeyboardInterrupt:  # Ctrl-C before Voila's loop runs
            pass
    log("agecharge-edu explore: stopped")


def _stop_on_ctrl_c(app):
    """A SIGINT handler that stops Voila's loop as its own SIGTERM handler does.

    A KeyboardInterrupt raised wherever the loop happens to be can leave it unable to
    shut its kernels down; stopping the loop from a callback lets ``Voila.start`` shut
    them down and return. Before the loop runs, Ctrl-C is a KeyboardInterrupt.
    """

    def handler(sig, frame):
        loop = getattr(app, "ioloop", None)
        if loop is None:
            raise KeyboardInterrupt
        loop.add_callback_from_signal(loop.stop)

    return handler
