"""The interactive explorer behind lecture 08: one charge per setting, fast.

An :class:`Explorer` answers :meth:`Explorer.update` with a :class:`Snapshot`: the DFN
charge of one strategy at one :class:`Setting` (charge time, forgetting factor, current
cap, the output bounds of :func:`agecharge_edu.charging.problem.default_output_bounds`,
surrogate, the closed loop's observer design). A snapshot carries the DFN's loss at
exactly the target SOC and, for a charge that stopped short, how long that loss's
extension ran past ``t_f``. What does not change between settings is reused: the surrogates (identified
once, cached on disk), every charge computed (in memory) and the sweep's cached charges.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from agecharge_edu.charging.mpc import LOSS_MODELS
from agecharge_edu.charging.problem import (
    ChargingProblem,
    InfeasibleProblemError,
    default_output_bounds,
)
from agecharge_edu.charging.result import ChargeResult, LossAtTarget, Status
from agecharge_edu.charging.strategies import DEFAULT_STRATEGY, STRATEGIES, interactive_strategies
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.model import PAPER_ORDERS, ARXOrders

__all__ = ["Explorer", "Setting", "Snapshot"]

#: Surrogates to choose from, as ``(kind, ARX orders)``: the SOC-scheduled one (default),
#: the paper's ARX with the orders of eq. (24), a first-order one, a longer input memory.
SURROGATE_CHOICES = {
    "SOC-scheduled": ("scheduled", None),
    "paper (eq. 24)": ("paper", PAPER_ORDERS),
    "paper, first order": (
        "paper",
        ARXOrders(
            na=tuple(tuple(1 if i == j else 0 for j in range(6)) for i in range(6)),
            nb=(1, 1, 1, 1, 1, 1),
        ),
    ),
    "paper, nb + 1": (
        "paper",
        ARXOrders(na=PAPER_ORDERS.na, nb=tuple(b + 1 for b in PAPER_ORDERS.nb)),
    ),
}

#: The default bounds: the defaults of the two bound controls (the sweep's).
_DEFAULT_BOUNDS = default_output_bounds()


class _Registered(Sequence):
    """Choices read from a registry at each use: the names ``names()`` returns."""

    def __init__(self, names):
        self.names = names

    def __getitem__(self, i):
        return tuple(self.names())[i]

    def __len__(self):
        return len(self.names())

    def __eq__(self, other):
        return tuple(self) == (tuple(other) if isinstance(other, Sequence) else other)

    def __repr__(self):
        return repr(tuple(self))


def _observer_designs() -> tuple:
    """The observer designs' names, read from their registry."""
    from agecharge_edu.estimation.designs import DESIGNS

    return tuple(DESIGNS)


#: The closed loop's default observer design (``estimation.designs.DEFAULT_OBSERVER``).
_DEFAULT_OBSERVER = "disturbance"


def _choice(default, choices, label):
    """A :class:`Setting` field that takes one of ``choices`` (or of ``choices()``)."""
    choices = _Registered(choices) if callable(choices) else tuple(choices)
    return field(default=default, metadata={"label": label, "choices": choices})


def _number(default, lo, hi, label, **control):
    """A :class:`Setting` field that takes a number in ``[lo, hi]``; ``control``: metadata."""
    return field(default=default, metadata={"label": label, "range": (lo, hi), **control})


