"""Standard charging protocols on the plant: CC-CV and multi-stage CC (MSCC).

Both run on the DFN, with its voltage-controlled step for the CV phase, and stop
exactly at the SOC target (or, with ``soc_target=None``, at the current cut-off
``i_cut_A``): the crossing step is repeated with the fraction of ``dt`` that lands on
it, so the charge time is continuous in the current and ``*_for_time`` can solve for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from scipy.optimize import brentq

from agecharge_edu.charging.problem import InfeasibleProblemError
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.trajectory import PlantError, PlantState, PlantTrajectory

__all__ = [
    "CCCV",
    "MSCC",
    "TIME_SOLVERS",
    "MSCCShape",
    "ProtocolCharge",
    "cccv_for_time",
    "mscc_for_time",
]


def _check_window(soc0, soc_target):
    """``soc0`` and ``soc_target`` in [0, 1], the target above the start (None: ``soc0`` only)."""
    pairs = (
        (("soc0", soc0),) if soc_target is None else (("soc0", soc0), ("soc_target", soc_target))
    )
    for name, value in pairs:
        if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
            raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")
    if soc_target is not None and not soc_target > soc0:
        raise ValueError(f"soc_target ({soc_target}) must exceed soc0 ({soc0})")


@dataclass(frozen=True)
class ProtocolCharge:
    """A protocol, the trajectory it produced and its charge time.

    Attributes
    ----------
    protocol : CCCV or MSCC
    trajectory : PlantTrajectory
        Ends exactly at the SOC target or the current cut-off.
    charge_time_s : float
        Time to reach the SOC target (or the current cut-off) [s].
    q_loss_Ah : float
        Capacity lost to the side reaction during the charge [A h].
    fine_runs, coarse_runs : int
        The charges simulated to find this one, at ``dt`` and on coarser steps.
    """

    protocol: object
    trajectory: PlantTrajectory
    charge_time_s: float
    fine_runs: int = field(default=1, compare=False)
    coarse_runs: int = field(default=0, compare=False)

    @property
    def q_loss_Ah(self) -> float:
        return float(self.trajectory.q_loss[-1])


def _check_cutoff(i_cut_A, soc_target):
    """``i_cut_A`` None or a positive current [A]; at least one way for a charge to end."""
    if i_cut_A is not None and not (
        isinstance(i_cut_A, (int, float)) and math.isfinite(i_cut_A) and i_cut_A > 0
    ):
        raise ValueError(f"i_cut_A must be None or a current > 0 [A], got {i_cut_A!r}")
    if soc_target is None and i_cut_A is None:
        raise ValueError("soc_target is None: give i_cut_A (the CV phase's end) instead")


def _run_stages(plant: DFN, stages, v_max, soc0, soc_target, dt, t_max_s, i_cut=None):
    """CC stages ``(current, soc_end)``, each ending at ``v_max`` too, then CV to the end."""
    state = plant.initial_state(soc0)
    outputs = [plant.rest_outputs(state)]
    stage = 0
    cv = False

    def advance(s: PlantState, h: float):
        if cv:
            return plant.step_voltage(s, v_max, h)
        return plant.step(s, stages[stage][0], h)

    while True:
        if state.time_s >= t_max_s:
            end = f"the SOC target {soc_target}" if soc_target is not None else ""
            if i_cut is not None:
                end += (" or " if end else "") + f"the current cut-off {i_cut:.3g} A"
            raise PlantError(
                f"SOC {state.soc:.3f} after {t_max_s / 60:.0f} min: {end} was not reached",
                state.time_s,
                "soc",
            )
        new, out = advance(state, dt)
        if not cv and out.voltage > v_max:
            # the voltage limit is met: hold it, unless that needs more current than the stage's
            trial, trial_out = plant.step_voltage(state, v_max, dt)
            if trial_out.current_A <= stages[stage][0]:
                if stage + 1 < len(stages):
                    stage += 1
                    continue
                cv = True
                new, out = trial, trial_out
        if soc_target is not None and new.soc >= soc_target:
            theta = (soc_target - state.soc) / (new.soc - state.soc)
            if theta > 1e-9:
                new, out = advance(state, theta * dt)
                outputs.append(out)
            state = new
            break
        if cv and i_cut is not None and out.current_A <= i_cut:
            # the cut-off falls inside this step: end there (interpolated in the current)
            before = state.current_A
            if before > i_cut and before > out.current_A:
                theta = (before - i_cut) / (before - out.current_A)
                if theta < 1.0 - 1e-9:
                    new, out = advance(state, theta * dt)
            outputs.append(out)
            state = new
            break
        if not cv and stage + 1 < len(stages) and new.soc >= stages[stage][1]:
            # the stage's SOC break falls inside this step: switch there (a partial step)
            theta = (stages[stage][1] - state.soc) / (new.soc - state.soc)
            if theta > 1e-9:
                new, out = advance(state, theta * dt)
            stage += 1
        state = new
        outputs.append(out)
    return PlantTrajectory.from_outputs(outputs, state), state.time_s


@dataclass(frozen=True)
class CCCV:
    """Constant current ``current_A`` up to ``v_max_V``, then constant voltage.

    Parameters
    ----------
    current_A : float
        CC-phase current [A], > 0.
    v_max_V : float
        CV voltage [V].
    soc_target : float or None
        The charge ends at this true SOC; None: ``i_cut_A`` ends it.
    i_cut_A : float, optional
        The CV phase ends when its current falls to this [A] (e.g. C/20).
    """

    current_A: float
    v_max_V: float = 4.2
    soc_target: float | None = 0.9
    i_cut_A: float | None = None

    def __post_init__(self):
        if not (math.isfinite(self.current_A) and self.current_A > 0):
            raise ValueError(f"current_A must be > 0 (charging), got {self.current_A!r}")
        if not 0 < self.v_max_V < 10:
            raise ValueError(f"v_max_V must lie in (0, 10) V, got {self.v_max_V!r}")
        _check_cutoff(self.i_cut_A, self.soc_target)

    def run(self, plant: DFN, soc0: float = 0.2, dt: float = 1.0, t_max_s: float = 36000.0):
        """Charge ``plant`` from rest at ``soc0``; returns a :class:`ProtocolCharge`."""
        _check_window(soc0, self.soc_target)
        stages = [(self.current_A, 2.0)]
        traj, t = _run_stages(
            plant, stages, self.v_max_V, soc0, self.soc_target, dt, t_max_s, self.i_cut_A
        )
        return ProtocolCharge(self, traj, t)


@dataclass(frozen=True)
class MSCC:
    """Multi-stage constant current: decreasing currents, then CV at ``v_max_V``.

    Parameters
    ----------
    currents_A : tuple of float
        Stage currents [A], positive and non-increasing.
    soc_breaks : tuple of float
        SOC at which each stage but the last ends; a stage also ends at ``v_max_V``.
    v_max_V : float
    soc_target : float or None
        As :class:`CCCV`.
    i_cut_A : float, optional
        As :class:`CCCV`.
    """

    currents_A: tuple
    soc_breaks: tuple
    v_max_V: float = 4.2
    soc_target: float | None = 0.9
    i_cut_A: float | None = None

    def __post_init__(self):
        cur = tuple(float(c) for c in self.currents_A)
        if not cur or any(not (math.isfinite(c) and c > 0) for c in cur):
            raise ValueError(f"currents_A must be positive currents, got {self.currents_A!r}")
        if any(b > a for a, b in zip(cur, cur[1:], strict=False)):
            raise ValueError(f"currents_A must be non-increasing, got {self.currents_A!r}")
        if len(self.soc_breaks) != len(cur) - 1:
            raise ValueError(
                f"soc_breaks must have {len(cur) - 1} entries (stages - 1), "
                f"got {len(self.soc_breaks)}"
            )
        object.__setattr__(self, "currents_A", cur)
        object.__setattr__(self, "soc_breaks", tuple(float(b) for b in self.soc_breaks))
        _check_cutoff(self.i_cut_A, self.soc_target)

    def run(self, plant: DFN, soc0: float = 0.2, dt: float = 1.0, t_max_s: float = 36000.0):
        """Charge ``plant`` from rest at ``soc0``; returns a :class:`ProtocolCharge`."""
        _check_window(soc0, self.soc_target)
        stages = list(zip(self.currents_A, (*self.soc_breaks, 2.0), strict=True))
        traj, t = _run_stages(
            plant, stages, self.v_max_V, soc0, self.soc_target, dt, t_max_s, self.i_cut_A
        )
        return ProtocolCharge(self, traj, t)


#: The coarse steps of the ``*_for_time`` searches, in units of ``dt``.
_COARSE_STEPS = (20.0, 10.0)
#: A ``*_for_time`` charge lasts ``t_final_s`` within this [s].
_TIME_TOLERANCE_S = 1.0


class _Search:
    """The runs of one ``*_for_time`` search, each kept, and how many of each kind."""

    def __init__(self, make, plant, t_final_s, soc0, soc_target, dt, what):
        if not (isinstance(t_final_s, (int, float)) and t_final_s > 0):
            raise ValueError(f"t_final_s must be a positive number of seconds, got {t_final_s!r}")
        _check_window(soc0, soc_target)
        self.make, self.plant, self.t_final_s = make, plant, t_final_s
        self.soc0, self.soc_target, self.dt, self.what = soc0, soc_target, dt, what
        self.t_max = 4.0 * t_final_s + 3600.0
        self.runs = {}
        self.fine_runs = self.coarse_runs = 0

    def run(self, current, step=None):
        step = self.dt if step is None else step
        key = (current, step)
        if key not in self.runs:
            if step == self.dt:
                self.fine_runs += 1
            else:
                self.coarse_runs += 1
            self.runs[key] = self.make(current).run(self.plant, self.soc0, step, self.t_max)
        return self.runs[key]

    def gap(self, current, step=None):
        return self.run(current, step).charge_time_s - self.t_final_s

    def predicted_gap(self, current):
        """The fine run's gap, extrapolated from runs on 20 and 10 steps (Richardson).

        ``t(dt) = t(h2) - (t(h1) - t(h2)) (h2 - dt) / (h1 - h2)``.
        """
        h1, h2 = _COARSE_STEPS[0] * self.dt, _COARSE_STEPS[1] * self.dt
        g1, g2 = self.gap(current, h1), self.gap(current, h2)
        return g2 - (g1 - g2) * (h2 - self.dt) / (h1 - h2)

    def result(self, current):
        charge = self.run(current)
        return replace(charge, fine_runs=self.fine_runs, coarse_runs=self.coarse_runs)

    def infeasible(self, i_max):
        """The error of a charge time that no scale current up to ``i_max`` reaches."""
        return InfeasibleProblemError(
            f"t_final_s = {self.t_final_s / 60:.1f} min is shorter than any {self.what} "
            f"charge from SOC {self.soc0} to {self.soc_target} can reach: the minimum is "
            f"{self.run(i_max).charge_time_s / 60:.1f} min (at the largest current "
            f"searched, i_max = {i_max:.3g} A)"
        )


def _coarse_root(search, i_low, i_high, g_low):
    """Secant in ``x = 1 / I`` on the coarsest runs, safeguarded by bisection.

    Returns the last current and secant slope, or None if even ``i_high`` is too slow.
    """
    h = _COARSE_STEPS[0] * search.dt
    x_slow, x_min = 1.0 / i_low, 1.0 / i_high  # the gap grows with x
    x_fast = None  # the largest x known to be fast enough
    # t ~ 1/I: the first step scales the current by the charge-time ratio
    x = min(max(x_slow * search.t_final_s / (search.t_final_s + g_low), x_min), x_slow)
    points = [(x_slow, g_low)]
    for _ in range(12):
        g = search.gap(1.0 / x, h)
        points.append((x, g))
        if abs(g) <= 2.0 * _TIME_TOLERANCE_S:  # the fine run's shift corrects the rest
            break
        if g > 0:
            x_slow = x
            if x <= x_min:
                return None  # i_high, and still too slow
        else:
            x_fast = x
        (x1, g1), (x2, g2) = points[-2], points[-1]
        x_new = x2 - g2 * (x2 - x1) / (g2 - g1) if g2 != g1 else None
        end = x_min if x_fast is None else x_fast
        if x_new is None or not end < x_new < x_slow:  # outside the bracket
            x_new = end if x_fast is None else 0.5 * (end + x_slow)
        if abs(x_new - x) < 1e-5 * x * x:  # a step of less than 10 uA
            break
        x = x_new
    (x1, g1), (x2, g2) = points[-2], points[-1]
    slope = (g2 - g1) / (x2 - x1) if x2 != x1 else None
    return 1.0 / x, slope


def _coarse_phase(search, i_low, i_max, fine):
    """The coarse search and its first fine run: the current found (or None) and the slope."""
    tol = _TIME_TOLERANCE_S
    g_low = search.gap(i_low, _COARSE_STEPS[0] * search.dt)
    if g_low <= 20.0 * search.dt and search.predicted_gap(i_low) <= 1.5 * tol:
        fine.append((i_low, search.gap(i_low)))
        if fine[-1][1] <= tol:
            return i_low, None
    if i_low >= i_max:
        raise search.infeasible(i_max)
    root = _coarse_root(search, i_low, i_max, g_low)
    if root is None:  # too slow at i_max on coarse runs: the fine run decides
        fine.append((i_max, search.gap(i_max)))
        if fine[-1][1] > 0:
            raise search.infeasible(i_max)
        return (i_max if fine[-1][1] >= -tol else None), None
    current, slope = root
    predicted = search.predicted_gap(current)
    if slope:  # move along the coarse slope by the fine run's predicted gap
        x = 1.0 / current - predicted / slope
        current = min(max(1.0 / x, i_low), i_max) if x > 0 else i_max
    fine.append((current, search.gap(current)))
    return (current if abs(fine[-1][1]) <= _TIME_TOLERANCE_S else None), slope


def _fine_corrections(search, fine, slope, i_low, i_max):
    """A Newton step on the coarse ``slope``, then secant steps, on fine runs."""
    for _ in range(4):
        if fine and slope and (len(fine) < 2 or fine[-1][1] == fine[-2][1]):
            x = 1.0 / fine[-1][0] - fine[-1][1] / slope
        elif len(fine) >= 2 and fine[-1][1] != fine[-2][1]:
            (i1, g1), (i2, g2) = fine[-2], fine[-1]
            x1, x2 = 1.0 / i1, 1.0 / i2
            x = x2 - g2 * (x2 - x1) / (g2 - g1)
        else:
            break
        current = min(max(1.0 / x, i_low), i_max) if x > 0 else i_max
        if any(current == c for c, _ in fine):
            break
        fine.append((current, search.gap(current)))
        if abs(fine[-1][1]) <= _TIME_TOLERANCE_S:
            return current
    return None


def _bracketed(search, fine, i_low, i_max):
    """The fallback: Brent on fine runs between too slow and too fast; else the nearest run."""
    tol, gap = _TIME_TOLERANCE_S, search.gap

    def closest():  # a switching step can jump: the fine run nearest t_final_s
        fines = [c for c, step in search.runs if step == search.dt]
        return search.result(min(fines, key=lambda c: abs(search.gap(c))))

    above = [c for c, g in fine if g > 0]
    if not above:  # i_low is slow enough unless its 1-s run is already the answer
        g_low = gap(i_low)
        if abs(g_low) <= tol:
            return search.result(i_low)
        if g_low < 0:  # faster than a pure CC charge: only a switching step does this
            return closest()
        above = [i_low]
    below = [c for c, g in fine if g < 0]
    if not below:
        if gap(i_max) > 0:
            raise search.infeasible(i_max)
        below = [i_max]
    current = brentq(gap, max(above), min(below), xtol=1e-4, rtol=1e-9, maxiter=60)
    if abs(search.gap(current)) > tol:
        return closest()
    return search.result(current)


def _solve_for_time(search, i_max):
    """Find the scale current whose charge lasts ``t_final_s`` (within 1 s)."""
    # a pure CC charge at i_low takes exactly t_final_s; CV only adds
    capacity, window = search.plant.capacity_Ah, search.soc_target - search.soc0
    i_low = min(capacity * window * 3600.0 / search.t_final_s, i_max)
    fine = []  # (current, gap) of the fine runs
    try:
        found, slope = _coarse_phase(search, i_low, i_max, fine)
    except PlantError:
        found, slope = None, None  # a coarse step failed: correct on fine runs only
    if found is None:
        found = _fine_corrections(search, fine, slope, i_low, i_max)
    if found is None:
        return _bracketed(search, fine, i_low, i_max)
    return search.result(found)


def cccv_for_time(
    plant: DFN,
    t_final_s: float,
    soc0: float = 0.2,
    soc_target: float = 0.9,
    v_max_V: float | None = None,
    i_max_A: float | None = None,
    dt: float = 1.0,
) -> ProtocolCharge:
    """The CC-CV charge from ``soc0`` to ``soc_target`` that lasts ``t_final_s``.

    Parameters
    ----------
    plant : DFN
    t_final_s : float
        Required charge time [s].
    soc0, soc_target : float
    v_max_V : float, optional
        CV voltage; default the cell's ``v_max_V``.
    i_max_A : float, optional
        Largest CC current searched [A]; default 3C.
    dt : float

    Returns
    -------
    ProtocolCharge
        Its charge time is within 1 s of ``t_final_s``.

    Raises
    ------
    InfeasibleProblemError
        (a ``ValueError``) If no CC current up to ``i_max_A`` is fast enough.
    """
    v_max = plant.cell.v_max_V if v_max_V is None else v_max_V
    i_max = 3.0 * plant.cell.nominal_capacity_Ah if i_max_A is None else i_max_A
    search = _Search(
        lambda i: CCCV(i, v_max, soc_target), plant, t_final_s, soc0, soc_target, dt, "CC-CV"
    )
    return _solve_for_time(search, i_max)


@dataclass(frozen=True)
class MSCCShape:
    """The shape of a multi-stage CC charge, to be scaled by its first stage's current.

    Parameters
    ----------
    ratios : tuple of float
        Each stage's current over the first's: starts with 1.0, non-increasing.
    soc_breaks : tuple of float
        SOC at which each stage but the last ends.
    """

    ratios: tuple = (1.0, 0.7, 0.4)
    soc_breaks: tuple = (0.5, 0.7)

    def __post_init__(self):
        ratios = tuple(float(r) for r in self.ratios)
        if not ratios or ratios[0] != 1.0:
            raise ValueError(f"ratios must start with 1.0 (the first stage), got {ratios!r}")
        object.__setattr__(self, "ratios", ratios)
        self.protocol(1.0)  # validates the ratios and soc_breaks

    def protocol(self, current_A, v_max_V=4.2, soc_target=0.9, i_cut_A=None) -> MSCC:
        """The :class:`MSCC` of this shape whose first stage charges at ``current_A``."""
        currents = tuple(r * current_A for r in self.ratios)
        return MSCC(currents, self.soc_breaks, v_max_V, soc_target, i_cut_A)


def mscc_for_time(
    plant: DFN,
    t_final_s: float,
    soc0: float = 0.2,
    soc_target: float = 0.9,
    shape: MSCCShape | None = None,
    v_max_V: float | None = None,
    i_max_A: float | None = None,
    dt: float = 1.0,
) -> ProtocolCharge:
    """The MSCC charge of ``shape`` that lasts ``t_final_s``.

    Parameters
    ----------
    plant, t_final_s, soc0, soc_target, v_max_V, dt
        As :func:`cccv_for_time`.
    shape : MSCCShape, optional
        Default ``MSCCShape()``: 1, 0.7 and 0.4, switching at SOC 0.5 and 0.7.
    i_max_A : float, optional
        Largest first-stage current searched [A]; default 3C.

    Returns
    -------
    ProtocolCharge
        Its charge time is within 1 s of ``t_final_s``.

    Raises
    ------
    InfeasibleProblemError
        As :func:`cccv_for_time`.
    """
    v_max = plant.cell.v_max_V if v_max_V is None else v_max_V
    i_max = 3.0 * plant.cell.nominal_capacity_Ah if i_max_A is None else i_max_A
    shape = MSCCShape() if shape is None else shape

    def make(current):
        return shape.protocol(current, v_max, soc_target)

    make(1.0)  # validates soc_target before any simulation
    search = _Search(make, plant, t_final_s, soc0, soc_target, dt, "MSCC")
    return _solve_for_time(search, i_max)


#: Each protocol strategy's time solver, by its name in ``STRATEGIES``.
TIME_SOLVERS = {"cccv": cccv_for_time, "mscc": mscc_for_time}
