"""The default observer's step compiled with numba: :class:`CompiledObserver`.

The closed loop's observer (the ``"disturbance"`` design on an SOC-scheduled surrogate,
:func:`~agecharge_edu.estimation.filters.scheduled_filter`) updates an 8-state EKF and
propagates the surrogate's other states every second. In numpy that is dozens of small
array operations a step, each paying Python's and numpy's overhead;
``compiled_loops.ekf_step`` does the same arithmetic, in
the same order, as one compiled call. The numpy filter
(:class:`~agecharge_edu.estimation.kalman.KalmanFilter`) stays the reference, chosen
with ``ObserverSettings(kernel="numpy")``; the two agree to rounding, not bit for bit
(their sums run in different orders), and ``tests/test_observer_kernel.py`` holds them
to it, step by step and over whole closed loops.

numba is imported on first use (:func:`agecharge_edu.config.compiled_module`), with its
cache in the package's cache folder.
"""

from __future__ import annotations

import math

import numpy as np

from agecharge_edu.estimation.filters import VoltageMap
from agecharge_edu.surrogate.scheduled import segment_polynomials

__all__ = ["KERNELS", "CompiledObserver", "compiled_supported"]

#: The observer kernels: ``"auto"`` (compiled where :func:`compiled_supported`), and the two.
KERNELS = ("auto", "numba", "numpy")


def _loops():
    from agecharge_edu.config import compiled_module

    return compiled_module("agecharge_edu.estimation.compiled_loops")


def compiled_supported(observer) -> str | None:
    """Why ``observer`` cannot take the compiled step, or None when it can.

    Parameters
    ----------
    observer : agecharge_edu.estimation.designs.SurrogateEKF

    Returns
    -------
    str or None
        None for the ``"disturbance"`` design on an SOC-scheduled surrogate whose rest
        voltage evaluates exactly as scipy's spline; else the reason.
    """
    if observer.spec.name != "disturbance" or observer.carried is None:  # the built-in design
        return "the compiled step is the 'disturbance' design's on an SOC-scheduled surrogate"
    if not VoltageMap(observer.surrogate).exact:
        return "the surrogate's rest-voltage spline does not evaluate exactly in floats"
    return None


class CompiledObserver:
    """The compiled step of one :class:`~agecharge_edu.estimation.designs.SurrogateEKF`.

    Parameters
    ----------
    observer : agecharge_edu.estimation.designs.SurrogateEKF
        An observer :func:`compiled_supported` accepts (else ValueError); its filter's
        numbers are read once, here.
    """

    def __init__(self, observer):
        why = compiled_supported(observer)
        if why is not None:
            raise ValueError(f"observer: {why}; use kernel='numpy'")
        sur, kf = observer.surrogate, observer.kf
        states = observer.carried
        dyn = states[1:] - 1
        voltage = VoltageMap(sur)
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        w = 1.0 / np.sqrt(kf.gamma)  # as KalmanFilter forms it
        self.observer = observer
        self._consts = (
            f(sur.input_scales_A),
            f(sur.schedule),
            f(segment_polynomials(sur.schedule)),
            f(voltage.breaks),
            f(voltage.coefficients),
            f(kf.A),
            float(kf.B[0, 0]),
            f(kf.Q),
            float(kf.R[0, 0]),
            f(np.outer(w, w)),  # the filter's per-state forgetting, W P W
            f(sur.B[:, dyn, :]),
            f(sur.C[:, 0, dyn]),
            f(sur.D[:, 0, :]),
            f(sur.A),
            f(sur.B),
            np.ascontiguousarray(states, dtype=np.int64),
        )
        self._step = _loops().ekf_step
        self._args = {cons: (*self._consts, cons) for cons in (False, True)}  # packed once

    def step(self, current: float, voltage: float) -> float | None:
        """One second's update on ``current`` [A] and the measured ``voltage`` [V].

        Returns
        -------
        float or None
            The model's voltage after the update (:meth:`~agecharge_edu.estimation.designs.SurrogateEKF.voltage`), or None
            when the step is not the compiled one's to take (a missing measurement, or
            consider states other than the SOC): the numpy filter then takes it.
        """
        kf, observer = self.observer.kf, self.observer
        if not math.isfinite(voltage) or kf.consider not in ((), (0,)):
            return None
        x_post, P_post, L, e, Sigma, x_prior, P_prior, full, v_post = self._step(
            kf.x_prior, kf.P_prior, observer.full, float(current), float(voltage),
            self._args[kf.consider == (0,)],
        )  # fmt: skip
        kf.x_post, kf.P_post, kf.K = x_post, P_post, L[:, None]
        kf.innovation, kf.Sigma = np.array([e]), np.array([[Sigma]])
        kf.x_prior, kf.P_prior = x_prior, P_prior
        observer.full = full
        return v_post
