"""``agecharge-edu explore``: lecture 07's explorer as a local web app.

:func:`serve` writes a one-cell notebook that shows
:meth:`agecharge_edu.course.dashboard.Dashboard.standalone` and serves it with Voila on
``127.0.0.1`` only. Each browser tab gets its own kernel, runs the cell (a first
charge, a few seconds) and shows the dashboard without the code: the controls, a
``computing...`` status and a progress bar while a charge runs, the summary line and
the figure. A setting the explorer refuses shows its message in the page; the server
keeps running. Ctrl-C or SIGTERM stops the server and its kernels.

A kernel runs whatever code it is sent, so the server is closed to other pages: the
URL carries a random token (a request without it is refused), and a request whose
``Host`` is not the loopback address is refused too (DNS rebinding: Voila itself
allows any host).

Voila rather than a panel or bokeh app: Voila serves the very ipywidgets dashboard
that lecture 07 shows, so the notebook and the app are one piece of code (a panel
app would be a second dashboard to keep in step with the first), and its page loads
everything from the local server, nothing from a CDN.
"""

from __future__ import annotations

import errno
import secrets
import socket
import sys
import tempfile
import threading

from agecharge_edu.lazy import require

__all__ = ["serve"]

#: The only address the app listens on.
_HOST = "127.0.0.1"


def _app_notebook(settings: dict | None = None, figures=None):
    """The notebook Voila serves: a title and one cell showing the dashboard.

    Parameters
    ----------
    settings : dict, optional
        Initial values of the dashboard's controls (fields of
        :class:`agecharge_edu.course.explorer.Setting`), validated here.
    figures : path, optional
        The folder of the sweep's ``pareto.csv`` for the Pareto panel (default: the
        kernel's own :func:`agecharge_edu.config.figures_dir`).

    Returns
    -------
    nbformat.NotebookNode
    """
    settings = _checked_settings(settings)
    import nbformat

    where = "" if figures is None else f"figures={str(figures)!r}, "
    nb = nbformat.v4.new_notebook()
    nb.metadata["title"] = "agecharge-edu explorer"
    nb.cells = [
        nbformat.v4.new_markdown_cell(
            "# agecharge-edu: the explorer\n\n"
            "Lecture 07's dashboard: change a control and the DFN charges again with that "
            "setting (a closed loop takes a few seconds). The figure shows the current, the "
            "SOC and voltage (DFN and estimate), the plating overpotential against its "
            "bound and the charge on the Pareto front of the sweep."
        ),
        nbformat.v4.new_code_cell(
            "from agecharge_edu.course.dashboard import Dashboard\n\n"
            f"dashboard = Dashboard.standalone({where}**{settings!r}).show()"
        ),
    ]
    return nb


def _checked_settings(settings: dict | None) -> dict:
    """The dashboard's initial settings, checked (a bad value fails here, before a
    server starts and before any optional package is needed)."""
    from agecharge_edu.course.dashboard import CONTROL_NAMES
    from agecharge_edu.course.explorer import Setting

    settings = dict(settings or {})
    unknown = set(settings) - set(CONTROL_NAMES)
    if unknown:
        raise ValueError(f"unknown setting(s) {sorted(unknown)}; use {list(CONTROL_NAMES)}")
    Setting(**settings)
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


def _require_app_packages() -> None:
    require(("voila.app", "ipywidgets", "ipykernel", "nbformat"), "agecharge-edu explore")


def serve(port: int = 8866, open_browser: bool = True, settings: dict | None = None, log=print):
    """Serve the explorer on ``http://127.0.0.1:<port>/?token=...`` until Ctrl-C or SIGTERM.

    Parameters
    ----------
    port : int
        TCP port, 1-65535, free on 127.0.0.1 (default 8866, Voila's).
    open_browser : bool
        Open the page in the default browser once the server listens.
    settings : dict, optional
        Initial values of the dashboard's controls (``_app_notebook``).
    log : callable
        Receives a line before the surrogate of the initial setting is identified
        (once, then read from the disk cache), the line with the URL, and one when the
        server has stopped.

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
    _require_app_packages()  # before anything imports them: one message names them all
    import nbformat
    from voila.app import Voila

    nb = _app_notebook(settings, figures=figures_dir())  # the clone's, seen from here
    # identified here, into the disk cache the kernel reads: a first page load on an
    # empty cache would otherwise wait for the identification (a minute or more)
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
            app.start()  # returns after Ctrl-C or SIGTERM, its kernels shut down
        except KeyboardInterrupt:  # Ctrl-C before Voila's own loop catches it
            pass
    log("agecharge-edu explore: stopped")
