"""Linear-systems views of a surrogate (or of the linearised DFN) with python-control."""

from __future__ import annotations

import control
import numpy as np
import pandas as pd

__all__ = ["channel_table", "pole_table"]


def pole_table(sys: control.StateSpace) -> pd.DataFrame:
    """Poles of a discrete system with their magnitude and time constant.

    The time constant of a pole ``p`` is ``-dt / ln|p|`` [s] (infinite on the unit
    circle, zero at the origin).

    Returns
    -------
    pandas.DataFrame
        Columns ``pole``, ``magnitude``, ``time_constant_s``, sorted slowest first.
    """
    if not sys.isdtime(strict=True):
        raise ValueError("sys must be a discrete-time control.StateSpace")
    poles = np.asarray(sys.poles())
    mag = np.abs(poles)
    with np.errstate(divide="ignore"):
        tau = np.where(mag > 0, -sys.dt / np.log(np.minimum(mag, 1 - 1e-16)), 0.0)
    tau = np.where(mag >= 1 - 1e-12, np.inf, tau)
    df = pd.DataFrame({"pole": poles, "magnitude": mag, "time_constant_s": tau})
    return df.sort_values("magnitude", ascending=False, ignore_index=True)


def channel_table(sys: control.StateSpace) -> pd.DataFrame:
    """Per output channel: DC gain from the input and the channel's zeros.

    (Transmission zeros of the whole non-square system are not defined, so the
    zeros are those of each single-input single-output channel.)

    Returns
    -------
    pandas.DataFrame
        Indexed by output, columns ``dc_gain`` and ``zeros``.
    """
    rows = []
    for k, name in enumerate(sys.output_labels):
        channel = sys[k, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = np.squeeze(control.dcgain(channel))
        zeros = np.asarray(channel.zeros())
        rows.append(dict(output=name, dc_gain=float(np.real(gain)), zeros=np.round(zeros, 5)))
    return pd.DataFrame(rows).set_index("output")
