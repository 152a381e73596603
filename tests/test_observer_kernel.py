"""The compiled observer step (agecharge_edu.estimation.compiled) against the numpy filter.

The closed loop's observer, the ``"disturbance"`` design on the SOC-scheduled surrogate,
runs as one compiled call a step by default; the numpy
:class:`~agecharge_edu.estimation.kalman.KalmanFilter` is the reference. They agree to
rounding, step by step (every quantity the filter keeps) and over whole closed loops.
"""

import pathlib
import warnings

import numba
import numpy as np
import pytest

from agecharge_edu.charging.charger import ChargerSettings
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.estimation.compiled import CompiledObserver, compiled_supported
from agecharge_edu.estimation.designs import ObserverSettings, SurrogateEKF
from agecharge_edu.estimation.kalman import MissingMeasurementWarning


def _readings(n=1500, seed=3):
    """A charge's readings: fast charge, a discharge pulse, rests, noise on the voltage."""
    rng = np.random.default_rng(seed)
    current = np.r_[np.full(400, 7.5), np.zeros(60), np.full(80, -4.0), np.full(n - 540, 3.0)]
    current = current + rng.normal(0.0, 0.05, n)
    voltage = 3.65 + 0.35 * np.arange(n) / n + 0.02 * np.tanh(current / 5.0)
    return current, voltage + rng.normal(0.0, 1e-3, n)


def _run(surrogate, kernel, current, voltage, gamma=0.999):
    ekf = SurrogateEKF(surrogate, "disturbance", gamma=gamma, soc0=0.2, kernel=kernel)
    ekf.start(float(surrogate.h(0.2)[0]))
    trace = []
    for i, v in zip(current, voltage, strict=True):
        ekf.update(float(i), float(v))
        kf = ekf.kf
        trace.append(
            np.concatenate(
                [
                    ekf.state,
                    kf.x_post,
                    kf.P_prior.ravel(),
                    kf.P_post.ravel(),
                    kf.K.ravel(),
                    kf.innovation,
                    kf.Sigma.ravel(),
                    [ekf.voltage(float(i))],
                ]
            )  # fmt: skip
        )
    return ekf, np.array(trace)


def test_the_settings_name_the_kernels():
    with pytest.raises(ValueError, match="kernel must be one of"):
        ObserverSettings(kernel="fortran")
    with pytest.raises(ValueError, match="observer_kernel must be one of"):
        ChargerSettings(observer_kernel="c")
    assert ObserverSettings().kernel == "auto" and ChargerSettings().observer_kernel == "auto"


@pytest.mark.slow
def test_auto_compiles_the_default_design_only(scheduled, surrogate):
    assert SurrogateEKF(scheduled, "disturbance").kernel == "numba"
    assert SurrogateEKF(scheduled, "disturbance", kernel="numpy").kernel == "numpy"
    for design in ("paper", "coulomb", "disturbance"):  # the paper ARX: the numpy filter
        observer = SurrogateEKF(surrogate, design)
        assert observer.kernel == "numpy" and compiled_supported(observer) is not None
    with pytest.raises(ValueError, match="kernel='numpy'"):
        SurrogateEKF(surrogate, "paper", kernel="numba")


@pytest.mark.slow
@pytest.mark.parametrize("gamma", [1.0, 0.999, 0.98])
def test_the_compiled_step_is_the_numpy_filter_to_rounding(scheduled, gamma):
    current, voltage = _readings()
    _, ref = _run(scheduled, "numpy", current, voltage, gamma)
    ekf, got = _run(scheduled, "numba", current, voltage, gamma)
    assert ekf.kernel == "numba"
    scale = np.max(np.abs(ref), axis=0) + 1e-300  # each quantity's size over the charge
    assert np.max(np.abs(got - ref) / scale) < 1e-9  # every quantity, every step
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) < 1e-13  # the SOC
    assert np.all(np.isfinite(got))


@pytest.mark.slow
def test_a_missing_measurement_falls_back_to_the_numpy_filter(scheduled):
    current, voltage = _readings(700)
    voltage[100] = np.nan
    traces = []
    for kernel in ("numpy", "numba"):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ekf, trace = _run(scheduled, kernel, current, voltage)
        assert any(issubclass(w.category, MissingMeasurementWarning) for w in caught)
        traces.append(trace)
    ref, got = (np.nan_to_num(t[np.isfinite(traces[0]).all(axis=1)]) for t in traces)
    assert np.array_equal(np.isfinite(traces[0]), np.isfinite(traces[1]))
    assert np.max(np.abs(got - ref) / (np.max(np.abs(ref), axis=0) + 1e-300)) < 1e-9
    with pytest.raises(ValueError, match="u_k must be"):
        ekf.update(float("inf"), 3.8)


@pytest.mark.slow
def test_the_compiled_code_is_cached_in_the_package_cache(scheduled, surrogate_cache):
    observer = SurrogateEKF(scheduled, "disturbance", kernel="numpy")
    assert CompiledObserver(observer).step(5.0, 3.7) is not None  # compiled (or loaded) here
    folder = numba.config.CACHE_DIR
    assert folder  # set by agecharge_edu.config.compiled_module, before the loops compiled
    assert any(pathlib.Path(folder).rglob("compiled_loops*.nbi"))


@pytest.mark.slow
@pytest.mark.parametrize("minutes", [30, 67])
def test_a_closed_loop_with_the_compiled_observer_is_the_reference_one(plant, scheduled, minutes):
    problem = ChargingProblem.from_minutes(minutes)
    runs = {
        kernel: charge(
            "closed-loop", plant, problem, surrogate=scheduled, gamma=0.999, observer_kernel=kernel
        )
        for kernel in ("numpy", "numba")
    }
    ref, got = runs["numpy"], runs["numba"]
    assert ref.status == got.status
    assert got.q_loss_Ah == pytest.approx(ref.q_loss_Ah, rel=1e-7)
    assert got.final_soc == pytest.approx(ref.final_soc, abs=1e-9)
    assert np.max(np.abs(got.soc_est - ref.soc_est)) < 1e-8
    assert np.max(np.abs(got.trajectory.current - ref.trajectory.current)) < 1e-5
