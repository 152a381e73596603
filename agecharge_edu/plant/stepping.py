"""Implicit-Euler time stepping of the DFN plant: Newton's method and its warm start.

A step (:func:`advance`) solves the model's Newton system for the unknowns at the
end of the step (current control, or voltage control with ``i_cell`` one more
unknown), then updates the particles (eq. 1) and the capacity loss (eq. 7).
:func:`newton` is a chord iteration on the last step's LU factors with a
backtracking line search; the factors and an extrapolation of the last states
travel with the state (``WarmStart``), so the same sequence of states gives
bit-identical results. A failed step is retried as two half steps (four levels)
before it raises :class:`~agecharge_edu.plant.trajectory.PlantError`.
:class:`SteppedPlant` gives the plant ``step``, ``step_voltage`` and ``simulate``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import LinAlgWarning, lu_factor
from scipy.linalg.lapack import dgetrs

from agecharge_edu.plant.trajectory import PlantError, PlantOutputs, PlantState, PlantTrajectory

if TYPE_CHECKING:  # pragma: no cover
    from agecharge_edu.plant.dfn import DFN

__all__ = [
    "StepContext",
    "SteppedPlant",
    "WarmStart",
    "advance",
    "check_dt",
    "check_ranges",
    "factor",
    "newton",
    "start",
]


@dataclass(frozen=True, eq=False)
class StepContext:
    """What one implicit-Euler step keeps fixed from the state it starts at.

    Attributes
    ----------
    dt : float
        Step length [s].
    capacity : ndarray
        ``F eps dx / dt``, eq. (2)'s accumulation coefficient per cell [A m/mol].
    ce_old : ndarray
        Electrolyte concentration at the start of the step [mol/m^3].
    sn_old, sp_old : ndarray
        The start shells' share ``c @ p`` of each node's surface concentration.
    qn, qp : float
        The intercalation current's share ``q`` (``ParticleStep.q``).
    surface_old : ndarray
        ``sn_old`` and ``sp_old`` in one array (negative nodes first).
    surface_gain : ndarray
        ``qn`` at each negative node and ``qp`` at each positive node.
    """

    dt: float
    capacity: np.ndarray
    ce_old: np.ndarray
    sn_old: np.ndarray
    sp_old: np.ndarray
    qn: float
    qp: float
    surface_old: np.ndarray
    surface_gain: np.ndarray


@dataclass(frozen=True, eq=False)
class WarmStart:
    """Where the solver left off at a state: the next step's warm start (opaque).

    Attributes
    ----------
    factors : tuple
        ``((dt, voltage_control), lu)``: the last Newton Jacobian's LU factors (or None).
    hold : tuple
        What the step held fixed: ``("I", amperes)`` or ``("V", volts)``.
    rates : tuple or None
        ``(dz/dt, dI/dt)`` over the step (None after a change of input).
    curvature : tuple or None
        Second divided differences of the last three states, when all held this input.
    dt : float
        The step's length [s].
    """

    factors: tuple
    hold: tuple
    rates: tuple | None = None
    curvature: tuple | None = None
    dt: float = 0.0


def factor(J):
    """``scipy.linalg.lu_factor(J)``'s ``(lu, piv)``, or None when ``J`` is singular."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", LinAlgWarning)
        try:
            return lu_factor(J, check_finite=False)
        except LinAlgWarning:
            return None


def _error_left(err, err_prev):
    """The error left after an update of size ``err``, from the observed contraction."""
    rho = err / err_prev
    return err if not 0.0 < rho < 0.5 else err * rho / (1.0 - rho)


def start(residual, refactor, z, lu, z_fallback=None):
    """Newton's starting point: the first physical guess, its residual and its factors.

    Parameters
    ----------
    residual, refactor : callable
        ``residual(z)`` and ``refactor(z)`` (the LU factors, or None when singular).
    z : ndarray
        The first guess.
    lu : tuple or None
        Factors to start with (None: factor at the guess chosen).
    z_fallback : sequence of ndarray, optional
        Guesses to try in turn when ``z`` is outside the physical range.

    Returns
    -------
    tuple
        ``(z, r, lu)``, or ``(None, reason, None)``.
    """
    r = residual(z)
    for guess in () if z_fallback is None else z_fallback:
        if np.isfinite(r).all():
            break
        z = guess
        r = residual(z)
    if not np.isfinite(r).all():
        return None, "the initial guess is outside the physical range", None
    if lu is None:  # factored at the guess chosen (a physical one)
        lu = refactor(z)
        if lu is None:
            return None, "the Newton Jacobian is singular", None
    return z, r, lu


