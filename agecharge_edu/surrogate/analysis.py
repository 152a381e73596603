"""Linear-systems views of a surrogate (or of the linearised DFN) with python-control."""

from __future__ import annotations

import control
import numpy as np
import pandas as pd

__all__ = ["channel_table", "frequency_response", "pole_table"]


def pole_table(sys: control.StateSpace) -> pd.DataFrame:
    """Poles of a discrete system with their magnitude and time constant ``-dt / ln|p|`` [s].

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
    """Per output channel: DC gain from the input and the channel's (SISO) zeros.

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


def frequency_response(sys: control.StateSpace, omega, input: int = 0) -> np.ndarray:
    """Frequency response of every output to one input of a discrete system, cheaply.

    ``H(z) = C (z I - A)^{-1} b + d`` at ``z = exp(j omega dt)``, as the modal sum
    ``d + sum_i (C v_i) (w_i^T b) / (z - lambda_i)`` when the eigenvectors are well
    conditioned, else by a solve per frequency.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time.
    omega : array_like
        Frequencies [rad/s], ``0 <= omega <= pi / dt``.
    input : int
        The input's index.

    Returns
    -------
    ndarray, complex, (noutputs, len(omega))

    Raises
    ------
    ValueError
        A continuous system, no such input, or frequencies outside ``[0, pi / dt]``.
    """
    if not sys.isdtime(strict=True):
        raise ValueError("sys must be a discrete-time control.StateSpace")
    if not 0 <= input < sys.ninputs:
        raise ValueError(f"input must be in 0..{sys.ninputs - 1}, got {input}")
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if (
        np.any(~np.isfinite(omega))
        or np.any(omega < 0)
        or np.any(omega > np.pi / sys.dt * (1 + 1e-12))
    ):
        raise ValueError(f"omega must lie in [0, pi/dt] = [0, {np.pi / sys.dt:.4g}] rad/s")
    A, C = np.asarray(sys.A, dtype=float), np.asarray(sys.C, dtype=float)
    b, d = np.asarray(sys.B, dtype=float)[:, input], np.asarray(sys.D, dtype=float)[:, input]
    z = np.exp(1j * omega * sys.dt)
    if A.shape[0] == 0:
        return np.repeat(d[:, None], z.size, axis=1).astype(complex)
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        residues = (C @ V) * np.linalg.solve(V, b)  # (noutputs, n): (C v_i)(w_i^T b)
        return residues @ (1.0 / (z[None, :] - lam[:, None])) + d[:, None]
    eye = np.eye(A.shape[0])
    x = np.stack([np.linalg.solve(zk * eye - A, b) for zk in z], axis=1)
    return C @ x + d[:, None]