@dataclass(frozen=True)
class Setting:
    """One point of the explorer's parameter space.

    Attributes
    ----------
    strategy : str
        One of :func:`agecharge_edu.charging.strategies.interactive_strategies`.
    t_final_min : float
        Charge time [min], in [30, 240].
    gamma : float
        Forgetting factor of the closed loop's EKF, in [0.98, 1].
    i_max_c : float or None
        Current cap as a C-rate (None: no cap), in [0.5, 4].
    v_max_V : float
        Voltage bound [V], in [4, 4.3].
    eta2_min_V : float
        The plating bound [V] on ``eta2`` at the separator, in [-0.5, -0.3] (default
        ``-0.4 = -U2``: no plating).
    surrogate : str
        A key of ``SURROGATE_CHOICES``.
    n_intervals : int
        Current intervals of the plan, in [10, 100].
    loss_model : str
        The planner's loss model (:data:`agecharge_edu.charging.mpc.LOSS_MODELS`):
        ``"exp"`` (default, exact) or ``"quadratic"`` (QP subproblems, faster).
    observer : str
        The closed loop's observer design, a name in
        :data:`agecharge_edu.estimation.designs.DESIGNS`. ``gamma`` acts where the
        design forgets: ``"paper"`` (the paper's filter) forgets every state, the SOC's
        too; ``"arx-forgetting"`` and ``"coulomb"`` the ARX states only; the default
        ``"disturbance"`` only its voltage disturbance (its SOC is counted), so there
        ``gamma`` changes little. A design tuned by the paper ARX (all but
        ``"disturbance"``) needs one of the paper's surrogates (:meth:`Explorer.update`
        refuses it on the SOC-scheduled one).

    Notes
    -----
    Each field's metadata declares what it accepts; the constructor checks it and the
    dashboard builds its controls from it: ``"label"``, ``"choices"``, ``"range"``
    ``(lo, hi)``, ``"integer"``, ``"none"`` (the caption of None where allowed), and for
    the control only ``"step"``, ``"format"``, ``"presets"``, ``"unit"`` and ``"typed"``
    (a text box, so an out-of-range value reaches the explorer's message).
    """

    strategy: str = _choice(DEFAULT_STRATEGY, interactive_strategies, "strategy")
    t_final_min: float = _number(67.0, 30.0, 240.0, "t_f [min]", step=5.0, typed=True)
    gamma: float = _number(0.999, 0.98, 1.0, "gamma", presets=(0.98, 0.99, 0.995, 0.999, 1.0))
    i_max_c: float | None = _number(
        None, 0.5, 4.0, "cap", none="no cap", presets=(1.0, 2.0), unit="C"
    )
    v_max_V: float = _number(_DEFAULT_BOUNDS["voltage"][1], 4.0, 4.3, "V max [V]", step=0.01)
    eta2_min_V: float = _number(
        _DEFAULT_BOUNDS["eta2"][0], -0.5, -0.3, "eta2 min [V]", step=0.005, format=".3f"
    )
    surrogate: str = _choice("SOC-scheduled", SURROGATE_CHOICES, "surrogate")
    n_intervals: int = _number(50, 10, 100, "intervals", step=10, integer=True)
    loss_model: str = _choice("exp", LOSS_MODELS, "loss model")
    observer: str = _choice(_DEFAULT_OBSERVER, _observer_designs, "observer")

    def __post_init__(self):
        for spec in fields(self):
            name, meta, value = spec.name, spec.metadata, getattr(self, spec.name)
            if "choices" in meta:
                if value not in meta["choices"]:
                    raise ValueError(f"{name} must be one of {meta['choices']}, got {value!r}")
                continue
            if value is None and "none" in meta:
                continue
            lo, hi = meta["range"]
            if meta.get("integer"):
                if not (isinstance(value, int) and lo <= value <= hi):
                    raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
                continue
            if not (isinstance(value, (int, float)) and lo <= value <= hi):
                raise ValueError(f"{name} must be a number in [{lo}, {hi}], got {value!r}")
            object.__setattr__(self, name, float(value))

    def check_observer(self) -> Setting:
        """Refuse a closed loop whose observer design cannot filter on the chosen
        surrogate: the designs tuned by the paper ARX (all but ``"disturbance"``) need
        one of the paper's surrogates.

        Returns
        -------
        Setting
            ``self``, if its strategy runs no observer or the pair fits.

        Raises
        ------
        ValueError
            Naming ``observer``, ``surrogate`` and the choices that fit.
        """
        from agecharge_edu.estimation.designs import design_of

        if "observer" not in STRATEGIES[self.strategy].options:
            return self
        kind = SURROGATE_CHOICES[self.surrogate][0]
        if kind == "scheduled" and not design_of(self.observer).scheduled:
            papers = tuple(name for name, (k, _) in SURROGATE_CHOICES.items() if k == "paper")
            raise ValueError(
                f"observer {self.observer!r} is tuned by the paper ARX's noise model: with "
                f"it, surrogate must be one of {papers}, got {self.surrogate!r} (or choose "
                f"observer={_DEFAULT_OBSERVER!r}, which filters on either)"
            )
        return self

    def output_bounds(self) -> dict:
        """The setting's output bounds: ``voltage <= v_max_V`` and ``eta2 >= eta2_min_V``."""
        return {"voltage": (None, self.v_max_V), "eta2": (self.eta2_min_V, None)}

    def problem(self, plant: DFN) -> ChargingProblem:
        """The charging problem of this setting."""
        return ChargingProblem.from_minutes(
            self.t_final_min,
            n_intervals=self.n_intervals,
            i_max_c=self.i_max_c,
            nominal_capacity_Ah=plant.cell.nominal_capacity_Ah,
            output_bounds=self.output_bounds(),
        )

    def relevant(self) -> Setting:
        """The setting with the fields its strategy ignores reset to defaults (the cache key)."""
        entry = STRATEGIES[self.strategy]
        ignored = []
        if "gamma" not in entry.options:
            ignored.append("gamma")
        if not entry.needs_surrogate:
            ignored.append("surrogate")
        if "planner_options" not in entry.options:
            ignored.append("loss_model")
        if "observer" not in entry.options:
            ignored.append("observer")
        if entry.kind == "protocol":
            ignored += ["v_max_V", "eta2_min_V", "n_intervals"]
        default = Setting()
        return replace(self, **{name: getattr(default, name) for name in ignored})


