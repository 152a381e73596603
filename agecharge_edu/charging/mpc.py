"""Shrinking-horizon MPC for ageing-aware charging, as a sequential convex program (§3.1).

Eqs. (13)-(16) on the surrogate: ``n`` piecewise-constant currents that minimise the
side-reaction loss ``sum_k alpha1 exp(alpha2 eta2_k)`` (13) subject to the dynamics (12),
current bounds (14), output bounds (15) and the final SOC (16). The surrogate is lifted
to the intervals (:class:`~agecharge_edu.charging.prediction.IntervalModel`) and the loss
and bounds are taken at ``samples_per_interval`` midpoints of every interval. Each SCP
iteration linearises the interval model around the previous currents, keeps the
exponential exact (or its quadratic model), bounds the SOC move by a trust region, and
solves the convex, DPP subproblem with Clarabel; bounds and the final SOC are soft
(exact l1 penalty) and a step is accepted only if the true merit does not rise.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from agecharge_edu.charging.condensed import CondensedSubproblem, SubproblemData
from agecharge_edu.charging.cvxpy_subproblem import CvxpySubproblem
from agecharge_edu.charging.heat_bound import TemperatureRows
from agecharge_edu.charging.margins import Margins, offsets_at
from agecharge_edu.charging.prediction import IntervalModel
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.metrics import bound_violations
from agecharge_edu.surrogate.model import LOSSES, Surrogate

__all__ = [
    "BACKENDS",
    "SubproblemData",
    "CLARABEL_OPTIONS",
    "LOSS_MODELS",
    "MPCSettings",
    "Plan",
    "ShrinkingHorizonMPC",
]

#: How the SCP subproblem is solved: the condensed Newton-SQP with DAQP
#: (:mod:`agecharge_edu.charging.condensed`), or the cvxpy problem (the reference).
BACKENDS = ("daqp", "cvxpy")

#: The subproblem's models of the loss (eq. 13): exact, or its quadratic model (a QP).
LOSS_MODELS = ("exp", "quadratic")

#: Clarabel's settings for the SCP subproblems (looser gaps than its 1e-8 defaults).
CLARABEL_OPTIONS = {
    "static_regularization_constant": 1e-8,
    "tol_gap_rel": 1e-5,
    "tol_gap_abs": 1e-6,
    "tol_feas": 1e-7,
    "tol_ktratio": 1e-5,
}


def _backed_off(bounds: dict, margins: Margins | None) -> dict:
    """The output bounds ``{name: (lower, upper)}`` moved inwards by ``margins.backoff``.

    Parameters
    ----------
    bounds : dict
        The problem's ``output_bounds``.
    margins : Margins or None

    Returns
    -------
    dict
    """
    backoff = {} if margins is None else dict(margins.backoff)
    for name, margin in backoff.items():
        if name not in bounds:
            raise ValueError(
                f"backoff: {name!r} has no bound in the problem; use one of {tuple(bounds)}"
            )
        most = 20.0 if name == "temperature_K" else 1.0  # kelvin, or volts and fractions
        if not (isinstance(margin, (int, float)) and 0.0 <= margin < most):
            raise ValueError(f"backoff[{name!r}] must lie in [0, {most:g}), got {margin!r}")
    return {
        name: (
            None if lo is None else lo + backoff.get(name, 0.0),
            None if hi is None else hi - backoff.get(name, 0.0),
        )
        for name, (lo, hi) in bounds.items()
    }


@dataclass(frozen=True, eq=False)
class Plan:
    """One MPC solution, from interval ``k`` to the end.

    Attributes
    ----------
    k : int
        First interval the plan decides.
    currents : ndarray, (n,)
        Planned current per interval [A]; zero before ``k``.
    steps : ndarray of int, (n,)
        Steps of ``dt`` per interval.
    q_loss_Ah : float
        Predicted loss over the remaining intervals (1-s prediction).
    cost : float
        The sampled objective of the accepted currents [A h].
    violation : dict
        Largest predicted bound violation per bounded output (and ``soc_final``).
    iterations : int
    status : str
        cvxpy's status of the last subproblem.
    solve_time_s : float
        Wall time of the whole plan.
    history : tuple of dict
        Per SCP iteration (0: the guess): trust, move, merit, accepted, status, compile_s.
    bounds : dict
        The output bounds imposed: the problem's, tightened by the margins' back-off.
    outputs_1s : dict
        The 1-s prediction of ``eta2`` and of the bounded outputs, ``{name: (N+1,)}``:
        :attr:`predicted`'s columns, computed with the plan (the same numbers on one
        BLAS thread, as the package's charges run).
    predicted_by : PlantTrajectory or callable
        :attr:`predicted`, or the call that computes it when first read.
    """

    k: int
    currents: np.ndarray
    steps: np.ndarray
    q_loss_Ah: float
    cost: float
    violation: dict
    iterations: int
    status: str
    solve_time_s: float
    history: tuple = ()
    bounds: dict = field(default_factory=dict)
    outputs_1s: dict = field(default_factory=dict)
    predicted_by: object = None

    @property
    def predicted(self):
        """The surrogate's 1-s prediction from the plan's initial state (a PlantTrajectory).

        Computed when first read (a closed loop reads only :attr:`outputs_1s`), then kept.
        """
        if callable(self.predicted_by):
            object.__setattr__(self, "predicted_by", self.predicted_by())
        return self.predicted_by

    def __getstate__(self):
        """Pickled with its prediction computed (not the planner that computes it)."""
        return {**self.__dict__, "predicted_by": self.predicted}

    @property
    def ok(self) -> bool:
        """True when the last subproblem was solved."""
        return self.status in ("optimal", "optimal_inaccurate")


#: The entries of each iteration in :attr:`Plan.history`, in the order ``_Iterate.log`` takes.
_HISTORY_KEYS = ("iteration", "trust", "move", "merit", "accepted", "status", "compile_s")


class _Iterate:
    """The SCP's state within one plan: the best currents so far and the record."""

    def __init__(self, best, loss, merit, best_z, trust):
        self.best, self.loss, self.merit, self.best_z = best, loss, merit, best_z
        self.trust = trust
        self.status, self.iterations, self.solved_once = "not solved", 0, False
        self.history = []

    def log(self, *entry):
        """Record one iteration in :attr:`Plan.history`."""
        self.history.append(dict(zip(_HISTORY_KEYS, entry, strict=True)))


