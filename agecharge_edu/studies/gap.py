"""Where a surrogate strategy's loss above the DFN's optimum comes from (lecture 06).

The excess splits into the **loss model** (eq. (13) optimised on the DFN's own dynamics,
:func:`agecharge_edu.charging.offline_dfn.offline_dfn` with ``loss=``) and the rest, the
**dynamics**; :attr:`GapSplit.misranking` says how far the surrogate ranks charges
otherwise than the DFN.

The three charges are compared at exactly the target SOC
(:func:`~agecharge_edu.charging.result.loss_at_target`): a plan that stops 1e-4 short of
it and an optimum that ends 1e-6 past it are not the same charge, and near the target the
loss grows fastest. A charge that stopped short is completed by running the DFN on at its
last current; how long that took is reported beside its loss.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult, LossAtTarget
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.surrogate.model import Surrogate

__all__ = ["GapSplit", "gap_split", "gap_table"]


@dataclass(frozen=True, eq=False)
class GapSplit:
    """The parts of a surrogate plan's excess loss, at one charge.

    Attributes
    ----------
    surrogate, loss : str
        The surrogate's kind and the loss model the plan minimises.
    optimum, loss_model_optimum, plan : ChargeResult
        On the DFN: its optimum, the loss model's optimum, the surrogate's plan.
    price_of_optimum_Ah, price_of_plan_Ah : float
        The surrogate's own loss of the DFN's optimum and of its plan.
    at_target : tuple of LossAtTarget, optional
        The DFN's loss at exactly the target SOC of ``optimum``, ``loss_model_optimum``
        and ``plan`` (:func:`gap_split` computes them); None: compare the losses as made.
    """

    surrogate: str
    loss: str
    optimum: ChargeResult
    loss_model_optimum: ChargeResult
    plan: ChargeResult
    price_of_optimum_Ah: float
    price_of_plan_Ah: float
    at_target: tuple[LossAtTarget, LossAtTarget, LossAtTarget] | None = None

    def losses(self, at_target: bool = True) -> tuple[float, float, float]:
        """The DFN's losses [A h] of the optimum, the loss model's optimum and the plan.

        Parameters
        ----------
        at_target : bool
            True: at exactly the target SOC (NaN where it was not reached); False: as made.

        Returns
        -------
        tuple of float
        """
        charges = (self.optimum, self.loss_model_optimum, self.plan)
        if not at_target:
            return tuple(r.q_loss_Ah for r in charges)
        if self.at_target is None:
            raise ValueError("this GapSplit holds no losses at the target: use at_target=False")
        return tuple(np.nan if a.q_loss_Ah is None else float(a.q_loss_Ah) for a in self.at_target)

    def shares(self, at_target: bool = True) -> dict:
        """The plan's excess over the DFN's optimum and its two parts, relative.

        Parameters
        ----------
        at_target : bool
            Compare the losses at the target SOC (True) or as made.

        Returns
        -------
        dict
            ``total``, ``loss_model`` (the loss model's optimum above the DFN's, with the
            DFN's own dynamics) and ``dynamics`` (the rest).
        """
        optimum, priced, plan = self.losses(at_target)
        total, loss_model = plan / optimum - 1.0, priced / optimum - 1.0
        return dict(total=total, loss_model=loss_model, dynamics=total - loss_model)

    @property
    def total(self) -> float:
        """The plan's loss above the DFN's optimum, relative, at the target SOC."""
        return self.shares()["total"]

    @property
    def loss_model_share(self) -> float:
        """What the loss model costs with the DFN's own dynamics, relative to the optimum,
        at the target SOC."""
        return self.shares()["loss_model"]

    @property
    def dynamics_share(self) -> float:
        """The rest: what the surrogate's dynamics cost, relative to the optimum."""
        return self.shares()["dynamics"]

    @property
    def misranking(self) -> float:
        """How much more the surrogate prices the DFN's optimum than its own plan, relative."""
        return self.price_of_optimum_Ah / self.price_of_plan_Ah - 1.0

    @property
    def delivered(self) -> bool:
        """Whether all three charges delivered their target SOC."""
        return all(r.status == "ok" for r in (self.optimum, self.loss_model_optimum, self.plan))


def gap_split(
    plant: DFN,
    surrogate: Surrogate,
    problem: ChargingProblem,
    loss: str = "paper",
    optimum: ChargeResult | None = None,
    loss_model_optimum: ChargeResult | None = None,
) -> GapSplit:
    """Split a surrogate's offline plan's excess over the DFN's optimum (module docstring).

    Parameters
    ----------
    plant : DFN
    surrogate : Surrogate
    problem : ChargingProblem
    loss : str
        The loss model (:data:`agecharge_edu.surrogate.model.LOSSES`).
    optimum : ChargeResult, optional
        The DFN's own optimum of ``problem``, if already computed.
    loss_model_optimum : ChargeResult, optional
        The loss model's optimum on the DFN, if already computed for ``loss``.

    Returns
    -------
    GapSplit
    """
    from agecharge_edu.charging.offline_dfn import offline_dfn
    from agecharge_edu.charging.strategies import charge, reference_strategy

    if not isinstance(surrogate, Surrogate):
        raise ValueError(f"surrogate must be a Surrogate, got {type(surrogate).__name__}")
    model = surrogate.loss_model(loss)  # checks loss
    optimum = charge(reference_strategy(), plant, problem) if optimum is None else optimum
    priced = loss_model_optimum
    if priced is None:
        priced = offline_dfn(plant, problem, loss=model, strategy="offline-dfn (loss model)")
    plan = charge(
        "offline-surrogate", plant, problem, surrogate=surrogate, planner_options={"loss": loss}
    )

    def price(result):
        current = result.trajectory.current[1:]
        return float(surrogate.simulate(current, soc0=problem.soc0, loss=loss).q_loss[-1])

    at = tuple(r.loss_at_target(plant) for r in (optimum, priced, plan))
    return GapSplit(
        surrogate.kind, loss, optimum, priced, plan, price(optimum), price(plan), at_target=at
    )


#: The extension columns of :func:`gap_table`, in the order of :meth:`GapSplit.losses`.
_EXTENSIONS = ("optimum ext. [min]", "loss model ext. [min]", "plan ext. [min]")


def gap_table(splits, at_target: bool = True) -> pd.DataFrame:
    """One row per :class:`GapSplit`: the parts and the misranking in per cent.

    Parameters
    ----------
    splits : iterable of GapSplit
    at_target : bool
        True: compare the DFN's losses at exactly the target SOC, with the minutes each
        charge was run on past its end to reach it beside (0 for one that went past it);
        False: the losses as made.

    Returns
    -------
    pandas.DataFrame
        ``surrogate``, ``loss``, ``t_final_min``, ``i_max_A``, ``total [%]``,
        ``loss model [%]``, ``dynamics [%]``, ``misranking [%]``, ``delivered``, and at
        the target the three ``... ext. [min]`` columns. A loss at the target that was not
        reached is NaN.
    """
    rows = []
    for s in splits:
        part = s.shares(at_target)
        row = {
            "surrogate": s.surrogate,
            "loss": s.loss,
            "t_final_min": s.optimum.problem.t_final_s / 60.0,
            "i_max_A": s.optimum.problem.i_max_A,
            "total [%]": 100.0 * part["total"],
            "loss model [%]": 100.0 * part["loss_model"],
            "dynamics [%]": 100.0 * part["dynamics"],
            "misranking [%]": 100.0 * s.misranking,
            "delivered": s.delivered,
        }
        if at_target:
            row.update(
                {c: a.extension_s / 60.0 for c, a in zip(_EXTENSIONS, s.at_target, strict=True)}
            )
        rows.append(row)
    table = pd.DataFrame(rows)
    if not at_target:
        for col in ("total [%]", "loss model [%]", "dynamics [%]", "misranking [%]"):
            if not np.all(np.isfinite(table[col])):  # pragma: no cover - a programming error
                raise RuntimeError(f"gap_table: {col} is not finite")
    return table
