"""MIMO ARX identification and its exact state-space form."""

import warnings

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agecharge_edu.surrogate.arx import (
    ARXModel,
    UnstableModelWarning,
    _minimal_realization,
    fit_arx,
)


def _recursion(a, b, na, nb, nk, u):
    """An independent, literal implementation of the ARX difference equation."""
    u = np.atleast_2d(np.asarray(u, float).T).T
    n, ny = u.shape[0], na.shape[0]
    y = np.zeros((n, ny))
    for k in range(n):
        for i in range(ny):
            acc = 0.0
            for j in range(ny):
                for lag in range(1, na[i, j] + 1):
                    if k - lag >= 0:
                        acc -= a[i, j, lag - 1] * y[k - lag, j]
            for m in range(u.shape[1]):
                for lag in range(nb[i, m]):
                    d = nk[i, m] + lag
                    if k - d >= 0:
                        acc += b[i, m, lag] * u[k - d, m]
            y[k, i] = acc
    return y


def _known_model():
    """A 3-output, 2-input ARX with a full, cross-coupled A and mixed delays."""
    na = np.array([[2, 1, 1], [1, 2, 1], [1, 1, 1]])
    nb = np.array([[2, 1], [1, 2], [2, 1]])
    nk = np.array([[0, 1], [0, 0], [1, 0]])
    a = np.zeros((3, 3, 2))
    a[0, 0] = [-0.6, 0.08]
    a[0, 1, 0], a[0, 2, 0] = 0.1, -0.05
    a[1, 0, 0], a[1, 1] = 0.07, [-0.5, 0.06]
    a[1, 2, 0] = 0.04
    a[2, 0, 0], a[2, 1, 0], a[2, 2, 0] = -0.03, 0.05, -0.7
    b = np.zeros((3, 2, 2))
    b[0, 0], b[0, 1, 0] = [1.0, -0.4], 0.3
    b[1, 0, 0], b[1, 1] = 0.5, [0.2, 0.1]
    b[2, 0], b[2, 1, 0] = [0.3, 0.2], -0.6
    return na, nb, nk, a, b


def test_known_mimo_arx_is_recovered():
    na, nb, nk, a, b = _known_model()
    rng = np.random.default_rng(1)
    us = [rng.normal(size=(400, 2)), rng.normal(size=(250, 2))]
    ys = [_recursion(a, b, na, nb, nk, u) for u in us]
    model = fit_arx(us, ys, na, nb, nk)
    np.testing.assert_allclose(model.a, a, atol=1e-8)
    np.testing.assert_allclose(model.b, b, atol=1e-8)
    assert np.all(model.residual_std < 1e-10)
    # one-step-ahead prediction of noise-free data is the data, eq. (10)
    np.testing.assert_allclose(model.predict(us[0], ys[0]), ys[0], atol=1e-10)


def test_no_regressor_spans_two_experiments():
    na, nb, nk, a, b = _known_model()
    rng = np.random.default_rng(2)
    us = [rng.normal(size=(300, 2)), rng.normal(size=(300, 2))]
    ys = [_recursion(a, b, na, nb, nk, u) for u in us]
    exact = fit_arx(us, ys, na, nb, nk)
    glued = fit_arx(np.vstack(us), np.vstack(ys), na, nb, nk)
    assert np.max(np.abs(exact.a - a)) < 1e-8
    assert np.max(np.abs(glued.a - a)) > 1e-6  # the junction corrupts a glued fit


def test_statespace_equals_recursion():
    na, nb, nk, a, b = _known_model()
    model = ARXModel(na, nb, nk, a, b, np.zeros(3), 0)
    u = np.random.default_rng(3).normal(size=(300, 2))
    ref = _recursion(a, b, na, nb, nk, u)
    sys = model.to_statespace(dt=1.0)
    assert isinstance(sys, control.StateSpace) and sys.dt == 1.0
    resp = control.forced_response(sys, T=np.arange(300.0), U=u.T)
    np.testing.assert_allclose(resp.outputs.T, ref, atol=1e-10)
    np.testing.assert_allclose(model.simulate(u), ref, atol=1e-10)
    small = model.to_statespace(dt=1.0, minimal=True)
    assert small.nstates <= sys.nstates
    resp = control.forced_response(small, T=np.arange(300.0), U=u.T)
    np.testing.assert_allclose(resp.outputs.T, ref, atol=1e-9)


