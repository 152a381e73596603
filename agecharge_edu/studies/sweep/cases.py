"""The sweep's cases: which charge, of which strategy, at which charge time (§4.2).

A :class:`Case` is a hashable description of one charge; its :meth:`Case.key` names
its entry in the cache. Building cases imports no solver.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

from agecharge_edu._version import __version__
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import GAMMAS, STRATEGIES

__all__ = ["GAMMAS", "SCENARIOS", "T_FINALS_MIN", "Case", "cases"]

#: Scenarios: the current cap as a C-rate (None: only ``i_min = 0``).
SCENARIOS = {"i_min=0": None, "i_min=0, i_max=1C": 1.0}
#: Charge times of the sweep [min].
T_FINALS_MIN = tuple(range(60, 141, 10))


@dataclass(frozen=True)
class Case:
    """One charge of the sweep.

    Attributes
    ----------
    strategy : str
        A key of :data:`agecharge_edu.charging.strategies.STRATEGIES`.
    scenario : str
        A key of :data:`SCENARIOS`.
    t_final_min : float
        Charge time [min].
    gamma : float or None
        Forgetting factor (for the strategies that take one).
    n_intervals : int
    plant_cell : str
        The plant's cell: a key of :data:`agecharge_edu.plant.ageing.PLANT_CELLS`.
    soc0_guess, voltage_noise_V, current_bias_A, seed
        Perturbations of the charge (the nominal charge by default).
    observer : str or None
        An observer design (:data:`agecharge_edu.estimation.designs.DESIGNS`) or one of
        the strategy's variants (``"paper"``: DFN* from the paper's closed loop).
    surrogate : str or None
        The surrogate the strategy plans on (None: ``surrogate_kind_of``).
    """

    strategy: str
    scenario: str
    t_final_min: float
    gamma: float | None = None
    n_intervals: int = 100
    plant_cell: str = "fresh"
    soc0_guess: float | None = None
    voltage_noise_V: float = 0.0
    current_bias_A: float = 0.0
    seed: int = 0
    observer: str | None = None
    surrogate: str | None = None

    def __post_init__(self):
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {tuple(STRATEGIES)}, got {self.strategy!r}")
        if self.scenario not in SCENARIOS:
            raise ValueError(f"scenario must be one of {tuple(SCENARIOS)}, got {self.scenario!r}")
        t = self.t_final_min
        if not (isinstance(t, (int, float)) and t > 0):
            raise ValueError(f"t_final_min must be a positive number of minutes, got {t!r}")
        entry = STRATEGIES[self.strategy]
        if ("gamma" in entry.case_fields) != (self.gamma is not None):
            raise ValueError(f"gamma is given for {_taking('gamma')} cases, and only for them")
        if self.gamma is not None and not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        if self.observer is not None:
            self._check_observer(entry)
        if self.surrogate is not None:
            from agecharge_edu.surrogate.model import SURROGATE_KINDS

            if self.surrogate not in SURROGATE_KINDS:
                raise ValueError(
                    f"surrogate must be one of {SURROGATE_KINDS} (or None), got {self.surrogate!r}"
                )
            if "surrogate" not in entry.case_fields:
                raise ValueError(f"surrogate applies to {_taking('surrogate')} cases only")
            from agecharge_edu.estimation.designs import design_of

            if self.surrogate == design_of(self.observer).surrogate_kind:  # one key per charge
                object.__setattr__(self, "surrogate", None)
        # one key per case: 60 and 60.0 min are the same charge
        object.__setattr__(self, "t_final_min", float(self.t_final_min))
        if self.gamma is not None:
            object.__setattr__(self, "gamma", float(self.gamma))
        self._check_perturbations(entry)

    def _check_observer(self, entry):
        """An observer design or variant of the strategy; the default's name is None."""
        from agecharge_edu.estimation.designs import DEFAULT_OBSERVER, DESIGNS

        designs = tuple(DESIGNS)
        if self.observer not in designs:
            raise ValueError(f"observer must be one of {designs} (or None), got {self.observer!r}")
        if self.observer == DEFAULT_OBSERVER:
            object.__setattr__(self, "observer", None)
        elif "observer" not in entry.case_fields and self.observer not in entry.variants:
            variants = ", ".join(map(repr, entry.variants))
            also = f" (for {self.strategy!r}: {variants} only)" if variants else ""
            raise ValueError(f"observer applies to {_taking('observer')} cases only{also}")

    def _check_perturbations(self, entry):
        from agecharge_edu.plant.ageing import PLANT_CELLS

        cell = self.plant_cell
        if cell not in PLANT_CELLS:
            raise ValueError(f"plant_cell must be one of {tuple(PLANT_CELLS)}, got {cell!r}")
        if self.plant_cell != "fresh" and entry.kind == "dfn":
            raise ValueError("plant_cell: the offline DFN optimises the fresh plant only")
        if self.soc0_guess is not None:
            if "soc0_guess" not in entry.case_fields:
                raise ValueError(f"soc0_guess applies to {_taking('soc0_guess')} cases only")
            if not 0.0 <= self.soc0_guess < 1.0:
                raise ValueError(f"soc0_guess must lie in [0, 1), got {self.soc0_guess!r}")
            object.__setattr__(self, "soc0_guess", float(self.soc0_guess))
        for name in ("voltage_noise_V", "current_bias_A", "seed"):
            if getattr(self, name) != _PERTURBATION_DEFAULTS[name] and (
                name not in entry.case_fields
            ):
                raise ValueError(f"{name} applies to {_taking(name)} cases only")
        noise = self.voltage_noise_V
        if not (isinstance(noise, (int, float)) and 0.0 <= noise < 0.1):
            raise ValueError(f"voltage_noise_V must lie in [0, 0.1) V, got {noise!r}")
        if not (isinstance(self.current_bias_A, (int, float)) and abs(self.current_bias_A) < 5.0):
            raise ValueError(f"current_bias_A must lie in (-5, 5) A, got {self.current_bias_A!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "voltage_noise_V", float(self.voltage_noise_V))
        object.__setattr__(self, "current_bias_A", float(self.current_bias_A))

    def options(self) -> dict:
        """The options of :func:`~agecharge_edu.charging.strategies.charge` this case sets."""
        resolved = {"observer": observer_of, "surrogate": surrogate_kind_of}
        fields = STRATEGIES[self.strategy].case_fields
        return {
            name: resolved[name](self) if name in resolved else getattr(self, name)
            for name in ("gamma", *_PERTURBATION_DEFAULTS)
            if name in fields
        }

    def fields(self) -> dict:
        """The case as a dict, without the perturbations left at their defaults."""
        out = asdict(self)
        for name, default in _PERTURBATION_DEFAULTS.items():
            if out[name] == default:
                del out[name]
        return out

    def plant(self):
        """The plant this case charges: a :class:`~agecharge_edu.plant.dfn.DFN` of its cell."""
        from agecharge_edu.plant.ageing import PLANT_CELLS
        from agecharge_edu.plant.dfn import DFN

        return DFN(PLANT_CELLS[self.plant_cell]())

    def problem(self) -> ChargingProblem:
        """The case's charging problem (the scenario's cap a C-rate of its cell)."""
        from agecharge_edu.plant.ageing import PLANT_CELLS

        return ChargingProblem.from_minutes(
            self.t_final_min,
            n_intervals=self.n_intervals,
            i_max_c=SCENARIOS[self.scenario],
            nominal_capacity_Ah=PLANT_CELLS[self.plant_cell]().nominal_capacity_Ah,
        )

    def key(self) -> str:
        """Hash of the case and the package version (the cache file name)."""
        text = json.dumps({**self.fields(), "version": __version__}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]


def _taking(name: str) -> str:
    """The strategies whose sweep cases take the field ``name``, for a message."""
    return " and ".join(n for n, s in STRATEGIES.items() if name in s.case_fields) or "no"


#: The robustness fields of a Case and their defaults (the nominal charge).
_PERTURBATION_DEFAULTS = {
    "plant_cell": "fresh",
    "soc0_guess": None,
    "voltage_noise_V": 0.0,
    "current_bias_A": 0.0,
    "seed": 0,
    "observer": None,
    "surrogate": None,
}


def cases(
    t_finals_min=T_FINALS_MIN,
    scenarios=tuple(SCENARIOS),
    strategies=None,
    gammas=GAMMAS,
    n_intervals: int = 100,
    observers=(None,),
) -> list:
    """The sweep's cases: every strategy, gamma and observer at every time and scenario."""
    out = []
    for scenario in scenarios:
        for t in t_finals_min:
            for strategy in tuple(STRATEGIES) if strategies is None else strategies:
                entry = STRATEGIES[strategy]
                if "observer" in entry.case_fields:
                    designs = observers
                elif entry.variants:
                    designs = tuple(o for o in observers if o is None or o in entry.variants)
                else:
                    designs = (None,)
                for obs in designs:
                    for g in gammas if "gamma" in entry.case_fields else (None,):
                        out.append(Case(strategy, scenario, float(t), g, n_intervals, observer=obs))
    return out


def observer_of(case: Case) -> str:
    """The observer design a closed-loop case runs (its own, or the default)."""
    from agecharge_edu.estimation.designs import DEFAULT_OBSERVER

    return DEFAULT_OBSERVER if case.observer is None else case.observer


def surrogate_kind_of(case: Case) -> str:
    """The surrogate a case's strategy plans on: its own, else its observer design's."""
    from agecharge_edu.estimation.designs import design_of

    return case.surrogate or design_of(case.observer).surrogate_kind