def newton(model: DFN, z, ctx: StepContext, i_cell, target_v, lu, z_fallback=None):
    """Solve one implicit step for its Newton unknowns.

    Parameters
    ----------
    model : DFN
    z : ndarray
        Initial guess (in voltage control with the cell current density appended).
    ctx : StepContext
    i_cell : float or None
        Cell current density [A/m^2] (``-I / A``); None in voltage control.
    target_v : float or None
        Terminal voltage to hold [V]; None in current control.
    lu : tuple or None
        LU factors to start the chord iteration with (None: factor at ``z``).
    z_fallback : sequence of ndarray, optional
        Guesses to try in turn when ``z`` is outside the physical range.

    Returns
    -------
    tuple
        ``(z, lu)`` (the factors for the next step), or ``(None, reason)``.
    """
    if model.kernel == "numba":  # the same iteration, compiled
        return model.fused.newton(model, z, ctx, i_cell, target_v, lu, z_fallback)
    voltage_mode = target_v is not None
    nz, tol = model.newton_size, model.newton_tol
    scale = model.newton_scale if not voltage_mode else np.append(model.newton_scale, 1.0)

    fused = model.fused.residual  # = model.residual, in fewer array operations

    def residual(zz):
        if not voltage_mode:
            return fused(zz, ctx, i_cell)
        ic = zz[-1]
        r = fused(zz, ctx, ic, np.empty(nz + 1))
        r[-1] = model.terminal_voltage(zz, ic) - target_v
        return r

    def refactor(zz):
        return factor(model.newton_jacobian(zz, ctx))

    # chord iteration, refreshed (full Newton) when the contraction is slower than 0.3
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        z, r, lu = start(residual, refactor, z, lu, z_fallback)
        if z is None:
            return None, r
        err_prev, refreshed = np.inf, False
        for iteration in range(40):
            dz = dgetrs(lu[0], lu[1], -r)[0]  # = lu_solve, without its checks
            lam = 1.0
            err = float((np.abs(dz) / scale).max())
            if err < 1e-6 and _error_left(err, err_prev) < tol:
                # converged: a correction this small keeps z physical (no line search)
                z_new, r_new = z + dz, None
            else:
                while True:
                    z_new = z + dz if lam == 1.0 else z + lam * dz
                    r_new = residual(z_new)
                    if np.isfinite(r_new).all() or lam < 1e-6:
                        break
                    lam *= 0.5
                if lam < 1e-6:
                    if refreshed:
                        return None, "no Newton step stays in the physical range"
                    lu = refactor(z)
                    if lu is None:
                        return None, "the Newton Jacobian is singular"
                    err_prev, refreshed = np.inf, True
                    continue
            if lam != 1.0:
                err = float((np.abs(lam * dz) / scale).max())
            z, r = z_new, r_new
            if _error_left(err, err_prev) < tol:  # converged
                if iteration >= 3 and not refreshed:
                    # slow chord convergence: hand the next step fresh factors
                    lu = refactor(z)
                return z, lu
            refreshed = False
            if err > 1e-3 or err > 0.3 * err_prev or lam < 1.0:
                lu = refactor(z)
                if lu is None:
                    return None, "the Newton Jacobian is singular"
                err, refreshed = np.inf, True
            err_prev = err
    return None, "Newton did not converge"


