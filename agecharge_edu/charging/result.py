"""The one result of a charge: :class:`ChargeResult`, judged on the DFN's own trajectory.

Every strategy returns one, and a charge read back from the sweep's cache is one too.
Its loss, final SOC, bound violations and :attr:`~ChargeResult.status` are read off the
plant's trajectory, never off an estimate.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.registry import STRATEGIES
from agecharge_edu.metrics import EstimateErrors, bound_violations
from agecharge_edu.plant.trajectory import PlantError, PlantTrajectory
from agecharge_edu.storage import atomic_write

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from agecharge_edu.charging.mpc import Plan

__all__ = [
    "ChargeResult",
    "LossAtTarget",
    "SOC_TOLERANCE",
    "Status",
    "crossing",
    "loss_at_target",
    "loss_to_compare",
]

#: A charge is delivered when the DFN's final SOC is within this of ``problem.soc_final``.
SOC_TOLERANCE = 2e-3

#: How close to an output bound counts as reaching it (names what stopped a short charge).
_BOUND_REACHED = 5e-3
#: A cap counts as held by the currents within this fraction of ``i_max_A``.
_CAP_REL = 1e-3

#: The longest extension :func:`loss_at_target` runs [s].
MAX_EXTENSION_S = 900.0
#: Below this last current [A] a short charge is not extended (it would never arrive).
_MIN_EXTENSION_CURRENT_A = 1e-3

#: Trajectory arrays a stored series may lack (read back as None).
_OPTIONAL_SERIES = frozenset({"temperature_K"})


class Status(str):
    """Whether a charge delivered its target SOC, and if not why: a kind and a reason.

    A status is its text: ``"ok"``, or ``"<kind>: <reason>"``.

    Examples
    --------
    >>> status = Status.parse("over: final SOC 0.9150 > target 0.9")
    >>> status.kind, status.ok, status.missed, status == "over: final SOC 0.9150 > target 0.9"
    ('over', False, True, True)

    Attributes
    ----------
    kind : str
        One of :attr:`KINDS`: ``"ok"``, ``"short"`` or ``"over"`` (missed, results
        kept), ``"infeasible"`` (no charge) or ``"failed"`` (worker died twice).
    reason : str
        Why, in one line (empty for ``"ok"``).
    """

    #: The kinds of status, in the order above.
    KINDS = ("ok", "short", "over", "infeasible", "failed")

    kind: str
    reason: str

    def __new__(cls, kind: str, reason: str = ""):
        if kind not in cls.KINDS:
            raise ValueError(f"kind must be one of {cls.KINDS}, got {kind!r}")
        if kind == "ok" and reason:
            raise ValueError(f"an 'ok' status has no reason, got {reason!r}")
        self = super().__new__(cls, kind if kind == "ok" else f"{kind}: {reason}")
        self.kind, self.reason = kind, reason
        return self

    def __getnewargs__(self):
        return (self.kind, self.reason)

    def __setattr__(self, name, value):
        if hasattr(self, "reason"):
            raise AttributeError("a Status is frozen")
        super().__setattr__(name, value)

    @classmethod
    def parse(cls, text) -> Status:
        """The status a row holds as text (``"ok"``, ``"short: ..."``, ...).

        Raises
        ------
        ValueError
            Text that is no status.
        """
        if isinstance(text, Status):
            return text
        if not isinstance(text, str):
            raise ValueError(f"a status is a text, got {text!r}")
        kind, _, reason = text.partition(": ")
        return cls(kind, reason)

    @property
    def ok(self) -> bool:
        """Whether the charge delivered its target SOC."""
        return self.kind == "ok"

    @property
    def missed(self) -> bool:
        """Whether the charge missed its target SOC (``"short"``, ``"over"``)."""
        return self.kind in ("short", "over")

    @property
    def charged(self) -> bool:
        """Whether there was a charge, hence results and a series."""
        return self.kind in ("ok", "short", "over")


def loss_to_compare(table, at_target: bool = True):
    """Each row's capacity loss [A h] to compare charges by: at the target SOC, else as made.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``q_loss_Ah`` and optionally ``q_loss_at_target_Ah``.
    at_target : bool
        False: the loss as made.

    Returns
    -------
    pandas.Series
        Floats (NaN where a row has no charge).
    """
    import pandas as pd

    made = pd.to_numeric(table["q_loss_Ah"], errors="coerce").astype(float)
    if not at_target or "q_loss_at_target_Ah" not in table:
        return made
    at = pd.to_numeric(table["q_loss_at_target_Ah"], errors="coerce").astype(float)
    return at.where(np.isfinite(at), made)


@dataclass(frozen=True)
class LossAtTarget:
    """The DFN's capacity loss at exactly the target SOC (:func:`loss_at_target`).

    Attributes
    ----------
    q_loss_Ah : float or None
        ``Q_l`` where the DFN's SOC reaches the target [A h]; None when unreached.
    marginal_Ah : float or None
        ``dQ_l/dSOC`` over the last ``band`` of SOC [A h per unit SOC].
    how : str
        ``"interpolated"``, ``"extended"``, ``"unreached"`` or ``"not computed"``.
    reason : str
        One line: where the value comes from, or why there is none.
    extension_s : float
        How long the extension ran [s].
    """

    q_loss_Ah: float | None
    marginal_Ah: float | None
    how: str
    reason: str
    extension_s: float = 0.0

    def as_row(self) -> dict:
        """The sweep row's columns ``q_loss_at_target_Ah``, ``dq_loss_dsoc_Ah``, ``at_target``
        and ``extension_s`` (how long the DFN ran on past the charge's end to reach the
        target: 0 for a charge that went past it)."""
        return dict(
            q_loss_at_target_Ah=self.q_loss_Ah,
            dq_loss_dsoc_Ah=self.marginal_Ah,
            at_target=self.reason,
            extension_s=float(self.extension_s),
        )


def crossing(soc, values, level):
    """``values`` interpolated linearly where ``soc`` first reaches ``level`` (None if never).

    Parameters
    ----------
    soc, values : ndarray
        A rising series and the series to read where it crosses.
    level : float

    Returns
    -------
    float or None
    """
    above = np.flatnonzero(soc >= level)
    if above.size == 0:
        return None
    k = int(above[0])
    if k == 0:
        return float(values[0])
    s0, s1 = float(soc[k - 1]), float(soc[k])
    w = (level - s0) / (s1 - s0)
    return float(values[k - 1] + w * (values[k] - values[k - 1]))


def _final_state(plant, traj: PlantTrajectory, dt: float):
    """The trajectory's final state: its own, or rebuilt by re-running its currents from rest."""
    if traj.final_state is not None:
        return traj.final_state, "its final state"
    if abs(float(traj.current[0])) > 0.0:
        raise ValueError("a trajectory without a final state must start at rest to be rebuilt")
    steps = np.diff(traj.time)
    if not np.allclose(steps, dt, rtol=1e-9, atol=1e-9):
        raise ValueError(
            "a trajectory without a final state must have a uniform step to be rebuilt"
        )
    again = plant.simulate(traj.current[1:], dt=dt, soc0=float(traj.soc[0]))
    if abs(float(again.soc[-1]) - float(traj.soc[-1])) > 1e-6:
        raise ValueError(
            f"re-running the currents ends at SOC {float(again.soc[-1]):.6f}, not the "
            f"trajectory's {float(traj.soc[-1]):.6f}: another plant?"
        )
    return again.final_state, "its final state rebuilt by re-running its currents"