def _series_property(name, doc):
    """A :class:`Snapshot` property: the DFN's series ``name`` (empty if infeasible)."""

    def series(self) -> np.ndarray:
        if self.charge is None:
            return np.zeros(0)
        return np.asarray(getattr(self.charge.trajectory, name))

    return property(series, doc=doc)


@dataclass(frozen=True, eq=False)
class Snapshot:
    """What the explorer shows for one setting: its charge, and where it came from.

    Attributes
    ----------
    setting : Setting
    status : Status
        ``"ok"``, ``"short: ..."``, ``"over: ..."`` or ``"infeasible: <reason>"``.
    charge : ChargeResult or None
        The DFN charge (None for an infeasible request).
    compute_s : float
        Wall time this update took (0 from a cache).
    source : str
        ``"computed"``, ``"memory"`` or ``"sweep cache"``.
    at_target : LossAtTarget or None
        The DFN's loss at exactly the target SOC (None if infeasible).

    The DFN's series are properties, empty for an infeasible request.
    """

    setting: Setting
    status: str
    charge: ChargeResult | None
    compute_s: float = 0.0
    source: str = "computed"
    at_target: LossAtTarget | None = None

    def __post_init__(self):
        object.__setattr__(self, "status", Status.parse(self.status))
        if (self.status.kind == "infeasible") != (self.charge is None):
            raise ValueError(
                "a snapshot has a charge unless its status is 'infeasible: ...' "
                "(use Snapshot.infeasible for a request that cannot be met)"
            )

    @classmethod
    def infeasible(cls, setting, status, source="computed"):
        """A request that cannot be met: no charge, ``status`` says why."""
        return cls(setting, status, None, 0.0, source)

    time_s = _series_property("time", "Time [s].")
    current_A = _series_property("current", "Current [A, + charging].")
    soc = _series_property("soc", "The DFN's SOC.")
    voltage_V = _series_property("voltage", "The DFN's terminal voltage [V].")
    eta2_V = _series_property("eta2", "The DFN's side-reaction overpotential at the separator [V].")
    sn_surf = _series_property(
        "sn_surf", "The DFN's negative surface stoichiometry at the separator."
    )
    q_loss = _series_property("q_loss", "The DFN's cumulative capacity loss [A h].")

    @property
    def soc_est(self) -> np.ndarray | None:
        """The SOC estimate (None if the strategy has none)."""
        return None if self.charge is None else self.charge.soc_est

    @property
    def voltage_est(self) -> np.ndarray | None:
        """The voltage estimate [V] (None if the strategy has none)."""
        return None if self.charge is None else self.charge.voltage_est

    @property
    def charged(self) -> bool:
        """Whether there is a charge to show (every status but ``"infeasible: ..."``)."""
        return self.charge is not None

    @property
    def delivered(self) -> bool:
        """Whether the charge delivered its target SOC (status ``"ok"``)."""
        return self.status.ok and self.charged

    @property
    def q_loss_Ah(self) -> float | None:
        """The DFN's capacity loss [A h] (None if infeasible)."""
        return None if self.charge is None else self.charge.q_loss_Ah

    @property
    def q_loss_at_target_Ah(self) -> float | None:
        """The DFN's capacity loss at exactly the target SOC [A h] (None if unknown)."""
        return None if self.at_target is None else self.at_target.q_loss_Ah

    @property
    def extension_min(self) -> float | None:
        """How long :func:`~agecharge_edu.charging.result.loss_at_target` ran a short
        charge on past ``t_f`` to reach the target SOC [min]: 0 for a charge that reached
        it, None when there is no loss at the target."""
        if self.at_target is None or self.at_target.q_loss_Ah is None:
            return None
        return self.at_target.extension_s / 60.0

    @property
    def missed(self) -> bool:
        """Whether a charge was made and missed its target SOC (``"short"``, ``"over"``)."""
        return self.charged and not self.status.ok

    @property
    def final_soc(self) -> float | None:
        """The DFN's final SOC (None if infeasible)."""
        return None if self.charge is None else self.charge.final_soc

    @property
    def bounds(self) -> dict:
        """The setting's output bounds (:meth:`Setting.output_bounds`)."""
        return self.setting.output_bounds()

    @property
    def max_violation(self) -> dict:
        """Largest violation of each of the setting's bounds by the DFN [V] (empty if infeasible)."""
        return {} if self.charge is None else self.charge.max_violation


