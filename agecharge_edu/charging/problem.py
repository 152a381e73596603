"""The charging problem every strategy solves, and what makes it infeasible (§3.1).

A :class:`ChargingProblem` asks for a charge from ``soc0`` to ``soc_final`` in
``t_final_s`` with ``n_intervals`` piecewise-constant currents (eq. 14) and output
bounds (eq. 15); :func:`quadrature` is where the optimisers evaluate its loss and bounds.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "ChargingProblem",
    "InfeasibleProblemError",
    "default_output_bounds",
    "paper_output_bounds",
    "quadrature",
]


class InfeasibleProblemError(ValueError):
    """The charging request cannot be met whatever the controller does."""


#: The outputs a problem may bound: the names of ``ChargingProblem.output_bounds``
#: (``temperature_K``: the cell's temperature [K], which a plan predicts with a heat
#: model, :mod:`agecharge_edu.charging.heat_bound`).
_BOUNDED_OUTPUTS = ("voltage", "eta2", "sn_surf", "sp_surf", "ce0", "ceL", "temperature_K")

#: The longest charge a problem may ask for [s]: 24 h.
_MAX_T_FINAL_S = 86400.0

#: The most current intervals a problem may ask for.
_MAX_N_INTERVALS = 10_000


def _sample_offsets(steps: int, q: int) -> list:
    """Step offsets ``floor((r + 1/2) steps / q)`` of the ``q`` samples in an interval."""
    return [min(steps - 1, int((r + 0.5) * steps / q)) for r in range(q)]


def quadrature(problem: ChargingProblem):
    """The sample points at which the OCP evaluates the loss and the output bounds.

    Interval ``i`` (``L`` steps) holds ``q`` samples at offsets ``floor((r + 1/2) L / q)``,
    each standing for ``L dt / q`` seconds of eq. (13)'s sum.

    Returns
    -------
    interval : ndarray of int, (n q,)
        Interval of each sample.
    offset : ndarray of int, (n q,)
        Steps from the interval's start (row ``start + offset + 1`` of a 1-s trajectory).
    weight_s : ndarray, (n q,)
        Seconds each sample stands for; they sum to ``t_final_s``.
    """
    steps = problem.interval_steps()
    return _quadrature(tuple(int(L) for L in steps), problem.samples_per_interval, problem.dt)


@functools.lru_cache(maxsize=64)
def _quadrature(steps: tuple, q: int, dt: float):
    """:func:`quadrature` of the intervals' ``steps`` (cached, its arrays read-only)."""
    steps = np.array(steps)
    interval = np.repeat(np.arange(steps.size), q)
    offset = np.array([o for L in steps for o in _sample_offsets(int(L), q)], dtype=int)
    weight = np.repeat(steps / q, q) * dt
    for array in (interval, offset, weight):
        array.flags.writeable = False
    return interval, offset, weight


def default_output_bounds(v_max: float = 4.2, eta2_min: float = -0.4) -> dict:
    """The default output bounds: ``voltage <= 4.2 V`` and no lithium plating.

    ``eta2 >= -U2`` is the plating condition ``phi_s - phi_e - R_f i_n >= 0`` at the negative
    electrode / separator boundary (Arora, Doyle & White 1999).

    Parameters
    ----------
    v_max : float
        Upper voltage [V].
    eta2_min : float
        Lower bound of ``eta2`` [V]: ``-U2`` of the cell's side reaction.
    """
    return {"voltage": (None, v_max), "eta2": (eta2_min, None)}


def paper_output_bounds(v_max: float = 4.2) -> dict:
    """The paper's bounds this cell can take: ``voltage <= 4.2 V``, ``sn_surf <= 0.93`` (§4.2)."""
    return {"voltage": (None, v_max), "sn_surf": (None, 0.93)}


