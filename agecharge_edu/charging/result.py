"""The one result of a charge: :class:`ChargeResult`, judged on the DFN's own trajectory.

Every strategy (:mod:`agecharge_edu.charging.strategies`) returns one, and a charge read back
from the sweep's cache is one too (:meth:`ChargeResult.from_series`). Its capacity
loss, final SOC, bound violations and whether it delivered the target SOC
(:attr:`ChargeResult.status`, within :data:`SOC_TOLERANCE`) are read off the plant's
trajectory, never off an estimate.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.metrics import EstimateErrors, bound_violations
from agecharge_edu.plant.trajectory import PlantTrajectory
from agecharge_edu.storage import atomic_write

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from agecharge_edu.charging.mpc import Plan

__all__ = ["SOC_TOLERANCE", "ChargeResult"]

#: A charge counts as delivered (:attr:`ChargeResult.status` ``"ok"``) when the DFN's
#: final SOC is within this of ``problem.soc_final`` (either side).
SOC_TOLERANCE = 2e-3

#: How close the DFN must come to an output bound [V for voltage and eta2, else the
#: output's own unit] for the bound to be named as what stopped a short charge.
_BOUND_REACHED = 5e-3
#: A cap counts as held by the currents within this fraction of ``i_max_A``.
_CAP_REL = 1e-3

#: Trajectory arrays a stored series may lack: a series stored before the plant reported
#: its temperature reads back with ``temperature_K=None`` (not recorded).
_OPTIONAL_SERIES = frozenset({"temperature_K"})


@dataclass(frozen=True, eq=False)
class ChargeResult(EstimateErrors):
    """One charge of the DFN plant by one strategy.

    Attributes
    ----------
    strategy : str
        ``"closed-loop"``, ``"offline-surrogate"``, ``"cccv"`` or ``"mscc"``.
    gamma : float or None
        Forgetting factor of the closed loop's observer.
    problem : ChargingProblem or None
    trajectory : PlantTrajectory
        The DFN's time series (current, voltage, SOC, virtual outputs, ``q_loss``).
    soc_est, voltage_est : ndarray or None
        The observer's SOC and voltage estimates along the trajectory.
    charge_time_s : float
    wall_time_s : float
    plan_times_s : ndarray
        Wall time of every plan.
    fallbacks : int
        Plans that failed and were replaced by the previous plan.
    first_plan : Plan or None
    info : dict
        Strategy-specific details (e.g. the offline DFN optimiser's status).

    The DFN's capacity loss (:attr:`q_loss_Ah`), :attr:`final_soc`, the bound
    violations (:attr:`max_violation`) and whether the target SOC was delivered
    (:attr:`status`, :attr:`shortfall`) are read off the trajectory.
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

    @property
    def q_loss_Ah(self) -> float:
        """The DFN's capacity loss: the true loss [A h]."""
        return float(self.trajectory.q_loss[-1])

    @property
    def final_soc(self) -> float:
        """The DFN's SOC at the end of the charge."""
        return float(self.trajectory.soc[-1])

    @property
    def shortfall(self) -> float:
        """How far the DFN's final SOC stays below ``problem.soc_final`` (0 if it
        reaches it, or if there is no problem)."""
        if self.problem is None:
            return 0.0
        return max(0.0, float(self.problem.soc_final) - self.final_soc)

    @property
    def status(self) -> str:
        """Whether the charge delivered its target SOC, judged on the DFN.

        Returns
        -------
        str
            ``"ok"`` when the final SOC is within :data:`SOC_TOLERANCE` of
            ``problem.soc_final`` (or there is no problem, hence no target);
            ``"short: final SOC 0.5668 < target 0.9 (<reason>)"`` below it, the
            reason naming what the trajectory shows was binding (the current cap,
            an output bound, or neither: ``"the plan fell short ..."``);
            ``"over: final SOC 0.9150 > target 0.9"`` above it.
        """
        if self.problem is None:
            return "ok"
        target, final = float(self.problem.soc_final), self.final_soc
        if abs(final - target) <= SOC_TOLERANCE:
            return "ok"
        if final > target:
            return f"over: final SOC {final:.4f} > target {target:g}"
        reason = self._binding()
        if self.soc_est is not None:  # what the strategy believed it delivered
            reason += f"; its own SOC estimate ended at {float(self.soc_est[-1]):.4f}"
        return f"short: final SOC {final:.4f} < target {target:g} ({reason})"

    def _binding(self) -> str:
        """What the DFN trajectory shows was binding: the current cap held for most of
        the charge, the output bounds the DFN came within ``_BOUND_REACHED`` of, or
        neither (then it says so)."""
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
        """A short name for legends: the strategy, or for the closed loop its forgetting
        factor (and ``"paper's filter"`` for the paper's observer)."""
        if self.strategy == "closed-loop":
            own = ", paper's filter" if self.info.get("observer") == "paper" else ""
            return f"closed loop, gamma = {self.gamma:g}{own}"
        return self.strategy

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
            A key of :data:`agecharge_edu.charging.strategies.STRATEGIES`.
        problem : ChargingProblem or None
        series : mapping
            The :class:`~agecharge_edu.plant.trajectory.PlantTrajectory` arrays by name
            (``time``, ``current``, ``voltage``, ...; ``temperature_K`` optional: None
            when the series lacks it), optionally ``soc_est``, ``voltage_est`` and the
            scalar ``charge_time_s``.
        gamma : float, optional
        observer : str, optional
            The closed loop's observer design.
        wall_time_s : float
            The wall time of the original run.

        Returns
        -------
        ChargeResult
            Without a final state (the series only), plans or fallbacks.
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
        """The arrays :meth:`from_series` reads back: the trajectory's, the estimates
        (if any) and ``charge_time_s``."""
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

    def summary(self, capacity_Ah: float) -> dict:
        """The scalar results, JSON-ready (minutes at this edge), with :attr:`status`
        and :attr:`shortfall`."""
        return dict(
            strategy=self.strategy,
            gamma=self.gamma,
            t_final_min=None if self.problem is None else self.problem.t_final_s / 60.0,
            charge_time_min=self.charge_time_s / 60.0,
            q_loss_Ah=self.q_loss_Ah,
            q_loss_pct=100.0 * self.q_loss_Ah / capacity_Ah,
            final_soc=self.final_soc,
            status=self.status,
            shortfall=self.shortfall,
            max_violation=self.max_violation,
            wall_time_s=self.wall_time_s,
            plans=int(self.plan_times_s.size),
            median_plan_s=float(np.median(self.plan_times_s)) if self.plan_times_s.size else None,
            fallbacks=self.fallbacks,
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