@dataclass(frozen=True)
class MPCSettings:
    """The settings of :class:`ShrinkingHorizonMPC` (its SCP and its solver).

    Attributes
    ----------
    max_iterations : int
        SCP iterations per plan (>= 1).
    tol_soc : float
        Stop when an accepted step moves the SOC trajectory by less than this.
    tol_merit : float
        Stop when an accepted step lowers the merit by less than this, relative.
    trust_soc : float
        Initial trust-region radius on the SOC trajectory.
    penalty : float
        Exact-penalty weight per sample and per 0.01 of violation (0.001 for the final SOC).
    backend : {"daqp", "cvxpy"}
        The subproblem's solver: condensed Newton-SQP with DAQP, or the cvxpy problem
        (the reference, solved by ``solver``).
    solver : str
        cvxpy solver name of the ``"cvxpy"`` backend (default Clarabel).
    solver_options : dict, optional
        Passed to the cvxpy solver (default for Clarabel: :data:`CLARABEL_OPTIONS`).
    real_time : bool
        Real-time iteration (Diehl, Bock & Schloeder 2005): one SCP step a plan after ``k = 0``.
    loss_model : {"exp", "quadratic"}
        The subproblem's loss: exact (exponential cones) or its quadratic model (a QP).
    loss : str
        Which loss the plan minimises (:data:`agecharge_edu.surrogate.model.LOSSES`).
    """

    max_iterations: int = 8
    tol_soc: float = 1e-3
    tol_merit: float = 1e-4
    trust_soc: float = 0.05
    penalty: float = 100.0
    backend: str = "daqp"
    solver: str = "CLARABEL"
    solver_options: dict | None = None
    real_time: bool = False
    loss_model: str = "exp"
    loss: str = "paper"

    def __post_init__(self):
        if not (isinstance(self.max_iterations, (int, np.integer)) and self.max_iterations >= 1):
            raise ValueError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        for name in ("tol_soc", "tol_merit", "trust_soc", "penalty"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if not isinstance(self.real_time, (bool, np.bool_)):
            raise ValueError(f"real_time must be True or False, got {self.real_time!r}")
        if self.loss_model not in LOSS_MODELS:
            raise ValueError(f"loss_model must be one of {LOSS_MODELS}, got {self.loss_model!r}")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if self.loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}, got {self.loss!r}")
        if not (self.solver_options is None or isinstance(self.solver_options, dict)):
            raise ValueError(f"solver_options must be a dict or None, got {self.solver_options!r}")
        if self.solver_options is not None and self.backend != "cvxpy":
            raise ValueError(
                f"solver_options are the cvxpy solver's: give them with backend='cvxpy', "
                f"not {self.backend!r}"
            )

    @classmethod
    def of(cls, options=None, base=None, argument: str = "planner_options") -> MPCSettings:
        """``base`` (default the defaults) with ``options`` (a dict of field names) changed.

        Raises
        ------
        ValueError
            ``options`` (named ``argument``) is not a dict, or names no setting.
        """
        base = cls() if base is None else base
        if options is None or (isinstance(options, dict) and not options):
            return base
        if not isinstance(options, dict):
            raise ValueError(f"{argument} must be a dict, got {options!r}")
        settable = [f.name for f in fields(cls)]
        unknown = sorted(set(options) - set(settable))
        if unknown:
            raise ValueError(
                f"{argument}: {unknown} is not a planner setting; use {sorted(settable)}"
            )
        return replace(base, **options)

    @property
    def solver_kwargs(self) -> dict:
        """What the solve passes to the solver (Clarabel's default: :data:`CLARABEL_OPTIONS`)."""
        if self.solver_options is None and self.solver == "CLARABEL":
            return dict(CLARABEL_OPTIONS)
        return dict(self.solver_options or {})