def loss_at_target(
    trajectory: PlantTrajectory,
    target_soc: float,
    plant=None,
    band: float = SOC_TOLERANCE,
    max_extension_s: float = MAX_EXTENSION_S,
) -> LossAtTarget:
    """The DFN's capacity loss at exactly the target SOC, and the marginal cost of charge there.

    A charge that reached the target is interpolated where its SOC first crossed it; one
    that stopped short is run on at its last current for at most ``max_extension_s``.
    The marginal cost is the secant over ``[target - band, target]``.

    Parameters
    ----------
    trajectory : PlantTrajectory
        The DFN's charge (at least two samples, starting below the target).
    target_soc : float
        The target SOC, in (0, 1).
    plant : DFN, optional
        The plant that made the trajectory; needed only when the charge stopped short.
    band : float
        Width of the SOC window of the marginal cost.
    max_extension_s : float
        Longest extension [s], > 0.

    Returns
    -------
    LossAtTarget

    Raises
    ------
    ValueError
        Invalid arguments, a short charge without a plant, or an unrebuildable state.

    Examples
    --------
    >>> import numpy as np
    >>> from agecharge_edu.plant.dfn import DFN
    >>> plant = DFN()
    >>> traj = plant.simulate(np.full(300, 10.0), soc0=0.2)   # 5 min at 2C: SOC 0.37
    >>> at = loss_at_target(traj, 0.3)
    >>> at.how, at.q_loss_Ah < float(traj.q_loss[-1])
    ('interpolated', True)
    """
    if not isinstance(trajectory, PlantTrajectory):
        raise ValueError(f"trajectory must be a PlantTrajectory, got {type(trajectory).__name__}")
    if len(trajectory) < 2:
        raise ValueError("trajectory must hold at least two samples")
    soc, q = np.asarray(trajectory.soc, float), np.asarray(trajectory.q_loss, float)
    if not (isinstance(target_soc, (int, float, np.floating)) and 0.0 < target_soc < 1.0):
        raise ValueError(f"target_soc must be a number in (0, 1), got {target_soc!r}")
    target = float(target_soc)
    if not soc[0] < target:
        raise ValueError(
            f"the trajectory starts at SOC {soc[0]:.4f}, not below the target {target:g}"
        )
    if not (isinstance(band, (int, float)) and 0.0 < band < target - soc[0]):
        raise ValueError(f"band must lie in (0, {target - soc[0]:.4g}), got {band!r}")
    if not (isinstance(max_extension_s, (int, float)) and max_extension_s > 0):
        raise ValueError(
            f"max_extension_s must be a positive number of seconds, got {max_extension_s!r}"
        )

    def found(s, qq, how, reason, ext=0.0):
        at, before = crossing(s, qq, target), crossing(s, qq, target - band)
        return LossAtTarget(at, (at - before) / band, how, reason, ext)

    def unreached(reason, ext=0.0):
        return LossAtTarget(None, None, "unreached", f"unreached: {reason}", ext)

    if soc.max() >= target:
        return found(soc, q, "interpolated", f"interpolated where the SOC crossed {target:g}")
    if plant is None:
        raise ValueError(
            f"the charge stopped short (SOC {soc[-1]:.4f} < {target:g}): "
            "pass the plant to extend it"
        )
    current = float(trajectory.current[-1])
    if current < _MIN_EXTENSION_CURRENT_A:
        return unreached(f"stopped at SOC {soc[-1]:.4f} with the last current {current:.3g} A ~ 0")
    dt = float(trajectory.time[-1] - trajectory.time[-2])
    state, origin = _final_state(plant, trajectory, dt)
    s_ext, q_ext = [float(soc[-1])], [float(q[-1])]
    steps = int(np.ceil(max_extension_s / dt))
    try:
        for k in range(1, steps + 1):
            state, out = plant.step(state, current, dt)
            s_ext.append(out.soc)
            q_ext.append(out.q_loss_Ah)
            if out.soc >= target:
                return found(
                    np.concatenate([soc, s_ext[1:]]),
                    np.concatenate([q, q_ext[1:]]),
                    "extended",
                    f"extended from {origin} by {k * dt:g} s at {current:.3g} A "
                    f"(from SOC {soc[-1]:.4f})",
                    k * dt,
                )
    except PlantError as exc:
        return unreached(f"the extension failed ({exc})")
    return unreached(
        f"{max_extension_s:g} s at the last current {current:.3g} A carry "
        f"SOC {soc[-1]:.4f} only to {s_ext[-1]:.4f}",
        steps * dt,
    )