def check_ranges(model: DFN, state: PlantState, c_n, c_p, css, ce, current) -> None:
    """Raise the PlantError of the first concentration outside its range, if one is.

    Parameters
    ----------
    model : DFN
    state : PlantState
        The state the step started at.
    c_n, c_p : ndarray
        The shells after the step [mol/m^3].
    css : ndarray
        The surface concentrations after the step, negative nodes first [mol/m^3].
    ce : ndarray
        The electrolyte concentration after the step [mol/m^3].
    current : float
        The step's current [A] (for the message).

    Raises
    ------
    PlantError
        Naming the first of the particle, surface and electrolyte ranges left.
    """
    neg, pos = model.cell.negative, model.cell.positive
    nn = model.fused.n_negative
    css_n, css_p = css[:nn], css[nn:]
    for label, ok in (
        ("negative particle concentration", np.all((c_n > 0) & (c_n < neg.c_max_mol_m3))),
        ("negative surface stoichiometry", np.all((css_n > 0) & (css_n < neg.c_max_mol_m3))),
        ("positive particle concentration", np.all((c_p > 0) & (c_p < pos.c_max_mol_m3))),
        ("positive surface stoichiometry", np.all((css_p > 0) & (css_p < pos.c_max_mol_m3))),
        ("electrolyte concentration", np.all(ce > 0)),
    ):
        if not ok:
            raise PlantError(
                f"the {label} left its physical range during a step of {current:+.4g} A",
                state.time_s,
                label,
            )


def _finish_step(model: DFN, state: PlantState, z, ctx: StepContext, current, warm: WarmStart):
    """The state and outputs at the end of a converged step (particles, eq. 1; loss, eq. 7).

    Raises
    ------
    PlantError
        A particle, surface or electrolyte concentration left its range.
    """
    fused = model.fused  # the reactions of model.reactions, both electrodes in one array
    nn, c_max = fused.n_negative, fused.c_max
    ce = z[: fused.n_electrolyte]
    if model.kernel == "numba":  # the same arithmetic, compiled
        c_n, c_p, i2, css, inside, dq, soc = fused.finish(model, state, z, ctx)
    else:
        _, i2, i1, css = fused.reactions(z, ctx)
        c_n, c_p = model.update_particles(state, ctx.dt, i1[:nn], i1[nn:])
        # one test of every range (NaN fails each comparison); which one only on failure
        inside = (
            c_n.min() > 0
            and c_p.min() > 0
            and css.min() > 0
            and ce.min() > 0
            and c_n.max() < c_max[0]
            and c_p.max() < c_max[-1]
            and (css - c_max).max() < 0
        )
    if not inside:
        check_ranges(model, state, c_n, c_p, css, ce, current)
    if model.kernel != "numba":
        dq, soc = model.capacity_loss_Ah(i2, ctx.dt), model.soc_of(c_n)  # eq. (7)
    new = PlantState(
        state.time_s + ctx.dt,
        float(current),
        c_n,
        c_p,
        z[: model.newton_size].copy(),
        state.q_loss_Ah + dq,
        soc,
        warm,
    )
    return new, model.outputs(new, z, css[:nn], css[nn:])


def _limiting_quantity(model: DFN, state: PlantState, ctx: StepContext):
    """``(quantity, why)``: the physical limit a failed step ran into, for the message."""
    neg, pos = model.cell.negative, model.cell.positive
    sn = ctx.sn_old / neg.c_max_mol_m3
    sp = ctx.sp_old / pos.c_max_mol_m3
    ce = model.unknowns(state.z).ce / model.cell.electrolyte.c0_mol_m3
    for quantity, value, bad in (
        ("negative surface stoichiometry", sn.max(), sn.max() > 0.999),
        ("negative surface stoichiometry", sn.min(), sn.min() < 0.001),
        ("positive surface stoichiometry", sp.max(), sp.max() > 0.999),
        ("positive surface stoichiometry", sp.min(), sp.min() < 0.001),
        ("electrolyte concentration", ce.min(), ce.min() < 0.01),
    ):
        if bad:
            return quantity, f"the {quantity} reached {value:.4f} (of its range 0-1); "
    return "Newton iteration", ""


