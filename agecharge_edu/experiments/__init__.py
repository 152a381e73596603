"""The paper's charging experiments on the DFN plant (Fig. 2 and §4.4).

* :func:`closed_loop`: the DFN steps at 1 s, the EKF updates every second on the
  measured voltage, and the MPC re-plans every ``t_f / n`` from the estimate over
  the remaining intervals; its current is held until the next plan.
* :func:`offline_surrogate`: one plan at ``t = 0`` applied open loop (Khalik et al.
  2021).
* :func:`protocol_charge`: CC-CV or MSCC of the same duration, for comparison.

Each returns a frozen :class:`ChargeResult` whose capacity loss is the DFN's.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

from ..dfn import DFN, PlantTrajectory
from ..estimation import DEFAULT_OBSERVER, OBSERVER_DESIGNS, SurrogateEKF
from ..metrics import bound_violations, rmse
from ..mpc import ChargingProblem, Plan, ShrinkingHorizonMPC
from ..surrogate import Surrogate

__all__ = [
    "SOC_TOLERANCE",
    "ChargeResult",
    "charge_table",
    "closed_loop",
    "current_profiles",
    "offline_surrogate",
    "planner",
    "protocol_charge",
]

#: A charge counts as delivered (:attr:`ChargeResult.status` ``"ok"``) when the DFN's
#: final SOC is within this of ``problem.soc_final`` (either side).
SOC_TOLERANCE = 2e-3

#: How close the DFN must come to an output bound [V for voltage and eta2, else the
#: output's own unit] for the bound to be named as what stopped a short charge.
_BOUND_REACHED = 5e-3
#: A cap counts as held by the currents within this fraction of ``i_max_A``.
_CAP_REL = 1e-3


@dataclass(frozen=True, eq=False)
class ChargeResult:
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
    def soc_rmse(self) -> float:
        """RMSE of the SOC estimate (raises if the strategy has none)."""
        return rmse(self._estimate("soc_est"), self.trajectory.soc)

    @property
    def voltage_rmse(self) -> float:
        """RMSE of the voltage estimate [V]."""
        return rmse(self._estimate("voltage_est"), self.trajectory.voltage)

    def _estimate(self, name):
        value = getattr(self, name)
        if value is None:
            raise ValueError(f"the {self.strategy} strategy has no {name}")
        return value

    @property
    def label(self) -> str:
        """A short name for legends."""
        if self.strategy == "closed-loop":
            own = ", paper's filter" if self.info.get("observer") == "paper" else ""
            return f"closed loop, gamma = {self.gamma:g}{own}"
        return self.strategy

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
        path = os.fspath(path)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as fh:
                json.dump(data, fh)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise


#: Validations by the surrogate's content: the sweep's workers load the same surrogate
#: for every case, and validating it (a 100-min DFN charge) once per process is enough.
_VALIDATIONS: dict = {}


def _validation(surrogate: Surrogate):
    from ..validation import validate

    key = hashlib.sha256(
        b"".join(
            np.ascontiguousarray(v, dtype=float).tobytes()
            for v in (surrogate.arx.a, surrogate.arx.b, surrogate.h_grid, surrogate.capacity_Ah)
        )
        + surrogate.description.encode()
    ).hexdigest()
    if key not in _VALIDATIONS:
        _VALIDATIONS[key] = validate(surrogate, DFN())
    return _VALIDATIONS[key]


def planner(
    surrogate: Surrogate, problem: ChargingProblem, observer: str | None = None, **kwargs
) -> ShrinkingHorizonMPC:
    """The shrinking-horizon MPC of a surrogate strategy, with its constraint back-off.

    The surrogate errs, so a plan that only just keeps the surrogate's outputs inside
    the bounds takes the DFN's outside them: the offline plan at 60 min takes the
    DFN 12 mV over 4.2 V. A bounded output is therefore kept inside its bound by the
    surrogate's worst error on the validation profile
    (:meth:`agecharge_edu.validation.Validation.backoff`, Fig. 3, on the nominal
    ``DFN()``: 20 mV for the voltage), with two exceptions:

    * where the observer measures the error instead: with the ``"disturbance"``
      observer the voltage prediction is corrected by the estimated disturbance
      (offset-free MPC), so the voltage gets no back-off;
    * the plating bound on ``eta2``: its worst validation error (31 mV, the
      surrogate's ``eta2`` too high) arises at low SOC and high current, far from
      where the bound binds, and a back-off of that size leaves the closed loop at
      SOC 0.853 at 60 min (``python benchmarks/observers.py``), while without it the
      DFN's ``eta2`` comes within 1.3 mV of the bound at worst over the whole sweep
      (``pareto.csv`` reports it for every charge).

    The paper's planner has no back-off (``observer="paper"``), so its charges
    reproduce the paper's. The DFN's own worst violation is reported for every
    charge (:attr:`ChargeResult.max_violation`).

    Parameters
    ----------
    surrogate : Surrogate
    problem : ChargingProblem
    observer : str, optional
        The closed loop's observer design (:data:`agecharge_edu.estimation.OBSERVER_DESIGNS`);
        None for the open-loop (offline) plan.
    **kwargs
        Passed to :class:`agecharge_edu.mpc.ShrinkingHorizonMPC`.

    Returns
    -------
    ShrinkingHorizonMPC
    """
    if observer is not None and observer not in OBSERVER_DESIGNS:
        raise ValueError(f"observer must be one of {OBSERVER_DESIGNS} or None, got {observer!r}")
    if observer == "paper":
        backoff = {}
    else:
        exclude = ("eta2", "voltage") if observer == "disturbance" else ("eta2",)
        backoff = _validation(surrogate).backoff(problem.output_bounds, exclude)
    return ShrinkingHorizonMPC(surrogate, problem, backoff=backoff, **kwargs)


def closed_loop(
    plant: DFN,
    surrogate: Surrogate,
    problem: ChargingProblem,
    gamma: float = 1.0,
    soc0_guess: float | None = None,
    soc_std: float = 0.02,
    mpc: ShrinkingHorizonMPC | None = None,
    progress=None,
    voltage_noise_V: float = 0.0,
    current_bias_A: float = 0.0,
    seed: int = 0,
    observer: str = DEFAULT_OBSERVER,
    fade_s: float = 600.0,
) -> ChargeResult:
    """Charge the DFN with the shrinking-horizon MPC and the EKF in the loop (Fig. 2).

    Parameters
    ----------
    plant : DFN
    surrogate : Surrogate
    problem : ChargingProblem
    gamma : float
        Forgetting factor of the EKF.
    soc0_guess : float, optional
        The observer's initial SOC (default the true ``problem.soc0``).
    soc_std : float
        The observer's prior SOC standard deviation.
    mpc : ShrinkingHorizonMPC, optional
        Reuse a built planner (it must be for the same problem).
    progress : callable, optional
        Called with the number of intervals done (e.g. a tqdm ``update``).
    voltage_noise_V : float
        Standard deviation of white Gaussian noise on the voltage the EKF measures
        (the robustness study; 0 = a perfect sensor).
    current_bias_A : float
        Offset of the current sensor: the EKF is told ``I + current_bias_A`` while the
        plant receives ``I``.
    seed : int
        Seed of the voltage noise.
    observer : str
        The observer design (:class:`agecharge_edu.estimation.SurrogateEKF`):
        default the offset-free ``"disturbance"`` filter, which starts from the
        rest voltage and corrects the MPC's voltage prediction with its estimated
        disturbance; ``"paper"`` is the paper's filter, as in its Figs. 5-6.
    fade_s : float
        With the ``"disturbance"`` observer: how long the estimated voltage
        disturbance is trusted ahead [s]. The MPC's voltage prediction ``tau``
        seconds ahead is corrected by ``b + (d - b) exp(-tau / fade_s)``: the
        measured ``d`` now, fading into the offline plan's back-off ``b`` (the
        surrogate's worst validation error) for the far future, since the
        surrogate's error changes along a charge (validation: -20 to +6 mV).

    Returns
    -------
    ChargeResult

    Notes
    -----
    If a plan fails, the previous plan (or the constant-current guess) is applied
    and counted in ``fallbacks``; only a failure of the plant itself
    (:class:`agecharge_edu.dfn.PlantError`) leaves the loop. The default planner is
    :func:`planner` for ``observer``.
    """
    start = time.perf_counter()
    if not (isinstance(voltage_noise_V, (int, float)) and 0.0 <= voltage_noise_V < 0.1):
        raise ValueError(f"voltage_noise_V must lie in [0, 0.1) V, got {voltage_noise_V!r}")
    if not (isinstance(current_bias_A, (int, float)) and math.isfinite(current_bias_A)):
        raise ValueError(f"current_bias_A must be a finite current [A], got {current_bias_A!r}")
    if not (isinstance(fade_s, (int, float)) and fade_s > 0):
        raise ValueError(f"fade_s must be a positive number of seconds, got {fade_s!r}")
    if observer not in OBSERVER_DESIGNS:
        raise ValueError(f"observer must be one of {OBSERVER_DESIGNS}, got {observer!r}")
    rng = np.random.default_rng(seed)
    mpc = mpc if mpc is not None else planner(surrogate, problem, observer)
    if mpc.problem is not problem and mpc.problem != problem:
        raise ValueError("mpc was built for another problem")
    guess = problem.soc0 if soc0_guess is None else float(soc0_guess)
    ekf = SurrogateEKF(surrogate, observer, gamma=gamma, soc0=guess, soc_std=soc_std)
    state = plant.initial_state(problem.soc0)
    outputs = [plant.rest_outputs(state)]
    # the rest voltage, read once a second for a minute before the charge starts
    rest = np.full(60, outputs[0].voltage)
    ekf.start(rest + rng.normal(0.0, voltage_noise_V, rest.size) if voltage_noise_V > 0 else rest)
    soc_est = [ekf.soc]
    volt_est = [float(surrogate.h(ekf.soc)[0]) + ekf.voltage_offset]
    currents = mpc.initial_guess(ekf.soc)
    plan_times, fallbacks, first = [], 0, None
    fade = observer == "disturbance" and "voltage" in problem.output_bounds
    if fade:
        prior = _validation(surrogate).backoff({"voltage": problem.output_bounds["voltage"]})
        tau = np.arange(int(mpc.steps.sum())) * problem.dt
        decay = np.exp(-tau / fade_s)
    for i, steps in enumerate(mpc.steps):
        offset = None
        if fade:  # eq. (12) + d: the disturbance now, fading into the validation prior
            b = prior["voltage"]
            offset = {"voltage": b + (ekf.voltage_offset - b) * decay[: int(mpc.steps[i:].sum())]}
        try:
            plan = mpc.plan(ekf.state, i, warm=currents, output_offset=offset)
        except Exception:  # noqa: BLE001 - any planner failure falls back (and is counted)
            plan = None
        if plan is not None:
            plan_times.append(plan.solve_time_s)
            first = plan if first is None else first
        if plan is None or not plan.ok:
            fallbacks += 1  # keep the previous plan (already shifted: indices are absolute)
        else:
            currents = plan.currents
        current = float(currents[i])
        for _ in range(int(steps)):
            state, out = plant.step(state, current, problem.dt)
            measured = current + current_bias_A  # what the sensors report
            noise = rng.normal(0.0, voltage_noise_V) if voltage_noise_V > 0 else 0.0
            ekf.update(measured, out.voltage + noise)
            outputs.append(out)
            soc_est.append(ekf.soc)
            volt_est.append(ekf.voltage(measured))
        if progress is not None:
            progress(1)
    traj = PlantTrajectory.from_outputs(outputs, state)
    return ChargeResult(
        strategy="closed-loop",
        gamma=float(gamma),
        problem=problem,
        trajectory=traj,
        soc_est=np.array(soc_est),
        voltage_est=np.array(volt_est),
        charge_time_s=float(traj.time[-1]),
        wall_time_s=time.perf_counter() - start,
        plan_times_s=np.array(plan_times),
        fallbacks=fallbacks,
        first_plan=first,
        info=dict(observer=observer, backoff=dict(mpc.backoff)),
    )


def offline_surrogate(
    plant: DFN,
    surrogate: Surrogate,
    problem: ChargingProblem,
    mpc: ShrinkingHorizonMPC | None = None,
    soc0_guess: float | None = None,
) -> ChargeResult:
    """One plan at ``t = 0`` on the surrogate, applied open loop to the DFN.

    Parameters
    ----------
    plant, surrogate, problem, mpc
        As :func:`closed_loop`.
    soc0_guess : float, optional
        The SOC the plan starts from (default the true ``problem.soc0``): a wrong
        one is never corrected.

    Returns
    -------
    ChargeResult
        With the surrogate's open-loop SOC and voltage as the "estimates".
    """
    start = time.perf_counter()
    mpc = mpc if mpc is not None else planner(surrogate, problem)
    x0 = np.zeros(surrogate.model.nstates)
    x0[0] = problem.soc0 if soc0_guess is None else float(soc0_guess)
    plan = mpc.plan(x0, 0)
    profile = np.repeat(plan.currents, mpc.steps)
    traj = plant.simulate(profile, dt=problem.dt, soc0=problem.soc0)
    return ChargeResult(
        strategy="offline-surrogate",
        gamma=None,
        problem=problem,
        trajectory=traj,
        soc_est=plan.predicted.soc,
        voltage_est=plan.predicted.voltage,
        charge_time_s=float(traj.time[-1]),
        wall_time_s=time.perf_counter() - start,
        plan_times_s=np.array([plan.solve_time_s]),
        fallbacks=0 if plan.ok else 1,
        first_plan=plan,
    )


def protocol_charge(plant: DFN, problem: ChargingProblem, protocol: str = "cccv") -> ChargeResult:
    """A CC-CV or MSCC charge lasting ``problem.t_final_s`` (to ``soc_final``).

    Parameters
    ----------
    plant : DFN
    problem : ChargingProblem
        Its ``t_final_s``, ``soc0``, ``soc_final`` and ``i_max_A`` (the largest CC
        current searched) are used.
    protocol : {"cccv", "mscc"}

    Returns
    -------
    ChargeResult
        Its :attr:`~ChargeResult.status` says whether the DFN reached ``soc_final``.
    """
    from ..protocols import cccv_for_time, mscc_for_time

    if protocol not in ("cccv", "mscc"):
        raise ValueError(f"protocol must be 'cccv' or 'mscc', got {protocol!r}")
    start = time.perf_counter()
    helper = cccv_for_time if protocol == "cccv" else mscc_for_time
    kwargs = {} if problem.i_max_A is None else {"i_max_A": problem.i_max_A}
    charge = helper(
        plant, problem.t_final_s, soc0=problem.soc0, soc_target=problem.soc_final, **kwargs
    )
    traj = charge.trajectory
    return ChargeResult(
        strategy=protocol,
        gamma=None,
        problem=problem,
        trajectory=traj,
        soc_est=None,
        voltage_est=None,
        charge_time_s=float(charge.charge_time_s),
        wall_time_s=time.perf_counter() - start,
    )


def charge_table(results, capacity_Ah: float):
    """One row per charge: DFN ``Q_l``, final SOC, its status and the largest bound
    violations.

    Parameters
    ----------
    results : sequence of ChargeResult
    capacity_Ah : float
        For ``Q_l`` in % of capacity.

    Returns
    -------
    pandas.DataFrame
        Columns ``strategy``, ``t_final_min``, ``i_max_A``, ``Q_l [mAh]``,
        ``Q_l [%]``, ``final SOC``, ``status`` (:attr:`ChargeResult.status`: ``ok``
        or why the target SOC was missed), one ``max <output> violation`` per
        bounded output, and ``wall [s]``.
    """
    import pandas as pd

    rows = []
    for res in results:
        row = {
            "strategy": res.label,
            "t_final_min": res.charge_time_s / 60.0,
            "i_max_A": None if res.problem is None else res.problem.i_max_A,
            "Q_l [mAh]": 1e3 * res.q_loss_Ah,
            "Q_l [%]": 100.0 * res.q_loss_Ah / capacity_Ah,
            "final SOC": res.final_soc,
            "status": res.status,
        }
        for name, value in res.max_violation.items():
            row[f"max {name} violation"] = value
        row["wall [s]"] = res.wall_time_s
        rows.append(row)
    return pd.DataFrame(rows)


def current_profiles(
    plant: DFN,
    surrogate: Surrogate,
    t_final_s: float = 67 * 60.0,
    i_max_A: float | None = None,
    gammas=(0.995, 0.999, 1.0),
    n_intervals: int = 100,
) -> list:
    """The charges of Figs. 7 and 8: the offline surrogate plan and the closed loops.

    Parameters
    ----------
    plant, surrogate
    t_final_s : float
        Charge time [s] (the paper's 67 min).
    i_max_A : float, optional
        Current cap (Fig. 8 uses 1C); default none (Fig. 7).
    gammas : sequence of float
        Forgetting factors of the closed loops.
    n_intervals : int

    Returns
    -------
    list of ChargeResult
        The offline surrogate charge first, then one closed loop per ``gamma``, each
        with its own planner (as in the sweep, so the numbers agree).
    """
    problem = ChargingProblem(t_final_s, n_intervals=n_intervals, i_max_A=i_max_A)
    # a fresh planner per charge: the solver's cached state must not couple the charges
    # (with gamma = 0.995 the loop is sensitive to the last bits of a solve)
    results = [offline_surrogate(plant, surrogate, problem)]
    results += [closed_loop(plant, surrogate, problem, gamma=g) for g in gammas]
    return results