@dataclass(frozen=True)
class ChargingProblem:
    r"""A charge to plan: from ``soc0`` to ``soc_final`` in ``t_final_s`` seconds.

    Parameters
    ----------
    t_final_s : float
        Charge time [s].
    soc0, soc_final : float
        Initial and required final SOC.
    n_intervals : int
        Number of piecewise-constant current intervals (the paper's ``n = 100``).
    i_min_A, i_max_A : float
        Current bounds [A]; ``i_max_A = None`` is no upper bound.
    output_bounds : dict
        ``{name: (lower or None, upper or None)}``; default :func:`default_output_bounds`.
    samples_per_interval : int
        Quadrature points per interval for the loss and the output bounds.
    dt : float
        Surrogate sampling time [s].

    Raises
    ------
    InfeasibleProblemError
        ``soc_final <= soc0`` (in :meth:`check`: unreachable at ``i_max_A``).
    ValueError
        A field out of its range (``t_final_s`` at most 24 h, ``n_intervals`` at most 10000).

    Notes
    -----
    The paper's problem (§3.1): choose the piecewise-constant currents
    :math:`I_0, \dots, I_{n-1}` over :math:`t_f` to

    .. math::

       \min \; Q_l = \sum_k \alpha_1 \exp(\alpha_2 \bar\eta_{2,k}) \qquad (13)

    subject to the surrogate (12), :math:`i_{\min} \le I_j \le i_{\max}` (14),
    :math:`\underline y \le y_k \le \overline y` (15) and :math:`s_N \ge s_f` (16).
    """

    t_final_s: float
    soc0: float = 0.2
    soc_final: float = 0.9
    n_intervals: int = 100
    i_min_A: float = 0.0
    i_max_A: float | None = None
    output_bounds: dict = field(default_factory=default_output_bounds)
    samples_per_interval: int = 2
    dt: float = 1.0

    def __post_init__(self):
        if not (isinstance(self.t_final_s, (int, float)) and math.isfinite(self.t_final_s)):
            raise ValueError(
                f"t_final_s must be a finite number of seconds, got {self.t_final_s!r}"
            )
        if not 0.0 < self.t_final_s <= _MAX_T_FINAL_S:
            raise ValueError(
                f"t_final_s = {self.t_final_s!r} s is outside the accepted range "
                f"(0, {_MAX_T_FINAL_S:g}] s (at most 24 h): a longer charge is "
                "hours of simulation at 1-s steps, not a fast charge"
            )
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {self.dt!r}")
        for name in ("soc0", "soc_final"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {value!r}")
        if self.soc_final <= self.soc0:
            raise InfeasibleProblemError(
                f"soc_final ({self.soc_final}) must exceed soc0 ({self.soc0}): nothing to charge"
            )
        if not (isinstance(self.n_intervals, int) and self.n_intervals >= 1):
            raise ValueError(f"n_intervals must be a positive integer, got {self.n_intervals!r}")
        if self.n_intervals > _MAX_N_INTERVALS:
            raise ValueError(
                f"n_intervals = {self.n_intervals} is outside the accepted range "
                f"1..{_MAX_N_INTERVALS}: each interval is a decision of the "
                "optimiser and a plan of the closed loop"
            )
        if self.t_final_s < self.n_intervals * self.dt:
            raise ValueError(
                f"t_final_s must allow at least one dt per interval: >= {self.n_intervals * self.dt} s"
            )
        if self.i_max_A is not None and not self.i_max_A > self.i_min_A:
            raise ValueError(f"i_max_A ({self.i_max_A}) must exceed i_min_A ({self.i_min_A})")
        if not (isinstance(self.samples_per_interval, int) and self.samples_per_interval >= 1):
            raise ValueError("samples_per_interval must be a positive integer")
        for name, pair in self.output_bounds.items():
            if name not in _BOUNDED_OUTPUTS:
                raise ValueError(
                    f"output_bounds: unknown output {name!r}; use one of {_BOUNDED_OUTPUTS}"
                )
            lo, hi = pair
            if lo is not None and hi is not None and not lo < hi:
                raise ValueError(f"output_bounds[{name!r}]: lower {lo} must be below upper {hi}")

    @classmethod
    def from_minutes(
        cls,
        t_final_min: float,
        *,
        i_max_c: float | None = None,
        nominal_capacity_Ah: float | None = None,
        **kwargs,
    ) -> ChargingProblem:
        """The problem of a charge in ``t_final_min`` minutes, with an optional C-rate cap.

        Parameters
        ----------
        t_final_min : float
            Charge time [min].
        i_max_c : float, optional
            Current cap as a C-rate of ``nominal_capacity_Ah``.
        nominal_capacity_Ah : float, optional
            The cell's nominal capacity [A h]; needed with ``i_max_c``.
        **kwargs
            The other fields of :class:`ChargingProblem`.

        Returns
        -------
        ChargingProblem

        Examples
        --------
        >>> ChargingProblem.from_minutes(60, i_max_c=1.0, nominal_capacity_Ah=5.0).i_max_A
        5.0
        """
        if not (isinstance(t_final_min, (int, float)) and math.isfinite(t_final_min)):
            raise ValueError(f"t_final_min must be a finite number of minutes, got {t_final_min!r}")
        if i_max_c is not None:
            if "i_max_A" in kwargs:
                raise ValueError("give the current cap as i_max_c or as i_max_A, not both")
            if not (isinstance(i_max_c, (int, float)) and i_max_c > 0):
                raise ValueError(f"i_max_c must be a positive C-rate, got {i_max_c!r}")
            if not (isinstance(nominal_capacity_Ah, (int, float)) and nominal_capacity_Ah > 0):
                raise ValueError(
                    "nominal_capacity_Ah must be a positive capacity [A h] when i_max_c is "
                    f"given, got {nominal_capacity_Ah!r}"
                )
            kwargs["i_max_A"] = i_max_c * nominal_capacity_Ah
        return cls(60.0 * t_final_min, **kwargs)

    def interval_steps(self) -> np.ndarray:
        """Whole steps of ``dt`` in each interval, summing to ``t_final_s / dt``."""
        total = int(round(self.t_final_s / self.dt))
        edges = np.round(np.linspace(0, total, self.n_intervals + 1)).astype(int)
        return np.diff(edges)

    def check(self, capacity_Ah: float) -> None:
        """Fail before any solve if ``soc_final`` is out of reach at ``i_max_A``.

        Raises
        ------
        InfeasibleProblemError
            With the minimum charge time at ``i_max_A``.
        """
        if self.i_max_A is None:
            return
        needed_As = (self.soc_final - self.soc0) * capacity_Ah * 3600.0
        if self.i_max_A * self.t_final_s < needed_As:
            t_min = needed_As / self.i_max_A
            raise InfeasibleProblemError(
                f"soc_final = {self.soc_final} cannot be reached in {self.t_final_s / 60:.1f} min at "
                f"i_max_A = {self.i_max_A:.3g} A: the minimum time is {t_min / 60:.1f} min"
            )