def _extension_s(reason: str) -> float:
    """The seconds a sweep row's ``at_target`` says its charge was extended (0 if none)."""
    import re

    found = re.match(r"extended .*?by ([0-9.]+) s", reason)
    return float(found.group(1)) if found else 0.0


class Explorer:
    """Charges on demand, with everything reusable cached.

    Parameters
    ----------
    plant : DFN, optional
        Default ``DFN()``.
    pareto : pandas.DataFrame, optional
        A sweep table (``figures/pareto.csv``) for the Pareto panel.
    sweep_cache : str, optional
        The sweep's cache folder (default the sweep's own), read for sweep cases.
    """

    def __init__(self, plant: DFN | None = None, pareto=None, sweep_cache=None):
        self.plant = plant if plant is not None else DFN()
        self.pareto = pareto
        self.sweep_cache = sweep_cache
        self.setting = Setting()
        self._surrogates = {}
        self._memory = {}

    def surrogate(self, choice: str):
        """The surrogate of ``SURROGATE_CHOICES[choice]``, identified once (cached)."""
        if choice not in SURROGATE_CHOICES:
            raise ValueError(f"surrogate must be one of {tuple(SURROGATE_CHOICES)}, got {choice!r}")
        if choice not in self._surrogates:
            from agecharge_edu.surrogate.identification import identify

            kind, orders = SURROGATE_CHOICES[choice]
            self._surrogates[choice] = identify(self.plant, orders, kind=kind)
        return self._surrogates[choice]

    def update(self, progress=None, **changes) -> Snapshot:
        """Change some fields of the current :class:`Setting` and return its charge.

        Parameters
        ----------
        progress : callable, optional
            Called with the fraction done, 0 to 1, while a charge is computed.
        **changes
            Fields of :class:`Setting`.

        Returns
        -------
        Snapshot

        Raises
        ------
        ValueError
            A field out of its range, an unknown field, or a closed loop whose
            ``observer`` is tuned by the paper ARX on the SOC-scheduled ``surrogate``.
        """
        if progress is not None and not callable(progress):
            raise ValueError(f"progress must be a callable taking a fraction, got {progress!r}")
        unknown = set(changes) - set(asdict(self.setting))
        if unknown:
            raise ValueError(f"unknown setting(s) {sorted(unknown)}; use {list(asdict(Setting()))}")
        setting = replace(self.setting, **changes)  # validates
        setting.check_observer()
        self.setting = setting
        key = setting.relevant()
        if key in self._memory:
            return replace(self._memory[key], setting=setting, compute_s=0.0, source="memory")
        start = time.perf_counter()
        snap = self._from_sweep(key) or self._compute(key, progress)
        if snap.charge is not None and snap.at_target is None:
            snap = replace(snap, at_target=self._at_target(snap.charge))
        snap = replace(snap, setting=setting, compute_s=time.perf_counter() - start)
        self._memory[key] = snap
        return snap

    # ------------------------------------------------------------------
    def _sweep_case(self, s: Setting):
        """The sweep case this setting is, if any."""
        from agecharge_edu.studies.sweep import GAMMAS, SCENARIOS, Case

        entry = STRATEGIES[s.strategy]
        if entry.kind != "protocol":
            if s.n_intervals != 100 or s.surrogate != Setting().surrogate or s.loss_model != "exp":
                return None
            if s.output_bounds() != default_output_bounds() or s.observer != _DEFAULT_OBSERVER:
                return None
        gamma = s.gamma if "gamma" in entry.case_fields else None
        if gamma is not None and gamma not in GAMMAS:
            return None
        scenario = {cap: name for name, cap in SCENARIOS.items()}.get(s.i_max_c)
        if scenario is None:
            return None
        return Case(s.strategy, scenario, s.t_final_min, gamma)

    def _at_target(self, result: ChargeResult) -> LossAtTarget:
        """The charge's loss at exactly its target SOC; a cached short charge is not re-run."""
        if result.trajectory.final_state is None and result.final_soc < result.problem.soc_final:
            return LossAtTarget(
                None, None, "not computed", "not computed: a cached short charge (no final state)"
            )
        try:
            return result.loss_at_target(self.plant)
        except ValueError as exc:  # e.g. a series that does not start below the target
            return LossAtTarget(None, None, "not computed", f"not computed: {exc}")

    def _from_sweep(self, s: Setting):
        from agecharge_edu.studies.sweep import cached_row, view

        case = self._sweep_case(s)
        if case is None:
            return None
        row = cached_row(case, self.sweep_cache)
        if row is None:
            return None
        status = Status.parse(row["status"])
        if status.kind == "infeasible":
            return Snapshot.infeasible(s, status, "sweep cache")
        try:  # "ok", or a charge that missed its target ("short: ...", "over: ...")
            result = view(case, self.sweep_cache)
        except FileNotFoundError:  # a row without its series: compute it instead
            return None
        at = None
        if "q_loss_at_target_Ah" in row:  # the sweep's own, with its reason
            value = row["q_loss_at_target_Ah"]
            how = "unreached" if value is None else str(row["at_target"]).split(" ")[0]
            reason = str(row["at_target"])
            at = LossAtTarget(value, row.get("dq_loss_dsoc_Ah"), how, reason, _extension_s(reason))
        return Snapshot(s, status, result, source="sweep cache", at_target=at)

    def _compute(self, s: Setting, progress=None) -> Snapshot:
        from agecharge_edu.charging.strategies import charge

        entry = STRATEGIES[s.strategy]
        options = {}
        report = progress if progress is not None else (lambda fraction: None)
        if "progress" in entry.options:  # the closed loop reports each interval
            done = [0]

            def interval_done(count):
                done[0] += count
                report(min(1.0, done[0] / s.n_intervals))

            options["progress"] = interval_done
        report(0.0)
        if entry.needs_surrogate:
            options["surrogate"] = self.surrogate(s.surrogate)
        if "gamma" in entry.options:  # the sweep's closed loop: its default observer
            options["gamma"] = s.gamma
        if "observer" in entry.options and s.observer != _DEFAULT_OBSERVER:
            options["observer"] = s.observer
        if "planner_options" in entry.options and s.loss_model != "exp":
            options["planner_options"] = {"loss_model": s.loss_model}
        try:
            result = charge(s.strategy, self.plant, s.problem(self.plant), **options)
        except InfeasibleProblemError as exc:
            report(1.0)
            return Snapshot.infeasible(s, f"infeasible: {exc}")
        report(1.0)
        return Snapshot(s, result.status, result)