@dataclass(frozen=True, eq=False)
class ChargeResult(EstimateErrors):
    """One charge of the DFN plant by one strategy.

    Attributes
    ----------
    strategy : str
        A key of :data:`~agecharge_edu.charging.strategies.STRATEGIES` (or another name).
    gamma : float or None
        Forgetting factor of the closed loop's observer.
    problem : ChargingProblem or None
    trajectory : PlantTrajectory
        The DFN's time series.
    soc_est, voltage_est : ndarray or None
        The observer's SOC and voltage estimates.
    charge_time_s : float
    wall_time_s : float
    plan_times_s : ndarray
        Wall time of every plan.
    fallbacks : int
        Plans that failed and were replaced by the previous plan.
    first_plan : Plan or None
    info : dict
        Strategy-specific details.
    learned : object, optional
        What the charge learnt of the cell for the next charge (or None).
    """

    strategy: str
    gamma: float | None
    problem: ChargingProblem | None
    trajectory: PlantTrajectory
    soc_est: np.ndarray | None
    voltage_est: np.ndarray | None
    charge_time_s: float
    wall_time_s: float
    plan_times_s: np.ndarray = field(default_factory=lambda: np.array([]))
    fallbacks: int = 0
    first_plan: Plan | None = None
    info: dict = field(default_factory=dict)
    learned: object = None

    @property
    def q_loss_Ah(self) -> float:
        """The DFN's capacity loss: the true loss [A h]."""
        return float(self.trajectory.q_loss[-1])

    def loss_at_target(self, plant=None) -> LossAtTarget:
        """The DFN's loss at exactly ``problem.soc_final`` (:func:`loss_at_target`).

        Parameters
        ----------
        plant : DFN, optional
            The plant that was charged; needed if the charge stopped short.

        Returns
        -------
        LossAtTarget
        """
        if self.problem is None:
            raise ValueError("a charge without a problem has no target SOC")
        return loss_at_target(self.trajectory, float(self.problem.soc_final), plant)

    @property
    def final_soc(self) -> float:
        """The DFN's SOC at the end of the charge."""
        return float(self.trajectory.soc[-1])

    @property
    def shortfall(self) -> float:
        """How far the DFN's final SOC stays below ``problem.soc_final`` (0 if none)."""
        if self.problem is None:
            return 0.0
        return max(0.0, float(self.problem.soc_final) - self.final_soc)

    @property
    def status(self) -> Status:
        """Whether the charge delivered its target SOC, judged on the DFN.

        Returns
        -------
        Status
            ``"ok"`` within :data:`SOC_TOLERANCE`, else ``"short: ..."`` (why) or ``"over: ..."``.
        """
        if self.problem is None:
            return Status("ok")
        target, final = float(self.problem.soc_final), self.final_soc
        if abs(final - target) <= SOC_TOLERANCE:
            return Status("ok")
        if final > target:
            return Status("over", f"final SOC {final:.4f} > target {target:g}")
        reason = self._binding()
        if self.soc_est is not None:  # what the strategy believed it delivered
            reason += f"; its own SOC estimate ended at {float(self.soc_est[-1]):.4f}"
        return Status("short", f"final SOC {final:.4f} < target {target:g} ({reason})")

    def _binding(self) -> str:
        """What the trajectory shows was binding: the current cap, the bounds, or neither."""
        problem, traj = self.problem, self.trajectory
        found = []
        current = np.asarray(traj.current[1:])
        cap = problem.i_max_A
        if cap is not None and current.size:
            held = float(np.mean(current >= cap * (1.0 - _CAP_REL)))
            if held > 0.5:
                found.append(
                    f"charge time: the current cap i_max = {cap:.3g} A is held for "
                    f"{100 * held:.0f} % of the charge"
                )
        for name, (lo, hi) in problem.output_bounds.items():
            series = np.asarray(getattr(traj, name)[1:])
            unit = " V" if name in ("voltage", "eta2") else ""
            if hi is not None and series.size and series.max() >= hi - _BOUND_REACHED:
                found.append(f"{name} bound {hi:g}{unit} reached, max {series.max():.4g}{unit}")
            if lo is not None and series.size and series.min() <= lo + _BOUND_REACHED:
                found.append(f"{name} bound {lo:g}{unit} reached, min {series.min():.4g}{unit}")
        if not found:
            return (
                "the plan fell short: the DFN reached neither the current cap nor an output bound"
            )
        return "; ".join(found)

    @property
    def max_violation(self) -> dict:
        """Largest violation of each of the problem's output bounds by the DFN (0 if met)."""
        bounds = {} if self.problem is None else self.problem.output_bounds
        traj = self.trajectory
        return bound_violations({name: getattr(traj, name)[1:] for name in bounds}, bounds)

    # the names of EstimationResult, so that plot_estimates draws Figs. 5-6 in closed loop
    @property
    def time(self) -> np.ndarray:
        """Time [s] of each row of the trajectory."""
        return self.trajectory.time

    @property
    def soc_true(self) -> np.ndarray:
        """The DFN's SOC."""
        return self.trajectory.soc

    @property
    def voltage_true(self) -> np.ndarray:
        """The DFN's terminal voltage [V]."""
        return self.trajectory.voltage

    @property
    def label(self) -> str:
        """A short name for legends: its strategy's legend, or ``strategy`` itself."""
        entry = STRATEGIES.get(self.strategy)
        if entry is None:
            return self.strategy
        return entry.legend(self.gamma, self.info.get("observer"))

    @classmethod
    def from_series(
        cls,
        strategy: str,
        problem: ChargingProblem | None,
        series,
        gamma: float | None = None,
        observer: str | None = None,
        wall_time_s: float = 0.0,
    ) -> ChargeResult:
        """A finished charge read back from its stored series (e.g. the sweep's cache).

        Parameters
        ----------
        strategy : str
        problem : ChargingProblem or None
        series : mapping
            The trajectory's arrays by name (``temperature_K`` optional), optionally
            ``soc_est``, ``voltage_est`` and ``charge_time_s``.
        gamma : float, optional
        observer : str, optional
            The closed loop's observer design.
        wall_time_s : float
            The wall time of the original run.

        Returns
        -------
        ChargeResult
            Without a final state, plans or fallbacks.
        """
        names = [f.name for f in fields(PlantTrajectory) if f.name != "final_state"]
        missing = [n for n in names if n not in series and n not in _OPTIONAL_SERIES]
        if missing:
            raise ValueError(f"series lacks {missing} (stored by an older version?)")
        traj = PlantTrajectory(**{n: np.asarray(series[n]) for n in names if n in series})
        charge_time = series.get("charge_time_s")
        soc_est, voltage_est = series.get("soc_est"), series.get("voltage_est")
        return cls(
            strategy=strategy,
            gamma=gamma,
            problem=problem,
            trajectory=traj,
            soc_est=None if soc_est is None else np.asarray(soc_est),
            voltage_est=None if voltage_est is None else np.asarray(voltage_est),
            charge_time_s=float(traj.time[-1] if charge_time is None else charge_time),
            wall_time_s=float(wall_time_s),
            info={} if observer is None else {"observer": observer},
        )

    def series(self) -> dict:
        """The arrays :meth:`from_series` reads back."""
        traj = self.trajectory
        out = {
            f.name: np.asarray(getattr(traj, f.name))
            for f in fields(PlantTrajectory)
            if f.name != "final_state" and getattr(traj, f.name) is not None
        }
        if self.soc_est is not None:
            out["soc_est"] = np.asarray(self.soc_est)
            out["voltage_est"] = np.asarray(self.voltage_est)
        out["charge_time_s"] = np.float64(self.charge_time_s)
        return out

    def row(self, capacity_Ah: float) -> dict:
        """The charge's scalar results, the columns of a sweep row.

        Parameters
        ----------
        capacity_Ah : float
            The plant's capacity, for ``q_loss_pct``.

        Returns
        -------
        dict
            ``status``, ``q_loss_Ah``, ``q_loss_pct``, ``final_soc``, ``charge_time_min``,
            ``max_violation_<output>``, ``max_sn_surf``, ``fallbacks``, ``peak_current_A``,
            ``wall_time_s``, ``shortfall``.
        """
        traj = self.trajectory
        return dict(
            status=str(self.status),
            q_loss_Ah=self.q_loss_Ah,
            q_loss_pct=100.0 * self.q_loss_Ah / capacity_Ah,
            final_soc=self.final_soc,
            charge_time_min=self.charge_time_s / 60.0,
            **{f"max_violation_{k}": v for k, v in self.max_violation.items()},
            max_sn_surf=float(np.max(traj.sn_surf)),
            fallbacks=self.fallbacks,
            peak_current_A=float(np.max(traj.current)),
            wall_time_s=self.wall_time_s,
            shortfall=self.shortfall,
        )

    def summary(self, capacity_Ah: float) -> dict:
        """:meth:`row` with the charge's labels and plans, JSON-ready."""
        return dict(
            strategy=self.strategy,
            gamma=self.gamma,
            t_final_min=None if self.problem is None else self.problem.t_final_s / 60.0,
            **self.row(capacity_Ah),
            plans=int(self.plan_times_s.size),
            median_plan_s=float(np.median(self.plan_times_s)) if self.plan_times_s.size else None,
        )

    def to_json(self, path, capacity_Ah: float) -> None:
        """Write :meth:`summary` and the time series as JSON (atomically)."""
        traj = self.trajectory
        data = dict(
            summary=self.summary(capacity_Ah),
            time_s=traj.time.tolist(),
            current_A=traj.current.tolist(),
            voltage_V=traj.voltage.tolist(),
            soc=traj.soc.tolist(),
            soc_est=None if self.soc_est is None else self.soc_est.tolist(),
            q_loss_Ah=traj.q_loss.tolist(),
        )

        def write(tmp):
            with open(tmp, "w") as fh:
                json.dump(data, fh)

        atomic_write(path, write)
