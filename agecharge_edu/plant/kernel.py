"""The plant's Newton residual and Jacobian compiled with numba: :class:`CompiledResidual`.

:class:`CompiledResidual` is :class:`~agecharge_edu.plant.fused.FusedResidual` with its
residual, and the Jacobian of ``DFNEquations.jacobian``, computed by numba-compiled
loops, operation for operation as the numpy code, which stays the reference (a plant
built with ``kernel="numpy"``). The compiled loops know the property functions of
:func:`~agecharge_edu.plant.cells.chen2020` (its two OCPs and the Nyman electrolyte,
also Arrhenius-scaled as :func:`~agecharge_edu.plant.ageing.cell_at_temperature`
makes them): :func:`compiled_properties` says whether a cell has them. The
transcendental functions are the C library's, not numpy's vectorised ones, and the
chord iteration's triangular solves are the loops' own, not LAPACK's, so the two
kernels agree to rounding (tests/test_plant_kernel.py holds them to it), not bit for
bit. A closed loop whose plan rides a bound carries that rounding into its loss
(``benchmarks/rounding.py`` measures how far, with either planner backend). ``DFN()`` (``kernel="auto"``) chooses this
kernel for the cells it knows; ``DFN(kernel="numpy")`` the reference.

With this kernel a step is one compiled call (:meth:`CompiledResidual.advance`:
the extrapolated guess, the chord iteration with the factors of LAPACK's getrf as
scipy calls it, the particles, the loss and the outputs), and ``DFN.simulate`` one
loop of such calls (:meth:`CompiledResidual.simulate`). They are the same operations
in the same order as the stepwise path, which drives the same loops from Python
(``CompiledResidual.compiled_steps = False``), and they give the same numbers bit for
bit (tests/test_plant_fused_loop.py). The rare steps, a halving or a failure, take
the same path through ``stepping.advance``.

numba is imported on first use, with its cache in the package's cache folder
(``$AGECHARGE_CACHE/numba``): the first plant step of a fresh cache compiles, the
later ones load the compiled code.
"""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.constants import F
from agecharge_edu.plant import cells
from agecharge_edu.plant.ageing import scaled_parts
from agecharge_edu.plant.fused import FusedResidual
from agecharge_edu.plant.stepping import WarmStart, check_ranges, factor, start
from agecharge_edu.plant.trajectory import PlantOutputs, PlantState, PlantTrajectory

__all__ = ["CompiledResidual", "compiled_properties"]

# the property functions the compiled loops know: (electrode OCP pair) and electrolyte pairs
_OCPS = (
    (cells.graphite_ocp_chen2020, cells.graphite_docp_chen2020),
    (cells.nmc_ocp_chen2020, cells.nmc_docp_chen2020),
)
_DIFFUSIVITY = (cells.electrolyte_diffusivity_nyman2008, cells.electrolyte_ddiffusivity_nyman2008)
_CONDUCTIVITY = (
    cells.electrolyte_conductivity_nyman2008,
    cells.electrolyte_dconductivity_nyman2008,
)


def _factor(fn, dfn, known):
    """The factor ``a`` when ``(fn, dfn)`` is ``known`` times ``a`` (1.0 unscaled), else None."""
    (base, a), (dbase, da) = scaled_parts(fn), scaled_parts(dfn)
    return a if (base, dbase) == known and a == da else None


def compiled_properties(cell: cells.Cell):
    """The electrolyte's scale factors when the compiled kernel knows ``cell``'s functions.

    Parameters
    ----------
    cell : Cell

    Returns
    -------
    tuple or None
        ``(diffusivity factor, conductivity factor)`` when the OCPs are Chen et al.'s
        and the electrolyte Nyman et al.'s (possibly scaled), else None.
    """
    neg, pos, el = cell.negative, cell.positive, cell.electrolyte
    if ((neg.ocp, neg.docp), (pos.ocp, pos.docp)) != _OCPS:
        return None
    fd = _factor(el.diffusivity, el.ddiffusivity, _DIFFUSIVITY)
    fk = _factor(el.conductivity, el.dconductivity, _CONDUCTIVITY)
    return None if fd is None or fk is None else (fd, fk)


#: Why a compiled step failed, by kernel_loops.step's code (stepping.newton's reasons).
_FAILURES = (
    None,
    "the initial guess is outside the physical range",
    "the Newton Jacobian is singular",
    "no Newton step stays in the physical range",
    "Newton did not converge",
)
# what kernel_loops.step gets for a warm start's unset parts (factors: Fortran-ordered)
_NO_VECTOR, _NO_LU, _NO_PIV = np.empty(0), np.empty((2, 2), order="F"), np.empty(0, np.int32)