class ShrinkingHorizonMPC(CvxpySubproblem):
    """The shrinking-horizon planner of eqs. (13)-(16) on a surrogate.

    Parameters
    ----------
    surrogate : Surrogate
    problem : ChargingProblem
    settings : MPCSettings, optional
    heat_model : HeatModel, optional
        The surrogate's heat model (:class:`~agecharge_edu.surrogate.heat_model.HeatModel`),
        which predicts the temperature a bound on ``temperature_K`` holds
        (:mod:`agecharge_edu.charging.heat_bound`); required for such a bound.
    **options
        Fields of :class:`MPCSettings` to change, e.g. ``real_time=True``.

    Attributes
    ----------
    settings : MPCSettings
    subproblem : cvxpy.Problem
        The convex SCP subproblem, built once (DPP); a plan only sets its parameters.
    steps : ndarray of int
        Steps of ``dt`` per interval.
    model : agecharge_edu.charging.prediction.IntervalModel
        The surrogate lifted to the intervals.
    """

    def __init__(
        self,
        surrogate: Surrogate,
        problem: ChargingProblem,
        settings: MPCSettings | None = None,
        heat_model=None,
        **options,
    ):
        if not isinstance(surrogate, Surrogate):
            raise ValueError("surrogate must be an agecharge_edu.surrogate.model.Surrogate")
        if not isinstance(problem, ChargingProblem):
            raise ValueError("problem must be a ChargingProblem")
        if settings is not None and not isinstance(settings, MPCSettings):
            raise ValueError(f"settings must be an MPCSettings, got {settings!r}")
        if abs(problem.dt - surrogate.dt) > 1e-12:
            raise ValueError(
                f"problem.dt ({problem.dt}) must equal the surrogate's dt ({surrogate.dt})"
            )
        problem.check(surrogate.capacity_Ah)
        if "temperature_K" in problem.output_bounds and heat_model is None:
            raise ValueError(
                "heat_model: a bound on temperature_K needs the surrogate's heat model "
                "(agecharge_edu.surrogate.heat_model.HeatModel) to predict the temperature"
            )
        self.settings = settings = MPCSettings.of(options, settings, "options")
        self.surrogate, self.problem, self.heat_model = surrogate, problem, heat_model
        self._heat_start = None  # (T, E) now: the plan's temperature and heat store
        self.solver_options = settings.solver_kwargs
        self._margins(None, 0)  # no margins until a plan sets them
        self._build()

    def _margins(self, margins, k: int):
        """Take a plan's margins: the bounds it imposes and its prediction offsets."""
        self._bounds = _backed_off(self.problem.output_bounds, margins)
        if margins is None or not margins.offset:
            self._offset, self._offset_1s = {}, {}
        else:
            self._offset, self._offset_1s = offsets_at(
                margins.offset, k, self.steps, self._s_int, self._s_off
            )

    def _build(self):
        sur, pb = self.surrogate, self.problem
        used = ["eta2"] + [k for k in self._bounds if k not in ("eta2", "temperature_K")]
        heated = "temperature_K" in self._bounds
        if heated and "voltage" not in used:  # the heat model reads the voltage
            used.append("voltage")
        live_only = self.settings.backend != "cvxpy"  # the condensed one reads the live samples
        model = self.model = IntervalModel(sur, pb, used, live_only=live_only)
        self._temp = TemperatureRows(self.heat_model, model) if heated else None
        self.steps = model.steps
        self._s_int, self._s_off = model.sample_interval, model.sample_offset
        self._s_w = model.sample_weight_s
        self._rows = {k: model.output_states(k) for k in used}
        self._used = used
        self._take_loss()
        if self.settings.backend == "cvxpy":
            self._build_cvxpy()
        else:
            self._fast = CondensedSubproblem(self)

    def _take_loss(self):
        """The surrogate's loss model (eq. 13), its scale and the samples' log weights."""
        sur, pb = self.surrogate, self.problem
        lm = self._loss = sur.loss_model(self.settings.loss)
        self._scale = sur.alpha1 * np.exp(sur.alpha2 * -0.35) * self.steps.sum()  # typical [C]
        self._log_w = np.log(lm.alpha1 * self._s_w / pb.dt / self._scale) + lm.c0
        self._cb = sur.capacity_Ah * 3600.0

    def retarget(self, surrogate: Surrogate) -> None:
        """Plan on ``surrogate`` from the next plan on: the cell's model at another temperature.

        A closed loop that follows the measured temperature calls it between plans with
        the blend of a :class:`~agecharge_edu.surrogate.thermal.ThermalSurrogate` at that
        temperature. The problem, the intervals and the subproblem (the cvxpy problem
        and its parameters, or the condensed one) stay; the interval model's arrays, the
        loss model's constants (eq. 13) and the capacity are ``surrogate``'s. The result
        is the plan a planner built on ``surrogate`` would make.

        Parameters
        ----------
        surrogate : Surrogate
            Sharing this one's state basis, SOC schedule, input scales and ``dt``.
        """
        self.model.retarget(surrogate)  # (checks that it can)
        self.problem.check(surrogate.capacity_Ah)
        self.surrogate = surrogate
        self._take_loss()
        if self.settings.backend != "cvxpy":
            self._fast.retarget(self)

    def _exponent(self, prediction, currents):
        """The loss exponent ``alpha2 eta2 (+ c_I I + c_s s)`` at the samples, without ``c0``."""
        eta2 = prediction.outputs["eta2"] + self._offset.get("eta2", 0.0)
        return self._loss.exponent(eta2, currents[self._s_int], prediction.soc) - self._loss.c0

    def _soc_samples(self, s_start, currents):
        """SOC at interval starts (n+1) and at samples, from Coulomb counting."""
        charge = np.concatenate([[0.0], np.cumsum(currents * self.steps * self.problem.dt)])
        s_int = s_start + charge / self._cb
        s_samp = (
            s_int[self._s_int] + self._s_off * self.problem.dt * currents[self._s_int] / self._cb
        )
        return s_int, s_samp

    def initial_guess(self, soc: float, k: int = 0) -> np.ndarray:
        """A constant current from interval ``k`` that just reaches ``soc_final``."""
        remaining = self.steps[k:].sum() * self.problem.dt
        current = max(0.0, (self.problem.soc_final - soc) * self._cb / remaining)
        if self.problem.i_max_A is not None:
            current = min(current, self.problem.i_max_A)
        out = np.zeros(self.problem.n_intervals)
        out[k:] = max(current, self.problem.i_min_A)
        return out

    def _current_box(self, currents, live, trust):
        """Eq. (14) and a trust region of ``trust / trust_soc`` C on each interval's current."""
        pb = self.problem
        # without i_max the solver still needs a finite box: 4C, far above any optimum
        hi = 4.0 * self.surrogate.capacity_Ah if pb.i_max_A is None else pb.i_max_A
        step = trust / self.settings.trust_soc * self.surrogate.capacity_Ah
        lo = np.where(live > 0, np.maximum(pb.i_min_A, currents - step), 0.0)
        hi = np.where(live > 0, np.minimum(hi, currents + step), 0.0)
        return lo, hi

    def solve_subproblem(self, data: SubproblemData) -> tuple:
        """Solve one SCP subproblem with this planner's backend.

        Parameters
        ----------
        data : SubproblemData
            The subproblem, as an SCP iteration of :meth:`plan` poses it.

        Returns
        -------
        currents : ndarray or None
            The subproblem's currents [A] (None when it was not solved).
        status : str
            ``"optimal"``, ``"optimal_inaccurate"`` or a failure (cvxpy's names).
        compile_s : float
            cvxpy's compile time of this solve (0 for the ``"daqp"`` backend).
        """
        if self.settings.backend != "cvxpy":
            currents, status = self._fast.solve(data)
            return currents, status, 0.0
        self._set_parameters(data)
        status, compile_s = self._solve()
        value = self._I.value
        return (None if value is None else np.asarray(value, dtype=float)), status, compile_s

    def _evaluate(self, x0, k, currents):
        """The true (nonlinear interval model) sampled objective and merit of ``currents``."""
        prediction = self.model.predict(x0, k, currents)
        live = (self._s_int >= k).astype(float)
        zbar = self._exponent(prediction, currents)
        loss = float(np.sum(live * np.exp(zbar + self._log_w)))
        viol = 0.0
        for name, (lo, hi) in self._bounds.items():
            if name == "temperature_K":  # (below: the heat model's)
                continue
            y = prediction.outputs[name] + self._offset.get(name, 0.0)
            if hi is not None:
                viol += float(np.sum(live * np.maximum(y - hi, 0.0))) / 0.01
            if lo is not None:
                viol += float(np.sum(live * np.maximum(lo - y, 0.0))) / 0.01
        hi = self._bounds.get("temperature_K", (None, None))[1]
        if hi is not None:
            viol += self._temp.violation(prediction, currents, k, self._heat_start, hi) / 0.01
        viol += max(0.0, self.problem.soc_final - prediction.states[0, -1]) / 0.001
        self._z_last = zbar  # the iterate's loss exponents, for the quadratic model
        return loss, loss + self.settings.penalty * viol

    def plan(
        self,
        x0,
        k: int = 0,
        warm: np.ndarray | None = None,
        margins: Margins | None = None,
        heat: tuple | None = None,
    ) -> Plan:
        """Plan the currents of intervals ``k..n-1`` from the surrogate state ``x0``.

        Parameters
        ----------
        x0 : array_like
            Surrogate state ``[s; x_bar]`` at the start of interval ``k``.
        k : int
            First interval to decide.
        warm : ndarray, optional
            Currents to start the SCP from; default a constant current to ``soc_final``.
        margins : Margins, optional
            Back-off of the bounds and offsets added to the prediction; default none.
        heat : tuple, optional
            ``(T, E)``: the cell's temperature now [K] and the heat model's store [J]
            (``HeatModel.storage`` of the currents so far); required with a bound on
            ``temperature_K``, default ``(ambient, 0)``.

        Returns
        -------
        Plan
        """
        start = time.perf_counter()
        n = self.problem.n_intervals
        if not (isinstance(k, (int, np.integer)) and 0 <= k < n):
            raise ValueError(f"k must be an interval index in [0, {n - 1}], got {k!r}")
        x0 = np.asarray(x0, dtype=float)
        nx = self.surrogate.nstates
        if x0.shape != (nx,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {nx} finite numbers, got shape {x0.shape}")
        self._margins(margins, k)
        if self._temp is not None:
            heat = (self.heat_model.ambient_K, 0.0) if heat is None else heat
            T_now, E_now = (float(v) for v in heat)
            if not (math.isfinite(T_now) and T_now > 0 and math.isfinite(E_now) and E_now >= 0):
                raise ValueError(f"heat must be (T [K] > 0, E [J] >= 0), got {heat!r}")
            self._heat_start = (T_now, E_now)
        live = (np.arange(n) >= k).astype(float)
        guess = self.initial_guess(x0[0], k) if warm is None else np.asarray(warm, float).copy()
        guess[:k] = 0.0
        self.model.linearise(x0, k, guess)  # the first SCP iteration's, whose prediction
        loss, merit = self._evaluate(x0, k, guess)  # evaluates the guess
        it = _Iterate(guess, loss, merit, self._z_last, self.settings.trust_soc)
        it.log(0, self.settings.trust_soc, 0.0, it.merit, True, "guess", 0.0)
        one_step = self.settings.real_time and k > 0  # the real-time iteration
        for iteration in range(1, 2 if one_step else self.settings.max_iterations + 1):
            it.iterations = iteration
            if self._step(x0, k, live, it, one_step):
                break
        if it.solved_once and it.status not in ("optimal", "optimal_inaccurate"):
            it.status = "optimal_inaccurate"  # the last accepted iterate came from a solve
        soc, outputs, q_loss = self._predict_outputs(x0, k, it.best)
        return Plan(
            k=int(k),
            currents=it.best,
            steps=self.steps.copy(),
            q_loss_Ah=float(q_loss[-1]),
            cost=it.loss * self._scale / 3600.0,
            violation=self._violations(soc, outputs),
            iterations=it.iterations,
            status=it.status,
            solve_time_s=time.perf_counter() - start,
            history=tuple(it.history),
            bounds=dict(self._bounds),
            outputs_1s=outputs,
            predicted_by=functools.partial(self._predict, x0.copy(), k, it.best),
        )

    def _step(self, x0, k, live, it: _Iterate, one_step: bool) -> bool:
        """One SCP iteration from ``it`` (changed in place); True when the SCP stops."""
        n, tol = self.problem.n_intervals, self.settings.tol_soc
        s_int, _ = self._soc_samples(x0[0], it.best)
        data = SubproblemData(
            lin=self.model.linearise(x0, k, it.best),
            x0=x0[self.model.states],
            k=int(k),
            bounds=self._bounds,
            offset=self._offset,
            currents=it.best,
            sbar=live * s_int[:n],
            trust=it.trust,
            box=self._current_box(it.best, live, it.trust),
            zbar=it.best_z,
            temperature=None
            if self._temp is None
            else self._temp.linearise(
                self.model.linearise(x0, k, it.best), x0[self.model.states], k, it.best,
                self._heat_start,
            ),
        )  # fmt: skip
        new, it.status, compile_s = self.solve_subproblem(data)
        if it.status not in ("optimal", "optimal_inaccurate"):
            it.log(it.iterations, it.trust, 0.0, it.merit, False, it.status, compile_s)
            if one_step or it.trust <= 10 * tol:
                return True
            it.trust *= 0.5  # a smaller step is an easier subproblem
            return False
        it.solved_once = True
        new[:k] = 0.0
        new_loss, new_merit = self._evaluate(x0, k, new)
        s_new, _ = self._soc_samples(x0[0], new)
        move = float(np.max(np.abs(s_new - s_int)))
        accepted = new_merit <= it.merit * (1 + 1e-9)
        it.log(it.iterations, it.trust, move, new_merit, bool(accepted), it.status, compile_s)
        if accepted:  # the true merit did not rise
            gain = it.merit - new_merit
            it.best, it.loss, it.merit, it.best_z = new, new_loss, new_merit, self._z_last
            if move < tol or gain < self.settings.tol_merit * it.merit:
                return True
            it.trust = min(2.0 * it.trust, 0.25) if move > 0.5 * it.trust else it.trust
            return False
        it.trust = 0.5 * min(it.trust, move)  # reject: the linearisation was trusted too far
        return it.trust < tol

    def _predict(self, x0, k, currents):
        """The surrogate's exact 1-s prediction of the remaining intervals."""
        return self.surrogate.simulate(
            np.repeat(currents[k:], self.steps[k:]), x0=x0, loss=self.settings.loss
        )

    def _predict_outputs(self, x0, k, currents):
        """:meth:`_predict`'s SOC, ``eta2`` and bounded outputs and loss (the same numbers);
        the temperature from the heat model on the predicted voltage (its offset added)."""
        profile = np.repeat(currents[k:], self.steps[k:])
        names = tuple(b for b in self._bounds if b != "temperature_K")
        if self._temp is not None and "voltage" not in names:
            names += ("voltage",)
        soc, outputs, q_loss = self.surrogate.simulate_outputs(
            profile, x0, names, self.settings.loss
        )
        if self._temp is not None:
            voltage = outputs["voltage"][1:] + self._offset_1s.get("voltage", 0.0)
            outputs = dict(outputs)
            outputs["temperature_K"] = self._temp.along(
                profile, voltage, float(soc[0]), self._heat_start
            )
        return soc, outputs, q_loss

    def _violations(self, soc, outputs) -> dict:
        bounds, off = self._bounds, self._offset_1s
        series = {name: outputs[name][1:] + off.get(name, 0.0) for name in bounds}
        out = bound_violations(series, bounds)
        out["soc_final"] = max(0.0, self.problem.soc_final - float(soc[-1]))
        return out
