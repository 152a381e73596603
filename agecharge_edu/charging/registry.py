"""The registry of charging strategies: what each one is, declared once.

:data:`STRATEGIES` maps a name to a :class:`Strategy`: how it runs and what the sweep, the
figures, the explorer, the CLI and the lifetime projection need of it, read when they run.
Import these names from :mod:`agecharge_edu.charging.strategies`, which registers the built-ins.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = [
    "DEFAULT_STRATEGY",
    "STRATEGIES",
    "STRATEGY_KINDS",
    "Strategy",
    "Variant",
    "interactive_strategies",
    "reference_strategy",
    "register",
    "strategies_of",
]

#: The kinds of :class:`Strategy`: a protocol, a plan on the surrogate, or a DFN optimisation.
STRATEGY_KINDS = ("protocol", "surrogate", "dfn")

#: The strategy the CLI's ``charge`` and the explorer start with.
DEFAULT_STRATEGY = "closed-loop"


@dataclass(frozen=True)
class Variant:
    """A strategy run with another observer design, drawn and named apart.

    Attributes
    ----------
    suffix : str
        Appended to the strategy's legend.
    style : dict
        Matplotlib keywords that replace the strategy's own.
    compared : bool
        Whether the sweep's claims compare it as a strategy of its own.
    """

    suffix: str
    style: dict = field(default_factory=dict)
    compared: bool = False


@dataclass(frozen=True)
class Strategy:
    """A way to charge: how it runs and what its consumers need to know of it.

    Attributes
    ----------
    name : str
        The key in :data:`STRATEGIES`.
    description : str
        One line for help texts.
    kind : str
        One of :data:`STRATEGY_KINDS` (``"dfn"`` takes minutes: not :attr:`interactive`).
    run : callable
        ``run(plant, problem, **options)`` -> ChargeResult.
    options : frozenset of str
        The keyword options it takes; any other is an error.
    needs_surrogate : bool
        Whether it plans on a surrogate (option ``surrogate``).
    case_fields : frozenset of str
        The sweep case fields it takes, each passed as the option of the same name.
    starts_from : callable, optional
        ``starts_from(case) -> case``: the sweep case whose currents it starts from.
    label : str
        Its name in legends (default its name).
    style : dict
        Matplotlib keywords of its curve in Fig. 4.
    gamma_colors : dict
        The colour of each forgetting factor's curve.
    variants : dict
        Observer designs its curves and labels tell apart, each a :class:`Variant`.
    reference : bool
        Whether it is the optimum the others are measured against.
    figures : bool
        Whether its 67-min charges are drawn in Figs. 5-8.
    cost : float
        Its rough relative run time, for the sweep's schedule.

    Examples
    --------
    >>> from agecharge_edu.charging.strategies import STRATEGIES, protocol_charge
    >>> toy = Strategy(
    ...     "cccv-again", "CC-CV under another name", "protocol",
    ...     lambda plant, problem: protocol_charge(plant, problem, "cccv"),
    ... )
    >>> register(toy).name in interactive_strategies()
    True
    >>> del STRATEGIES["cccv-again"]  # gone again
    """

    name: str
    description: str
    kind: str
    run: Callable = field(repr=False)
    options: frozenset = frozenset()
    needs_surrogate: bool = False
    case_fields: frozenset = frozenset()
    starts_from: Callable | None = field(default=None, repr=False)
    label: str = ""
    style: dict = field(default_factory=dict, repr=False)
    gamma_colors: dict = field(default_factory=dict, repr=False)
    variants: dict = field(default_factory=dict, repr=False)
    reference: bool = False
    figures: bool = False
    cost: float = 1.0

    def __post_init__(self):
        if self.kind not in STRATEGY_KINDS:
            raise ValueError(f"kind must be one of {STRATEGY_KINDS}, got {self.kind!r}")
        for name in ("options", "case_fields"):
            value = getattr(self, name)
            if not (isinstance(value, (set, frozenset)) and all(isinstance(v, str) for v in value)):
                raise ValueError(f"{name} must be a set of option names, got {value!r}")
            object.__setattr__(self, name, frozenset(value))
        if not self.case_fields <= self.options:
            unknown = sorted(self.case_fields - self.options)
            raise ValueError(f"case_fields {unknown} are not options of {self.name!r}")

    @property
    def interactive(self) -> bool:
        """Whether a charge takes seconds rather than minutes."""
        return self.kind != "dfn"

    def legend(self, gamma: float | None = None, observer: str | None = None) -> str:
        """Its charges' name in legends: label, forgetting factor, and a variant's suffix
        or, for another observer design than the default, the design's label."""
        text = self.label or self.name
        if gamma is not None:
            text += f", gamma = {gamma:g}"
        variant = self.variants.get(observer)
        if variant is not None:
            return text + variant.suffix
        from agecharge_edu.estimation.designs import DEFAULT_OBSERVER, DESIGNS

        if observer is None or observer == DEFAULT_OBSERVER or observer not in DESIGNS:
            return text
        return f"{text} ({DESIGNS[observer].label})"  # another design: named by its own label

    def key(self, gamma: float | None = None, observer: str | None = None) -> str:
        """Its charges' label in the sweep's tables and claims (``"closed-loop 0.995"``)."""
        variant = self.variants.get(observer)
        text = self.name + (f"-{observer}" if variant is not None and variant.compared else "")
        return text if gamma is None else f"{text} {gamma:g}"

    def curve_style(self, gamma: float | None = None, observer: str | None = None) -> dict:
        """The matplotlib keywords of its curve for ``gamma`` and ``observer``."""
        style = dict(self.style)
        if self.gamma_colors:
            style["color"] = self.gamma_colors.get(gamma)
        variant = self.variants.get(observer)
        if variant is not None:
            style.update(variant.style)
        return style


#: Every charging strategy by name, in Fig. 4's legend order (add one with :func:`register`).
STRATEGIES: dict = {}


def register(strategy: Strategy) -> Strategy:
    """Add a strategy to :data:`STRATEGIES` (after the others).

    Parameters
    ----------
    strategy : Strategy
        Its name must be new.

    Returns
    -------
    Strategy
        ``strategy``.
    """
    if not isinstance(strategy, Strategy):
        raise ValueError(f"strategy must be a Strategy, got {type(strategy).__name__}")
    if strategy.name in STRATEGIES:
        raise ValueError(f"a strategy {strategy.name!r} is registered already")
    STRATEGIES[strategy.name] = strategy
    return strategy


def strategies_of(*kinds: str) -> tuple:
    """The names of the strategies of some kinds, in :data:`STRATEGIES`' order.

    Parameters
    ----------
    *kinds : str
        Of :data:`STRATEGY_KINDS`, e.g. ``"protocol"``.

    Returns
    -------
    tuple of str
    """
    unknown = [k for k in kinds if k not in STRATEGY_KINDS]
    if unknown:
        raise ValueError(f"kinds must be of {STRATEGY_KINDS}, got {unknown}")
    return tuple(name for name, s in STRATEGIES.items() if s.kind in kinds)


def interactive_strategies() -> tuple:
    """The strategies that take seconds, not minutes (:attr:`Strategy.interactive`).

    Returns
    -------
    tuple of str
        In :data:`STRATEGIES`' order.
    """
    return tuple(name for name, s in STRATEGIES.items() if s.interactive)


def reference_strategy() -> str:
    """The name of the strategy the others are measured against (the offline DFN)."""
    (name,) = (name for name, s in STRATEGIES.items() if s.reference)
    return name
