"""The output margins of the surrogate's plans: one policy for what keeps the DFN inside its bounds.

The surrogate errs, so a plan that only just keeps the surrogate's outputs inside the
bounds takes the DFN's outside them. :class:`MarginPolicy` is the one place that turns
what is known of that error into each plan's :class:`Margins`:

* **the validation error** (:attr:`Margins.backoff`): a bounded output is kept inside
  its bound by the surrogate's worst error on the validation profile in the bound's
  unsafe direction (:func:`agecharge_edu.surrogate.validation.validation_error`,
  :func:`~agecharge_edu.surrogate.validation.backoff_from`; Fig. 3). The plating bound
  on ``eta2`` gets none: its worst validation error arises at low SOC and high
  current, far from where the bound binds (``docs/methods.md``). An observer that
  measures the voltage error (offset-free, :attr:`ObserverDesign.offset_free
  <agecharge_edu.estimation.designs.ObserverDesign.offset_free>`) takes the
  voltage's place in this list, and the paper's design has no back-off at all;
* **the observer's disturbance** (:attr:`Margins.offset`): the MPC's voltage
  prediction ``tau`` seconds ahead is corrected by ``b + (d - b) exp(-tau / fade_s)``,
  the measured disturbance ``d`` now fading into the validation back-off ``b`` for the
  far future (offset-free MPC, Pannocchia & Rawlings 2003);
* **the plating margin**: a cell whose voltage runs above the surrogate's (``d > 0``)
  runs its negative electrode's ``eta2`` below the model's too, so the plan keeps
  ``eta2`` ``plating_margin * d`` above its bound, fading ahead as the voltage
  correction does;
* **the inter-sample dip**: the planner bounds its outputs at its quadrature samples;
  under a constant current ``eta2`` falls through an interval, so each plan's plating
  bound is tightened by how far the previous plan's own 1-s prediction dipped below
  its samples (:func:`intersample_dip`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem, quadrature

__all__ = ["PLATING_MARGIN", "MarginPolicy", "MarginSettings", "Margins", "intersample_dip"]

#: The plating margin per volt of measured voltage disturbance
#: (:attr:`MarginSettings.plating_margin`), tuned on the cell at 20 °C only, as the 90th
#: percentile of ``-e_eta2 / e_V`` over the seconds of its 60-min closed loop within
#: 10 mV of the plating bound with ``e_V > 1 mV`` (the surrogate's errors in ``eta2``
#: and in the voltage); lecture 08 reports the cases held out.
PLATING_MARGIN = 0.4


@dataclass(frozen=True)
class Margins:
    """The output margins of one plan.

    Attributes
    ----------
    backoff : dict
        ``{name: margin}``: the planner keeps the output ``margin`` inside each of the
        problem's bounds on it (the surrogate's validation error).
    offset : dict
        ``{name: offset}`` added to the surrogate's prediction of an output: a number
        for the whole horizon, or one value per remaining second from the plan's first
        interval (an estimate that fades ahead).
    """

    backoff: dict = field(default_factory=dict)
    offset: dict = field(default_factory=dict)

    def tightened(self, name: str, dip: np.ndarray) -> Margins:
        """These margins with the lower bound of ``name`` tightened by ``-dip`` (<= 0, per second)."""
        return Margins(self.backoff, {**self.offset, name: self.offset.get(name, 0.0) + dip})


@dataclass(frozen=True)
class MarginSettings:
    """How the closed loop's margins follow the observer.

    Attributes
    ----------
    fade_s : float
        How long an offset-free observer's voltage disturbance is trusted ahead [s].
    plating_margin : float
        The plating bound's margin per volt of positive voltage disturbance [V/V], in
        [0, 10]; 0 leaves the bound as it is.
    intersample : bool or None
        Keep the plating bound between the planner's samples too; None: the observer
        design's choice (:attr:`ObserverDesign.intersample
        <agecharge_edu.estimation.designs.ObserverDesign.intersample>`).
    """

    fade_s: float = 600.0
    plating_margin: float = PLATING_MARGIN
    intersample: bool | None = None

    def __post_init__(self):
        if not (isinstance(self.fade_s, (int, float)) and self.fade_s > 0):
            raise ValueError(f"fade_s must be a positive number of seconds, got {self.fade_s!r}")
        m = self.plating_margin
        if not (isinstance(m, (int, float)) and 0.0 <= m <= 10.0):
            raise ValueError(f"plating_margin must lie in [0, 10] V/V, got {m!r}")
        if not (self.intersample is None or isinstance(self.intersample, (bool, np.bool_))):
            raise ValueError(f"intersample must be True, False or None, got {self.intersample!r}")


class MarginPolicy:
    """The margins of every plan of a charge, on one surrogate for one problem.

    Parameters
    ----------
    surrogate : Surrogate
        The planner's surrogate; its validation error gives the back-off.
    problem : ChargingProblem
    design : ObserverDesign, optional
        The closed loop's observer design; None for an open-loop (offline) plan.
    settings : MarginSettings, optional

    Attributes
    ----------
    backoff : dict
        The constant back-off of every plan (:attr:`Margins.backoff`).
    """

    def __init__(self, surrogate, problem: ChargingProblem, design=None, settings=None):
        from agecharge_edu.surrogate.validation import backoff_from, validation_error

        self.problem = problem
        self.settings = settings = MarginSettings() if settings is None else settings
        bounds = problem.output_bounds
        offset_free = design is not None and design.offset_free
        if design is not None and not design.backs_off:
            self.backoff = {}
        else:
            exclude = ("eta2", "voltage") if offset_free else ("eta2",)
            self.backoff = backoff_from(validation_error(surrogate), bounds, exclude)
        self._fade = offset_free and "voltage" in bounds
        self._plating = self._fade and settings.plating_margin > 0 and "eta2" in bounds
        intersample = settings.intersample
        if intersample is None:
            intersample = design is not None and design.intersample
        self.intersample = bool(intersample) and design is not None and "eta2" in bounds
        if self._fade:
            prior = backoff_from(validation_error(surrogate), {"voltage": bounds["voltage"]})
            self._prior = prior["voltage"]
            tau = np.arange(int(problem.interval_steps().sum())) * problem.dt
            self._decay = np.exp(-tau / settings.fade_s)

    def margins(self, remaining: int | None = None, disturbance: float = 0.0, dip=None) -> Margins:
        """The margins of a plan with ``remaining`` seconds to go.

        Parameters
        ----------
        remaining : int, optional
            Seconds from the plan's first interval to the end of the charge (default
            the whole charge).
        disturbance : float
            The observer's estimated voltage disturbance ``d`` now [V].
        dip : ndarray, optional
            The previous plan's inter-sample dip of ``eta2`` (:func:`intersample_dip`),
            per second from that plan's start; ignored unless :attr:`intersample`.

        Returns
        -------
        Margins
        """
        if remaining is None:
            remaining = int(self.problem.interval_steps().sum())
        offset = {}
        if self._fade:  # eq. (12) + d: the disturbance now, fading into the validation prior
            b, d = self._prior, disturbance
            ahead = self._decay[:remaining]
            offset["voltage"] = b + (d - b) * ahead
            if self._plating and d > 0:  # the plating margin follows the measured error
                offset["eta2"] = -self.settings.plating_margin * d * ahead
        margins = Margins(self.backoff, offset)
        if self.intersample and dip is not None:  # the last plan's dip, where this one starts
            margins = margins.tightened("eta2", dip[-remaining:])
        return margins


def intersample_dip(plan, problem: ChargingProblem, name: str = "eta2") -> np.ndarray:
    """How far a plan's 1-s prediction of a lower-bounded output falls between its samples.

    The planner bounds its outputs at the quadrature samples of each interval
    (:func:`agecharge_edu.charging.problem.quadrature`); its 1-s prediction
    (:attr:`agecharge_edu.charging.mpc.Plan.predicted`) shows where the output goes in
    between. Per interval, the dip is the 1-s minimum less the samples' minimum (0 if
    the samples see the minimum).

    Parameters
    ----------
    plan : agecharge_edu.charging.mpc.Plan
    problem : ChargingProblem
        The plan's problem.
    name : str
        The output (default ``"eta2"``, the plating bound).

    Returns
    -------
    ndarray
        One value per second from the start of interval ``plan.k`` (<= 0): the
        interval's dip, the same for each of its seconds.
    """
    interval, offset, _ = quadrature(problem)
    steps = problem.interval_steps()
    start = np.concatenate([[0], np.cumsum(steps)]) - np.sum(steps[: plan.k])
    y = np.asarray(getattr(plan.predicted, name), dtype=float)
    out = np.zeros(int(steps[plan.k :].sum()))
    for i in range(plan.k, steps.size):
        a, b = int(start[i]), int(start[i + 1])
        sampled = y[a + offset[interval == i] + 1]
        out[a:b] = min(float(np.min(y[a + 1 : b + 1]) - np.min(sampled)), 0.0)
    return out
