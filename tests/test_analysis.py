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