def advance(
    model: DFN, state: PlantState, dt: float, current=None, voltage=None, depth: int = 0
) -> tuple[PlantState, PlantOutputs]:
    """One implicit-Euler step of ``dt`` seconds at a given current or voltage (unvalidated).

    With the compiled kernel (and its ``compiled_steps``, the default) the step is one
    compiled call (:meth:`~agecharge_edu.plant.kernel.CompiledResidual.advance`), the
    same numbers bit for bit as the stepwise path here.

    Parameters
    ----------
    model : DFN
    state : PlantState
    dt : float
        Step length [s].
    current : float, optional
        Applied current [A], positive = charging (current control).
    voltage : float, optional
        Terminal voltage to hold [V] (voltage control; then ``current`` is None).
    depth : int, optional
        Halvings so far (a failed step is retried as two halves while ``depth < 4``).

    Returns
    -------
    state : PlantState
    outputs : PlantOutputs

    Raises
    ------
    PlantError
        Newton fails even on the smallest sub-steps, or a concentration leaves its range.
    """
    # a thermal plant's step holds the cell's parameters at the temperature it starts at:
    # the compiled step makes them, the stepwise path sets them (then its heat_step)
    thermal = getattr(model, "thermal", None) is not None
    if model.kernel == "numba" and model.fused.compiled_steps:
        done = model.fused.advance(model, state, dt, current, voltage)
    else:
        if thermal:
            model.set_temperature(state.temperature_K)
        done = _advance(model, state, dt, current, voltage)
        if thermal and not isinstance(done, str):
            done = model.heat_step(state, *done, dt)
    if not isinstance(done, str):
        return done
    if depth < 4:  # retry as two half steps before giving up
        half = 0.5 * dt
        mid, _ = advance(model, state, half, current, voltage, depth + 1)
        return advance(model, mid, half, current, voltage, depth + 1)
    what = f"{current:+.4g} A" if voltage is None else f"{voltage:.4g} V"
    if thermal:
        model.set_temperature(state.temperature_K)
    quantity, why = _limiting_quantity(model, state, model.step_context(state, dt))
    raise PlantError(f"{why}{done} (step of {what})", state.time_s, quantity)


def _advance(model: DFN, state: PlantState, dt: float, current, voltage):
    """:func:`advance`'s step, stepwise: ``(state, outputs)``, or why Newton failed (a str).

    Raises
    ------
    PlantError
        A concentration left its range.
    """
    ctx = model.step_context(state, dt)
    area = model.cell.electrode_area_m2
    hold = ("I", current) if voltage is None else ("V", voltage)
    warm = state.warm_start
    z0, i0 = state.z, state.current_A
    fallback = None
    if warm is not None and warm.hold == hold and warm.rates is not None:
        # same input: extrapolate (quadratic or line); fall back to the line, then the state
        def guess(z, current):
            return z if voltage is None else np.append(z, -current / area)

        rate_z, rate_i = warm.rates
        linear = (z0 + dt * rate_z, i0 + dt * rate_i)
        fallback = (guess(z0, i0),)
        if warm.curvature is not None:
            ahead = dt + warm.dt
            rate_z = rate_z + ahead * warm.curvature[0]
            rate_i = rate_i + ahead * warm.curvature[1]
            fallback = (guess(*linear), *fallback)
        z0 = z0 + dt * rate_z
        i0 = i0 + dt * rate_i
    kind = (dt, voltage is not None)
    lu = None
    if warm is not None and warm.factors is not None and warm.factors[0] == kind:
        lu = warm.factors[1]
    if voltage is None:
        z, info = newton(model, z0, ctx, -current / area, None, lu, fallback)
    else:
        z, info = newton(model, np.append(z0, -i0 / area), ctx, None, voltage, lu, fallback)
    if z is None:
        return info
    if voltage is not None:
        current = -float(z[-1]) * area
    # rates across a change of input are jumps, not trends
    rates = curvature = None
    if warm is not None and warm.hold == hold:
        rates = ((z[: model.newton_size] - state.z) / dt, (current - state.current_A) / dt)
        if warm.rates is not None:  # second divided differences of the last three states
            span = dt + warm.dt
            curvature = ((rates[0] - warm.rates[0]) / span, (rates[1] - warm.rates[1]) / span)
    warm_next = WarmStart((kind, info), hold, rates, curvature, dt)
    return _finish_step(model, state, z, ctx, current, warm_next)


