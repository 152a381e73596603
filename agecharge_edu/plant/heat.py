"""The heat the DFN plant generates, and its lumped energy balance: the thermal plant.

:class:`HeatBalance` is a base of :class:`agecharge_edu.plant.dfn.DFN`: the heat
sources of a step's solution (:meth:`HeatBalance.heat_sources`, each local source
[W/m^3] beside its code, integrated across the cell as PyBaMM's lumped model
integrates them) and, on a plant built with ``thermal=LumpedThermal(...)``, the step
of its temperature (:meth:`HeatBalance.heat_step`; the balance itself is
:meth:`agecharge_edu.plant.thermal.LumpedThermal.advance`). Sign convention as the
DFN's: the interfacial current densities ``i`` are positive on discharge.

References: the heat sources of Bernardi, Pawlikowski and Newman (1985), J.
Electrochem. Soc. 132, 5, in the local form of PyBaMM's thermal submodels
(``pybamm.thermal.BaseThermal``: ohmic ``-i.grad(phi)``, irreversible ``a j eta``,
reversible ``a j T dU/dT`` and the particles' heat of mixing).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from agecharge_edu.constants import F
from agecharge_edu.plant.ageing import cell_at_temperature
from agecharge_edu.plant.thermal import TEMPERATURE_RANGE_K
from agecharge_edu.plant.trajectory import PlantError, PlantOutputs, PlantState

if TYPE_CHECKING:  # pragma: no cover
    from agecharge_edu.plant.stepping import StepContext

__all__ = ["HeatBalance", "HeatSources"]


class HeatSources(NamedTuple):
    """The heat a step's end-of-step solution generates [W] (:meth:`HeatBalance.heat_sources`).

    ``ohmic_solid`` and ``ohmic_electrolyte`` (Joule heat, the electrolyte's with its
    diffusion potential), ``reaction`` (irreversible: the main reactions' overpotential
    with the film's drop, and the side reaction's), ``reversible`` (``T dU/dT``) and
    ``mixing`` (the particles' heat of mixing).
    """

    ohmic_solid: float
    ohmic_electrolyte: float
    reaction: float
    reversible: float
    mixing: float

    @property
    def total(self) -> float:
        """``Q`` [W], the sum of the five."""
        return (
            self.ohmic_solid
            + self.ohmic_electrolyte
            + self.reaction
            + self.reversible
            + self.mixing
        )


class HeatBalance:
    """The heat sources of the DFN's solution and the thermal plant's step (a base of ``DFN``).

    Uses the equations' geometry and coefficients (``DFNEquations``); ``thermal`` is
    the plant's :class:`~agecharge_edu.plant.thermal.LumpedThermal`, or None.
    """

    # ------------------------------------------------------------------
    # The heat sources
    # ------------------------------------------------------------------
    def _mixing_heat(self, c, css, i1, el, n_r):
        """``Q_mix = (a F / R^2) int_0^R N dU/dr r^2 dr`` per unit plate area [W/m^2], one electrode.

        Finite volumes in flux form, as PyBaMM's: the interior shell faces
        (``N = -D dc/dr``) and the outer half shell to the surface value ``c_ss``
        (``N = j = i_1 / F``).
        """
        radius, dr = el.particle_radius_m, el.particle_radius_m / n_r
        U = el.ocp(c / el.c_max_mol_m3)  # (nodes, shells)
        r_f = np.arange(1, n_r) * dr  # interior faces
        flux = -el.diffusivity_m2_s * np.diff(c, axis=1) / dr
        inner = (flux * np.diff(U, axis=1)) @ (r_f**2)
        outer = i1 / F * (el.ocp(css / el.c_max_mol_m3) - U[:, -1]) * radius**2
        per_volume = el.surface_area_m2_m3 * F / radius**2 * (inner + outer)
        return float(np.sum(per_volume)) * el.thickness_m / len(c)

    def heat_sources(self, z, ctx: StepContext, c_s_n, c_s_p, i_cell, entropic=(0.0, 0.0)):
        """The heat the solution ``z`` of a step generates [W], source by source.

        Each local source [W/m^3] integrated across the electrodes and the separator
        (per unit plate area), times the electrode area (PyBaMM's lumped model).

        Parameters
        ----------
        z : ndarray
            The step's converged Newton unknowns (current control, or voltage control).
        ctx : StepContext
        c_s_n, c_s_p : ndarray
            The particle shells after the step [mol/m^3].
        i_cell : float
            Cell current density [A/m^2], positive on discharge (``-I / A``).
        entropic : tuple of float, optional
            ``dU/dT`` of the negative and positive electrodes [V/K].

        Returns
        -------
        HeatSources
        """
        u = self.unknowns(z)
        rx = self.reactions(u, ctx)
        T = float(self.cell.temperature_K)
        neg, pos = self.cell.negative, self.cell.positive
        # Q_ohm,s = -i_s dphi_s/dx = sigma (dphi_s/dx)^2, eq. (3)'s faces; phi_s(0) = 0
        # through half a cell, the collector at L half a cell from the last node
        q_s = self._sig_n / self._dxn * (np.sum(np.diff(u.psn) ** 2) + 2.0 * u.psn[0] ** 2)
        q_s += self._sig_p / self._dxp * np.sum(np.diff(u.psp) ** 2) + self._r_half * i_cell**2
        # Q_ohm,e = -i_e dphi_e/dx, eq. (4)'s faces (the diffusion potential inside i_e)
        kappa = self._tor * self.cell.electrolyte.conductivity(u.ce)
        i_e = (
            2.0
            * kappa[:-1]
            * kappa[1:]
            / (kappa[:-1] + kappa[1:])
            * self._driving_force(u)
            / self._d
        )
        q_e = -float(i_e @ np.diff(u.pe))
        # Q_rxn = a [i_1 (phi_s - phi_e - U) + i_2 (phi_s - phi_e - U_2)]: the film's drop
        # R_f i_n is inside phi_s - phi_e, eqs. (5)-(6)
        drop_n = rx.dphi_n + self._Rf * u.i_n  # phi_s - phi_e
        U_n = neg.ocp(rx.css_n / neg.c_max_mol_m3)
        U_p = pos.ocp(rx.css_p / pos.c_max_mol_m3)
        q_n = rx.i1 * (drop_n - U_n) + rx.i2 * (drop_n - self._U2)
        q_p = u.i_p * (rx.dphi_p - U_p)
        q_rxn = self._srcw_n * float(np.sum(q_n)) + self._srcw_p * float(np.sum(q_p))
        # Q_rev = a i_1 T dU/dT
        q_rev = T * (
            self._srcw_n * entropic[0] * float(np.sum(rx.i1))
            + self._srcw_p * entropic[1] * float(np.sum(u.i_p))
        )
        q_mix = self._mixing_heat(c_s_n, rx.css_n, rx.i1, neg, self.mesh.particle_negative)
        q_mix += self._mixing_heat(c_s_p, rx.css_p, u.i_p, pos, self.mesh.particle_positive)
        A = self.cell.electrode_area_m2
        return HeatSources(A * float(q_s), A * q_e, A * q_rxn, A * q_rev, A * q_mix)

    # ------------------------------------------------------------------
    # The lumped energy balance
    # ------------------------------------------------------------------
    def set_temperature(self, temperature_K: float) -> None:
        """Hold the cell's parameters at ``temperature_K`` (the thermal plant, before a step).

        The parameters are those of ``cell_at_temperature(temperature_K, cell)`` for the
        cell the plant was built with; a no-op at the temperature already held.

        Parameters
        ----------
        temperature_K : float
            In the range of the property functions (``thermal.TEMPERATURE_RANGE_K``).
        """
        if temperature_K == self._temperature_now:
            return
        if self.thermal is None:
            raise ValueError("set_temperature: this plant is isothermal (thermal=None)")
        self._retarget(cell_at_temperature(float(temperature_K), self.reference_cell))
        self._temperature_now = float(temperature_K)

    def heat_of(self, start: PlantState, state: PlantState, dt: float = 1.0) -> HeatSources:
        """The heat sources of the step from ``start`` to ``state`` (:meth:`heat_sources`
        of its solution, the parameters at the step's temperature).

        Parameters
        ----------
        start : PlantState
            The state the step started at.
        state : PlantState
            The state it reached (``DFN.step(start, current, dt)``'s).
        dt : float
            The step's length [s].

        Returns
        -------
        HeatSources
            All five, the heat of mixing too (whether the balance counts it or not).
        """
        self.set_temperature(start.temperature_K)
        ctx = self.step_context(start, dt)
        i_cell = -state.current_A / self.cell.electrode_area_m2
        entropic = (0.0, 0.0) if self.thermal is None else self.thermal.entropic_V_K
        return self.heat_sources(state.z, ctx, state.c_s_n, state.c_s_p, i_cell, entropic)

    def heat_step(self, start: PlantState, state: PlantState, outputs: PlantOutputs, dt: float):
        """The temperature after a step from ``start`` to ``state`` (the lumped balance).

        Parameters
        ----------
        start : PlantState
            The state the step started at (its temperature the step's).
        state : PlantState
            The state the isothermal step at ``start.temperature_K`` reached.
        outputs : PlantOutputs
            Its outputs.
        dt : float
            The step's length [s].

        Returns
        -------
        state, outputs
            With the temperature after the step.

        Raises
        ------
        PlantError
            The temperature leaves the range of the property functions.
        """
        heat = self.heat_of(start, state, dt)
        if not self.thermal.heat_of_mixing:
            heat = heat._replace(mixing=0.0)
        T = self.thermal.advance(start.temperature_K, heat.total, dt)
        self.check_temperature(T, start, state.current_A)
        return replace(state, temperature_K=T), replace(outputs, temperature_K=T)

    def check_temperature(self, temperature_K: float, start: PlantState, current: float):
        """Raise a PlantError when a step's temperature left the property functions' range.

        Parameters
        ----------
        temperature_K : float
            The temperature after the step [K].
        start : PlantState
            The state the step started at.
        current : float
            The step's current [A] (for the message).
        """
        lo, hi = TEMPERATURE_RANGE_K
        if not lo <= temperature_K <= hi:
            raise PlantError(
                f"the cell temperature reached {temperature_K:.2f} K, outside [{lo}, {hi}] K "
                f"where its property functions hold (step of {current:+.4g} A)",
                start.time_s,
                "cell temperature",
            )