def test_minimal_realization_removes_redundant_states():
    A = np.diag([0.5, 0.9, 0.3])
    B = np.array([[1.0], [0.0], [1.0]])  # state 2 uncontrollable
    C = np.array([[1.0, 1.0, 0.0]])  # state 3 unobservable
    Am, Bm, Cm, Dm = _minimal_realization(A, B, C, np.zeros((1, 1)))
    assert Am.shape == (1, 1)
    assert Am[0, 0] == pytest.approx(0.5)
    assert (Cm @ Bm)[0, 0] == pytest.approx(1.0)


@settings(max_examples=15, deadline=None)
@given(
    st.lists(st.floats(-0.45, 0.45), min_size=4, max_size=4),
    st.lists(st.floats(0.2, 2.0), min_size=4, max_size=4),  # inputs must excite
)
def test_random_stable_arx_recovered(a_vals, b_vals):
    # y2 sees an input y1 does not, so y2(k-1) is never collinear with y1's regressors
    na = np.array([[1, 1], [1, 1]])
    nb = np.array([[2, 0], [1, 1]])
    nk = np.zeros((2, 2), int)
    a = np.array(a_vals).reshape(2, 2, 1)
    b = np.zeros((2, 2, 2))
    b[0, 0], b[1, 0, 0], b[1, 1, 0] = b_vals[:2], b_vals[2], b_vals[3]
    u = np.random.default_rng(0).normal(size=(300, 2))
    y = _recursion(a, b, na, nb, nk, u)
    model = fit_arx(u, y, na, nb)
    np.testing.assert_allclose(model.a, a, atol=1e-7)
    np.testing.assert_allclose(model.b, b, atol=1e-7)


def test_text_and_coefficients():
    na, nb, nk, a, b = _known_model()
    model = ARXModel(na, nb, nk, a, b, np.zeros(3), 10, ("v", "w", "x"), ("i", "j"))
    text = str(model)
    assert "v(k) - 0.6 v(k-1) + 0.08 v(k-2)" in text
    assert "0.3 j(k-1)" in text
    coef = model.coefficients("w")
    np.testing.assert_array_equal(coef["A"]["w"], [-0.5, 0.06])
    np.testing.assert_array_equal(coef["B"]["j"], [0.2, 0.1])


def test_unstable_model_warns_and_is_flagged():
    u = np.random.default_rng(4).normal(size=200)
    y = np.zeros(200)
    for k in range(1, 200):
        y[k] = 1.02 * y[k - 1] + u[k]
    with pytest.warns(UnstableModelWarning):
        model = fit_arx(u, y[:, None], [[1]], [1])
    assert model.unstable
    assert "unstable" in str(model)


def test_stable_model_does_not_warn():
    u = np.random.default_rng(5).normal(size=200)
    y = _recursion(
        np.array([[[-0.5]]]),
        np.array([[[1.0]]]),
        np.array([[1]]),
        np.array([[1]]),
        np.array([[0]]),
        u,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = fit_arx(u, y, [[1]], [1])
    assert not model.unstable


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(na=[[1, 1]], nb=[1, 1]), "na must have shape"),
        (dict(na=[[1, 0], [0, -1]], nb=[1, 1]), "na must hold integers >= 0"),
        (dict(na=[[1, 0], [0, 1]], nb=[[1, 1]]), "nb must have shape"),
        (dict(na=[[1, 0], [0, 1]], nb=[1, 1], nk=-1), "nk must hold integers >= 0"),
    ],
)
def test_bad_orders(kwargs, match):
    u = np.ones(50)
    y = np.ones((50, 2))
    with pytest.raises(ValueError, match=match):
        fit_arx(u, y, **kwargs)


def test_bad_data():
    u = np.random.default_rng(6).normal(size=50)
    y = np.random.default_rng(7).normal(size=(50, 1))
    with pytest.raises(ValueError, match="same length"):
        fit_arx(u[:40], y, [[1]], [1])
    bad = y.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_arx(u, bad, [[1]], [1])
    with pytest.raises(ValueError, match="too few samples"):
        fit_arx(u[:3], y[:3], [[2]], [2])
    with pytest.raises(ValueError, match="experiment"):
        fit_arx([u, u], [y], [[1]], [1])
