"""The plotting package's foundations: pyplot without a display, saving, bare figures."""

from __future__ import annotations

import io

__all__ = ["explorer_figure", "png_bytes", "pyplot", "save"]


def pyplot():
    """``matplotlib.pyplot``, with a non-interactive backend instead of a Qt one."""
    import matplotlib

    if matplotlib.get_backend().lower().startswith("qt"):  # pragma: no cover
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path, dpi: int = 120) -> str:
    """Write a figure as PNG (no ``Software`` entry), atomically, creating its folder; close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
        The file to write.
    dpi : int

    Returns
    -------
    str
        The path written.
    """
    import os

    from agecharge_edu.storage import atomic_write

    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    png = {"dpi": dpi, "format": "png", "metadata": {"Software": None}}
    atomic_write(path, lambda tmp: fig.savefig(tmp, **png))
    pyplot().close(fig)
    return path


def explorer_figure():
    """(fig, axes): :func:`~agecharge_edu.plotting.results.plot_explorer`'s six panels on a bare ``Figure``."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 6.5), layout="constrained")
    return fig, fig.subplots(2, 3).ravel()


def png_bytes(fig, dpi: int = 90) -> bytes:
    """The figure as PNG bytes (for an ipywidgets ``Image`` or a page); ``dpi`` in 20-600."""
    if not (isinstance(dpi, int) and 20 <= dpi <= 600):
        raise ValueError(f"dpi must be an integer in [20, 600], got {dpi!r}")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()
