"""The output margins of the surrogate's plans: what keeps the DFN inside its bounds.

The surrogate errs, so a plan that only just keeps its outputs inside the bounds takes
the DFN outside them. :class:`MarginPolicy` turns what is known of that error into each
plan's :class:`Margins`: the validation back-off (Fig. 3), the observer's voltage
disturbance fading ahead (offset-free MPC, Pannocchia & Rawlings 2003), the plating
margin that follows it, and the inter-sample dip of ``eta2`` (:func:`intersample_dip`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem, quadrature
from agecharge_edu.plant.trajectory import OUTPUT_NAMES

__all__ = [
    "PLATING_MARGIN",
    "MarginPolicy",
    "MarginSettings",
    "Margins",
    "intersample_dip",
    "offsets_at",
]

#: The plating margin per volt of measured voltage disturbance [V/V].
PLATING_MARGIN = 0.4


@dataclass(frozen=True)
class Margins:
    """The output margins of one plan.

    Attributes
    ----------
    backoff : dict
        ``{name: margin}``: how far inside each of the problem's bounds to keep the output.
    offset : dict
        ``{name: offset}`` added to the prediction: a number, or one per remaining second.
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
        How long the observer's voltage disturbance is trusted ahead [s].
    plating_margin : float
        The plating bound's margin per volt of positive voltage disturbance, in [0, 10].
    intersample : bool or None
        Keep the plating bound between the planner's samples too; None: the design's choice.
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
        The closed loop's observer design; None for an open-loop plan.
    settings : MarginSettings, optional
    heat_error : dict, optional
        ``{"temperature_K": (over, under)}``: the heat model's validation error range
        (``surrogate.heat_model.cached_heat_error_range``), the back-off of a bound on
        ``temperature_K``; default none (no back-off on it).

    Attributes
    ----------
    backoff : dict
        The constant back-off of every plan.
    """

    def __init__(
        self, surrogate, problem: ChargingProblem, design=None, settings=None, heat_error=None
    ):
        from agecharge_edu.surrogate.validation import backoff_from, validation_error

        self.problem = problem
        self.settings = settings = MarginSettings() if settings is None else settings
        bounds = problem.output_bounds
        offset_free = design is not None and design.offset_free
        backs_off = design is None or design.backs_off
        self._fade = offset_free and "voltage" in bounds
        # the validation error, read once, where a back-off or the fade's prior needs it
        error = validation_error(surrogate) if backs_off or self._fade else None
        if not backs_off:
            self.backoff = {}
        else:
            exclude = ("eta2", "voltage") if offset_free else ("eta2",)
            if heat_error is not None:
                error = {**error, **heat_error}
            elif "temperature_K" in bounds:  # no validation of the heat model: no back-off
                exclude += ("temperature_K",)
            self.backoff = backoff_from(error, bounds, exclude)
        self._plating = self._fade and settings.plating_margin > 0 and "eta2" in bounds
        intersample = settings.intersample
        if intersample is None:
            intersample = design is not None and design.intersample
        self.intersample = bool(intersample) and design is not None and "eta2" in bounds
        if self._fade:
            prior = backoff_from(error, {"voltage": bounds["voltage"]})
            self._prior = prior["voltage"]
            tau = np.arange(int(problem.interval_steps().sum())) * problem.dt
            self._decay = np.exp(-tau / settings.fade_s)

    def margins(self, remaining: int | None = None, disturbance: float = 0.0, dip=None) -> Margins:
        """The margins of a plan with ``remaining`` seconds to go.

        Parameters
        ----------
        remaining : int, optional
            Seconds from the plan's first interval to the end (default the whole charge).
        disturbance : float
            The observer's estimated voltage disturbance ``d`` now [V].
        dip : ndarray, optional
            The previous plan's inter-sample dip of ``eta2``, per second.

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

    Parameters
    ----------
    plan : agecharge_edu.charging.mpc.Plan
    problem : ChargingProblem
        The plan's problem.
    name : str
        The output (default ``"eta2"``).

    Returns
    -------
    ndarray
        Per second from interval ``plan.k``: its interval's 1-s minimum less its samples' (<= 0).
    """
    interval, offset, _ = quadrature(problem)
    steps = problem.interval_steps()[plan.k :]
    start = np.concatenate([[0], np.cumsum(steps)[:-1]])  # each interval's first second
    y = plan.outputs_1s.get(name)  # computed with the plan; else from the full prediction
    y = np.asarray(getattr(plan.predicted, name) if y is None else y, dtype=float)
    live = interval >= plan.k  # samples in order, samples_per_interval to an interval
    sampled = y[start[interval[live] - plan.k] + offset[live] + 1]
    lowest = np.minimum.reduceat(y[1:], start)  # each interval's 1-s minimum
    dip = lowest - sampled.reshape(steps.size, -1).min(axis=1)
    return np.repeat(np.minimum(dip, 0.0), steps)


def offsets_at(offset: dict, k: int, steps, sample_interval, sample_offset):
    """An output offset at the quadrature samples and at every remaining second from ``k``.

    Parameters
    ----------
    offset : dict
        ``{name: number or one per remaining second}`` (:attr:`Margins.offset`).
    k : int
        The plan's first interval.
    steps : ndarray of int
        Steps per interval.
    sample_interval, sample_offset : ndarray of int
        Each quadrature sample's interval and its steps from the interval's start.

    Returns
    -------
    tuple of dict
        ``(at_samples, at_seconds)``.
    """
    remaining = int(steps[k:].sum())
    start = np.concatenate([[0], np.cumsum(steps)])
    # seconds from the start of interval k to each sample (elapsed samples: 0)
    second = np.maximum(start[sample_interval] + sample_offset - start[k], 0)
    at_samples, at_seconds = {}, {}
    for name, value in offset.items():
        arr = np.asarray(value, dtype=float)
        if name not in OUTPUT_NAMES or arr.ndim > 1 or not np.all(np.isfinite(arr)):
            raise ValueError(
                f"margins.offset: {name!r}: {value!r} must be a finite offset (a number, or "
                f"one per remaining second) of one of {OUTPUT_NAMES}"
            )
        if arr.ndim == 0:
            at_samples[name], at_seconds[name] = float(arr), float(arr)
            continue
        if arr.size < remaining:
            raise ValueError(
                f"margins.offset[{name!r}] needs an offset for each of the {remaining} "
                f"remaining seconds, got {arr.size}"
            )
        at_samples[name], at_seconds[name] = arr[second], arr[:remaining]
    return at_samples, at_seconds
