"""The linear-systems views of lecture 03: the frequency response by a modal sum."""

import control
import numpy as np
import pytest

from agecharge_edu.surrogate.analysis import frequency_response, pole_table


def _reference(sys, omega):
    """python-control's response, one output at a time (a solve per frequency)."""
    return np.stack(
        [control.frequency_response(sys[k, 0], omega).complex.ravel() for k in range(sys.noutputs)]
    )


def test_the_modal_sum_is_the_dfn_linearisations_frequency_response(plant):
    sys = plant.linearize(0.5)
    omega = np.logspace(-4, np.log10(np.pi) - 1e-3, 7)
    np.testing.assert_allclose(frequency_response(sys, omega), _reference(sys, omega), rtol=1e-7)


def test_a_defective_matrix_falls_back_to_a_solve_per_frequency():
    # a Jordan block: no eigenvector basis, the modal sum would be wrong
    sys = control.ss([[0.9, 1.0], [0.0, 0.9]], [[0.0], [1.0]], [[1.0, 0.0], [0.5, 1.0]], 0, 1.0)
    omega = np.array([0.0, 0.01, 0.3, np.pi])
    np.testing.assert_allclose(frequency_response(sys, omega), _reference(sys, omega), rtol=1e-10)
    # H(1) = C (I - A)^-1 b: the DC gain, 1 / 0.1^2 on the first output
    assert frequency_response(sys, [0.0])[0, 0] == pytest.approx(100.0)


def test_a_random_system_with_complex_poles_and_a_second_input():
    rng = np.random.default_rng(3)
    rot = 0.9 * np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]])
    T = rng.standard_normal((4, 4))  # a similarity: A is not block-diagonal
    A = T @ np.block([[rot, np.zeros((2, 2))], [np.zeros((2, 2)), np.diag([0.5, -0.3])]])
    A = A @ np.linalg.inv(T)
    sys = control.ss(
        A,
        rng.standard_normal((4, 2)),
        rng.standard_normal((2, 4)),
        rng.standard_normal((2, 2)),
        0.5,
    )
    omega = np.linspace(0.0, np.pi / 0.5, 9)
    got = frequency_response(sys, omega, input=1)
    ref = np.stack([control.frequency_response(sys[k, 1], omega).complex.ravel() for k in range(2)])
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)


def test_bad_input_is_refused():
    sys = control.ss([[0.5]], [[1.0]], [[1.0]], 0, 1.0)
    with pytest.raises(ValueError, match="discrete"):
        frequency_response(control.ss([[-1.0]], [[1.0]], [[1.0]], 0), [1.0])
    with pytest.raises(ValueError, match="omega"):
        frequency_response(sys, [4.0])  # above the Nyquist frequency pi
    with pytest.raises(ValueError, match="input"):
        frequency_response(sys, [1.0], input=1)
    with pytest.raises(ValueError, match="discrete"):
        pole_table(control.ss([[-1.0]], [[1.0]], [[1.0]], 0))


def _settled_gain(sys, output):
    """The modal sum at z = 1 without the poles at 1 (the SOC integrator, the conserved
    amounts)."""
    lam, V = np.linalg.eig(np.asarray(sys.A))
    k = list(sys.output_labels).index(output)
    r = (np.asarray(sys.C)[k] @ V) * np.linalg.solve(V, np.asarray(sys.B)[:, 0])
    keep = lam.real < 1 - 1e-6
    return float(np.real(np.sum(r[keep] / (1 - lam[keep]))) + np.asarray(sys.D)[k, 0])


def test_the_electrolytes_steady_gain_is_finite_and_the_same_at_every_soc(plant):
    """What lecture 03's exercises 03.1 and 03.3 rest on: a long step settles in ce0 at the
    modal sum without the poles at 1, and that value does not depend on the SOC."""
    low, high = plant.linearize(0.2), plant.linearize(0.8)
    gain = _settled_gain(low, "ce0")
    assert gain < 0  # a charge depletes the electrolyte at the negative current collector
    assert _settled_gain(high, "ce0") == pytest.approx(gain, rel=1e-3)
    t = np.arange(8000.0)
    y = control.forced_response(low, T=t, U=np.ones(t.size)).outputs
    assert y[4, -1] == pytest.approx(gain, rel=2e-3)
    assert y[0, -1] > 3 * y[0, 1200]  # the voltage keeps rising: the integrator