@functools.cache
def _kernels():
    """The compiled loops' module (:func:`agecharge_edu.config.compiled_module`: numba's
    cache in the package's cache folder, unless ``NUMBA_CACHE_DIR`` names another)."""
    from agecharge_edu.config import compiled_module

    return compiled_module("agecharge_edu.plant.kernel_loops")


@functools.cache
def _thermal_kernels():
    """The thermal step's compiled loops (kernel_thermal), as :func:`_kernels`."""
    from agecharge_edu.config import compiled_module

    return compiled_module("agecharge_edu.plant.kernel_thermal")


class CompiledResidual(FusedResidual):
    """:class:`~agecharge_edu.plant.fused.FusedResidual` with numba-compiled loops.

    Parameters
    ----------
    cell : Cell
        A cell whose property functions the compiled loops know
        (:func:`compiled_properties` is not None), else ValueError.
    mesh : Mesh
    template : callable
        ``template(size)``: the constant part of the Jacobian for ``size`` unknowns
        (``DFNEquations._jacobian_template``).
    shell_weights : ndarray
        The negative particle's shell volumes over their sum (``DFN.soc_of``'s weights).

    Attributes
    ----------
    compiled_steps : bool
        True (the default, for meshes of at most 128 electrolyte cells: numpy's
        summation block, which the compiled outputs follow): each step is one compiled
        call (:meth:`advance`) and ``DFN.simulate`` one loop of them
        (:meth:`simulate`). False: the stepwise path, the chord iteration compiled but
        driven from Python (:meth:`newton`, :meth:`finish`). The two give the same
        numbers bit for bit; set it False on a plant's ``fused`` to step the other way.
    """

    def __init__(self, cell, mesh, template, shell_weights):
        factors = compiled_properties(cell)
        if factors is None:
            raise ValueError(
                "cell: the compiled kernel knows only chen2020's OCPs and the Nyman "
                "electrolyte (possibly Arrhenius-scaled); use kernel='numpy' for this cell"
            )
        super().__init__(cell, mesh)
        self._template, self._shell_weights = template, shell_weights
        self._link()
        self._params = self._pack(cell, *factors)
        r_half = 0.5 * self.geometry.dxp / self.geometry.sig_p  # DFN.terminal_voltage's
        self._params[10] = r_half
        self._scale_v = None  # the voltage control's newton_scale, on first use
        self.compiled_steps = self._n <= 128  # (kernel_loops.numpy_sum's one block)
        self._constants = None  # kernel_loops.step's plant tuple, on first use
        self._steps: dict[float, tuple] = {}  # kernel_loops.step's per_dt, by dt
        self._thermal = (
            None  # kernel_thermal.thermal_step's constants, on a thermal plant's first step
        )
        self._capacity: dict[float, np.ndarray] = {}  # F eps dx / dt, by dt (thermal steps)

    def _link(self):
        """Fetch the compiled functions (after construction, or unpickling)."""
        loops = _kernels()
        self._residual_fn, self._jacobian_fn = loops.newton_residual, loops.jacobian
        self._chord, self._finish = loops.chord, loops.finish
        self._step = loops.step
        self._thermal_step = None  # kernel_thermal.thermal_step, on a thermal plant's first step
        if getattr(self, "_thermal", None) is not None:
            self._thermal_step = _thermal_kernels().thermal_step

    def __getstate__(self):
        unlinked = ("_residual_fn", "_jacobian_fn", "_chord", "_finish", "_step", "_thermal_step")
        return {k: v for k, v in self.__dict__.items() if k not in unlinked}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._link()

    def retarget(self, cell):
        """:meth:`FusedResidual.retarget`, with the parameter vector and the step data for ``cell``."""
        new = super().retarget(cell)
        new._params = new._pack(cell, *compiled_properties(cell))
        new._params[10] = self._params[10]
        new._steps = {}
        if self._constants is not None:  # the same templates; this temperature's parameters
            k = self._constants[3].copy()
            k[4] = float(cell.temperature_K)
            new._constants = (new._params, *self._constants[1:3], k, *self._constants[4:])
        return new

    def _pack(self, cell, fd, fk):
        """The parameter vector: scalars, then tor, d, srcw, rf, c_max, k2, kface."""
        g = self.geometry
        scalars = np.zeros(_kernels().N_SCALARS)
        scalars[:10] = (
            self._half_f,
            self._chi,
            self._one_tp,
            self._neg_i02,
            self._neg_beta2,
            self._u2,
            self._k0,
            fd,
            fk,
            g.f,
        )
        parts = (scalars, self._tor, self._d, self._srcw, self._rf, self.c_max, self._k2)
        return np.concatenate([*parts, self._kface])

    def residual(self, z, ctx, i_cell, out=None):
        """:meth:`FusedResidual.residual`, compiled (see the class)."""
        if out is None:
            out = np.empty(self.size)
        self._residual_fn(
            z,
            float(i_cell),
            np.nan,
            ctx.capacity,
            ctx.ce_old,
            ctx.surface_old,
            ctx.surface_gain,
            self._params,
            self._n,
            self._nn,
            out[: self.size],
        )
        return out

    def jacobian(self, z, ctx):
        """``DFNEquations.jacobian(z, ctx)``, compiled.

        Parameters
        ----------
        z : ndarray
            Newton unknowns (plus ``i_cell`` in voltage control).
        ctx : StepContext

        Returns
        -------
        ndarray, (len(z), len(z))
        """
        J = self._template(len(z)).copy()
        return self._jacobian_fn(
            z, ctx.capacity, ctx.surface_old, ctx.surface_gain, self._params, self._n, self._nn, J
        )

    def newton(self, model, z, ctx, i_cell, target_v, lu, z_fallback=None):
        """:func:`~agecharge_edu.plant.stepping.newton`, its chord iteration compiled.

        The same iteration, the same refreshes of the factors and the same results
        (to rounding); the Jacobians are :meth:`jacobian`'s, factored by scipy.
        """
        voltage_mode = target_v is not None
        nz = model.newton_size
        scale = model.newton_scale
        if voltage_mode:
            if self._scale_v is None:
                self._scale_v = np.append(scale, 1.0)
            scale = self._scale_v
        target = float(target_v) if voltage_mode else np.nan
        i_cell = 0.0 if voltage_mode else float(i_cell)
        arrays = (ctx.capacity, ctx.ce_old, ctx.surface_old, ctx.surface_gain)
        p, n, nn = self._params, self._n, self._nn

        def residual(zz):
            out = np.empty(nz + 1 if voltage_mode else nz)
            return self._residual_fn(zz, i_cell, target, *arrays, p, n, nn, out)

        def refactor(zz):
            return factor(self.jacobian(zz, ctx))

        z, r, lu = start(residual, refactor, z, lu, z_fallback)
        if z is None:
            return None, r
        it, err_prev, refreshed, tol = 0, np.inf, False, model.newton_tol
        while True:
            code, z, r, it, err_prev = self._chord(
                lu[0], lu[1], z, r, it, err_prev, refreshed, scale, tol, i_cell, target,
                arrays, p, n, nn,
            )  # fmt: skip
            if code == 0:
                return z, lu
            if code == 1:  # slow chord convergence: hand the next step fresh factors
                return z, refactor(z)
            if code == 3:
                return None, "no Newton step stays in the physical range"
            if code == 4:
                return None, "Newton did not converge"
            lu = refactor(z)
            if lu is None:
                return None, "the Newton Jacobian is singular"
            err_prev, refreshed = np.inf, True

    def finish(self, model, state, z, ctx):
        """The arithmetic of the stepping's ``_finish_step``, compiled.

        Returns
        -------
        tuple
            ``(c_n, c_p, i2, css, inside, dq, soc)``: the shells after the step
            (eq. 1), ``F j_2`` [A/m^2] and the surface concentrations, whether every
            concentration is inside its range, the capacity loss's increment [A h]
            (eq. 7) and the SOC after the step.
        """
        neg, pos = model.particle_step(ctx.dt)
        c_n, c_p, i2, css, inside, loss_sum, x_sum = self._finish(
            z, ctx.surface_old, ctx.surface_gain, self._params, self._n, self._nn,
            state.c_s_n, state.c_s_p, neg.G_T, neg.g, pos.G_T, pos.g, self._shell_weights,
        )  # fmt: skip
        cell = model.cell
        dq = -ctx.dt * cell.electrode_area_m2 * loss_sum / 3600.0  # eq. (7)
        w = cell.window
        x_avg = x_sum / self._nn / cell.negative.c_max_mol_m3
        return c_n, c_p, i2, css, inside, dq, (x_avg - w.x0) / (w.x100 - w.x0)

    def _plant_constants(self, model):
        """kernel_loops.step's ``plant`` tuple (Jacobian templates in Fortran order)."""
        cell, g, size = model.cell, self.geometry, self.size
        weights = g.eps * g.dx  # DFN.mean_electrolyte's
        w = cell.window
        k = np.array(
            [cell.electrode_area_m2, w.x0, w.x100, np.sum(weights), float(cell.temperature_K)]
        )
        scale = model.newton_scale
        return (
            self._params,
            self._n,
            self._nn,
            k,
            np.asfortranarray(self._template(size)),
            np.asfortranarray(self._template(size + 1)),
            scale,
            np.append(scale, 1.0),
            weights,
            self._shell_weights,
        )

    def _step_data(self, model, dt):
        """kernel_loops.step's ``per_dt`` tuple for ``dt``, and the particles' ``p`` (cached)."""
        hit = self._steps.get(dt)
        if hit is None:
            neg, pos = model.particle_step(dt)
            capacity, gain = self.step_arrays(dt, neg.q, pos.q)
            hit = self._steps[dt] = ((capacity, gain, neg.G_T, neg.g, pos.G_T, pos.g), neg.p, pos.p)
        return hit

    def _thermal_constants(self, model):
        """kernel_thermal.thermal_step's ``thermal`` tuple but its temperature (built once)."""
        from agecharge_edu.plant.ageing import ACTIVATION_J_MOL
        from agecharge_edu.plant.thermal import REFERENCE_K

        loops = _thermal_kernels()
        ref, th, mesh = model.reference_cell, model.thermal, model.mesh
        neg, pos, side = ref.negative, ref.positive, ref.side_reaction
        values = {
            "alpha_c2": side.alpha_c2,
            "i02": side.i02_A_m2,
            "rate_n": neg.rate_constant,
            "rate_p": pos.rate_constant,
            "diffusivity_n": neg.diffusivity_m2_s,
            "diffusivity_p": pos.diffusivity_m2_s,
            "one_tp": 1.0 - ref.electrolyte.transference_number,
            "reference_K": REFERENCE_K,
        }
        g = self.geometry
        geo = np.array(
            [
                g.sig_n / g.dxn,
                g.sig_p / g.dxp,
                ref.electrode_area_m2,
                side.U2_V,
                *th.entropic_V_K,
                neg.particle_radius_m,
                pos.particle_radius_m,
                neg.surface_area_m2_m3,
                pos.surface_area_m2_m3,
                neg.thickness_m,
                pos.thickness_m,
                float(th.heat_of_mixing),
            ]
        )
        return (
            self._params.copy(),  # (its temperature-dependent entries are remade at each T)
            np.array([values[k] for k in loops.COEFFICIENTS]),
            np.array([ACTIVATION_J_MOL[k] for k in loops.ENERGIES]),
            mesh.particle_negative,
            mesh.particle_positive,
            geo,
            (th.heat_capacity_J_K, th.conductance_W_K, th.ambient_K),
        )

    def _solve(self, model, state, dt, current, voltage, out, col):
        """One step in one compiled call: the new state (its outputs in ``out[:, col]``,
        all but j2 on an isothermal plant), or why Newton failed (a str).

        On a thermal plant (``model.thermal``), kernel_thermal.thermal_step: the step at
        the state's temperature and the temperature's own step.

        Raises
        ------
        PlantError
            A concentration left its range.
        """
        loops = _kernels()
        thermal = model.thermal is not None
        if thermal:
            if self._thermal is None:
                self._thermal = self._thermal_constants(model)
                self._thermal_step = _thermal_kernels().thermal_step
            capacity = self._capacity.get(dt)
            if capacity is None:
                capacity = self._capacity[dt] = self._faraday_volume / dt
        else:
            per_dt, p_n, p_p = self._steps.get(dt) or self._step_data(model, dt)
        if self._constants is None:
            self._constants = self._plant_constants(model)
        voltage_mode = voltage is not None
        hold = ("V", voltage) if voltage_mode else ("I", current)
        warm = state.warm_start
        flags, rates, curvature, lu = 0, (_NO_VECTOR, 0.0), (_NO_VECTOR, 0.0), (_NO_LU, _NO_PIV)
        warm_dt = 0.0
        if warm is not None:
            warm_dt = warm.dt
            if warm.hold == hold:
                flags = loops.SAME_HOLD
                if warm.rates is not None:
                    flags, rates = flags | loops.RATES, warm.rates
                    if warm.curvature is not None:
                        flags, curvature = flags | loops.CURVATURE, warm.curvature
            factors = warm.factors
            if factors is not None and factors[0] == (dt, voltage_mode) and factors[1] is not None:
                flags, lu = flags | loops.FACTORS, factors[1]
        c_n, c_p = state.c_s_n, state.c_s_p
        drive = (dt, voltage if voltage_mode else current, voltage_mode, model.newton_tol)
        if thermal:
            T = float(state.temperature_K)
            (code, z, *factors, rz, ri, cz, ci, c_n, c_p, css, inside), _, T_new = (
                self._thermal_step(
                    (state.z, c_n, c_p, state.current_A, state.time_s, state.q_loss_Ah),
                    drive, (flags, *rates, *curvature, warm_dt, *lu), (capacity,),
                    self._constants, out, col, (T, *self._thermal),
                )
            )  # fmt: skip
        else:
            code, z, *factors, rz, ri, cz, ci, c_n, c_p, css, inside = self._step(
                (state.z, c_n, c_p, np.concatenate([c_n @ p_n, c_p @ p_p]), state.current_A,
                 state.time_s, state.q_loss_Ah),
                drive,
                (flags, *rates, *curvature, warm_dt, *lu),
                per_dt,
                self._constants,
                out,
                col,
            )  # fmt: skip
        if code:
            return _FAILURES[code]
        time_s, current_A, *_, soc, q_loss, _ = out[:, col].tolist()
        if not inside:
            check_ranges(model, state, c_n, c_p, css, z[: self._n], current_A)
        warm_next = WarmStart(
            ((dt, voltage_mode), tuple(factors[:2]) if factors[2] else None),
            hold,
            (rz, ri) if flags & loops.SAME_HOLD else None,
            (cz, ci) if flags & loops.RATES else None,
            dt,
        )
        if not thermal:
            return PlantState(
                time_s, current_A, c_n, c_p, z[: self.size].copy(), q_loss, soc, warm_next
            )
        model.check_temperature(T_new, state, current_A)
        return PlantState(
            time_s, current_A, c_n, c_p, z[: self.size].copy(), q_loss, soc, warm_next, T_new
        )

    def advance(self, model, state, dt, current=None, voltage=None):
        """``stepping._advance`` in one compiled call (kernel_loops.step), bit for bit.

        Parameters
        ----------
        model : DFN
        state : PlantState
        dt : float
            Step length [s].
        current, voltage : float or None
            The amperes (current control) or volts (voltage control) held.

        Returns
        -------
        tuple or str
            ``(state, outputs)``, or why Newton failed (``stepping.advance`` halves
            the step, or raises).

        Raises
        ------
        PlantError
            A concentration left its range.
        """
        loops = _kernels()
        out = np.empty((len(loops.OUTPUT_ROWS), 1))
        new = self._solve(model, state, dt, current, voltage, out, 0)
        if isinstance(new, str):
            return new
        row = out[:, 0].tolist()
        if model.thermal is None:  # (the thermal step's j2 is its own, at its temperature)
            row[loops.J2] = float(model.side_reaction_current(row[3])) / F  # eq. (5), numpy's exp
        return new, PlantOutputs(*row)

    def simulate(self, model, current, dt, state):
        """``SteppedPlant.simulate``'s steps in one loop, bit for bit.

        Parameters
        ----------
        model : DFN
        current : ndarray
            One current per step [A] (checked).
        dt : float
            Step length [s] (checked).
        state : PlantState
            The state to start at.

        Returns
        -------
        PlantTrajectory
        """
        loops = _kernels()
        rows = loops.OUTPUT_ROWS
        table = np.empty((len(rows), current.size + 1))
        first = model.rest_outputs(state)
        table[:, 0] = [getattr(first, name) for name in rows]
        solve = self._solve
        for col, value in enumerate(current.tolist(), start=1):
            new = solve(model, state, dt, value, None, table, col)
            if isinstance(new, str):  # Newton failed: the step's halvings, or its PlantError
                new, out = model.step(state, value, dt)
                table[:, col] = [getattr(out, name) for name in rows]
            state = new
        j2 = model.side_reaction_current(table[3, 1:]) / F  # eq. (5), as one numpy exp
        table[loops.J2, 1:] = j2
        return PlantTrajectory.from_columns(dict(zip(rows, table, strict=True)), state)
