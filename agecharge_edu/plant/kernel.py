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

numba is imported on first use, with its cache in the package's cache folder
(``$AGECHARGE_CACHE/numba``): the first plant step of a fresh cache compiles, the
later ones load the compiled code.
"""

from __future__ import annotations

import functools
import os

import numpy as np

from agecharge_edu.plant import cells
from agecharge_edu.plant.ageing import scaled_parts
from agecharge_edu.plant.fused import FusedResidual
from agecharge_edu.plant.stepping import factor, start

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


@functools.cache
def _kernels():
    """The compiled loops' module, numba imported (and its cache folder set) here.

    The cache is ``numba`` in the package's cache folder, unless ``NUMBA_CACHE_DIR``
    (numba's own setting) names another.
    """
    import numba

    from agecharge_edu.config import cache_root

    if not numba.config.CACHE_DIR:  # read by the decorators, as kernel_loops defines them
        numba.config.CACHE_DIR = os.path.join(cache_root(), "numba")
    from agecharge_edu.plant import kernel_loops

    return kernel_loops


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

    def _link(self):
        """Fetch the compiled functions (after construction, or unpickling)."""
        loops = _kernels()
        self._residual_fn, self._jacobian_fn = loops.newton_residual, loops.jacobian
        self._chord, self._finish = loops.chord, loops.finish

    def __getstate__(self):
        unlinked = ("_residual_fn", "_jacobian_fn", "_chord", "_finish")
        return {k: v for k, v in self.__dict__.items() if k not in unlinked}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._link()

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