def _steps_in_one_loop(plant) -> bool:
    """Whether ``plant.simulate`` may run its steps in the compiled kernel's loop.

    Only where a step is this module's: ``plant``'s class keeps :meth:`SteppedPlant.step`
    and ``advance`` is this module's own (a wrapper or a patched ``advance`` steps through).
    """
    return (
        type(plant).step is SteppedPlant.step
        and advance is _ADVANCE
        and getattr(plant, "thermal", None) is None
        and getattr(plant, "kernel", None) == "numba"
        and plant.fused.compiled_steps
    )


def check_profile(current) -> np.ndarray:
    """A current profile as a float array: non-empty, 1-D, finite [A] (else ValueError)."""
    current = np.asarray(current, dtype=float)
    if current.ndim != 1 or current.size == 0:
        raise ValueError(f"current must be a non-empty 1-D array, got shape {current.shape}")
    bad = np.flatnonzero(~np.isfinite(current))
    if bad.size:
        raise ValueError(f"current must be finite; entry {bad[0]} is {current[bad[0]]!r}")
    return current


def check_dt(dt) -> float:
    """``dt`` as a float, or a ValueError naming it: a finite number of seconds > 0."""
    if not (isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number of seconds > 0, got {dt!r}")
    return float(dt)


_ADVANCE = advance  # (see _steps_in_one_loop)


class SteppedPlant:
    """The plant's public time stepping: a base of :class:`agecharge_edu.plant.dfn.DFN`.

    ``simulate`` runs through ``step``, so a wrapper that overrides ``step`` simulates through it.
    (With the compiled kernel and this class's own ``step``, ``simulate`` runs the same
    steps in one loop, :meth:`~agecharge_edu.plant.kernel.CompiledResidual.simulate`.)
    """

    def step(self, state: PlantState, current: float, dt: float = 1.0):
        """Advance ``dt`` seconds at constant ``current`` (implicit Euler).

        Parameters
        ----------
        state : PlantState
        current : float
            Applied current [A], positive = charging.
        dt : float, optional
            Step length [s], default 1.

        Returns
        -------
        state : PlantState
        outputs : PlantOutputs

        Raises
        ------
        ValueError
            ``current`` not finite, or ``dt <= 0``.
        PlantError
            A concentration would leave its range, or Newton fails even on sub-steps.
        """
        if not (isinstance(current, (int, float, np.floating)) and math.isfinite(current)):
            raise ValueError(f"current must be a finite number of amperes, got {current!r}")
        return advance(self, state, check_dt(dt), current=float(current))

    def step_voltage(self, state: PlantState, voltage: float, dt: float = 1.0):
        """Advance ``dt`` seconds holding the terminal voltage at ``voltage``.

        Parameters
        ----------
        state : PlantState
        voltage : float
            Terminal voltage to hold [V].
        dt : float, optional
            Step length [s], default 1.

        Returns
        -------
        state, outputs
            As :meth:`step`; ``outputs.current_A`` is the current that was needed.
        """
        if not (isinstance(voltage, (int, float, np.floating)) and 0 < voltage < 10):
            raise ValueError(f"voltage must be a number of volts in (0, 10), got {voltage!r}")
        return advance(self, state, check_dt(dt), voltage=float(voltage))

    def simulate(
        self, current, dt: float = 1.0, soc0: float = 0.2, state: PlantState | None = None
    ):
        """Run a current profile with zero-order hold.

        Parameters
        ----------
        current : array_like
            One current per step [A], positive = charging.
        dt : float, optional
            Step length [s].
        soc0 : float, optional
            Initial SOC of the rest state (ignored when ``state`` is given).
        state : PlantState, optional
            Start from this state instead of rest at ``soc0``.

        Returns
        -------
        PlantTrajectory
        """
        current = check_profile(current)
        dt = check_dt(dt)
        if state is None:
            state = self.initial_state(soc0)
        if _steps_in_one_loop(self):  # the same steps, without a Python object per step
            return self.fused.simulate(self, current, dt, state)
        outputs = [self.rest_outputs(state)]
        for value in current:
            state, out = self.step(state, float(value), dt)
            outputs.append(out)
        return PlantTrajectory.from_outputs(outputs, state)
