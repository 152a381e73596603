"""Where a surrogate strategy's loss above the DFN's optimum comes from (lecture 06).

The excess splits into the **loss model** (eq. (13) optimised on the DFN's own dynamics,
:func:`agecharge_edu.charging.offline_dfn.offline_dfn` with ``loss=``) and the rest, the
**dynamics**; :attr:`GapSplit.misranking` says how far the surrogate ranks charges
otherwise than the DFN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.result import ChargeResult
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
    """

    surrogate: str
    loss: str
    optimum: ChargeResult
    loss_model_optimum: ChargeResult
    plan: ChargeResult
    price_of_optimum_Ah: float
    price_of_plan_Ah: float

    @property
    def total(self) -> float:
        """The plan's loss above the DFN's optimum, relative."""
        return self.plan.q_loss_Ah / self.optimum.q_loss_Ah - 1.0

    @property
    def loss_model_share(self) -> float:
        """What the loss model costs with the DFN's own dynamics, relative to the optimum."""
        return self.loss_model_optimum.q_loss_Ah / self.optimum.q_loss_Ah - 1.0

    @property
    def dynamics_share(self) -> float:
        """The rest: what the surrogate's dynamics cost, relative to the optimum."""
        return self.total - self.loss_model_share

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

    return GapSplit(surrogate.kind, loss, optimum, priced, plan, price(optimum), price(plan))


def gap_table(splits) -> pd.DataFrame:
    """One row per :class:`GapSplit`: the parts and the misranking in per cent."""
    rows = []
    for s in splits:
        rows.append(
            {
                "surrogate": s.surrogate,
                "loss": s.loss,
                "t_final_min": s.optimum.problem.t_final_s / 60.0,
                "i_max_A": s.optimum.problem.i_max_A,
                "total [%]": 100.0 * s.total,
                "loss model [%]": 100.0 * s.loss_model_share,
                "dynamics [%]": 100.0 * s.dynamics_share,
                "misranking [%]": 100.0 * s.misranking,
                "delivered": s.delivered,
            }
        )
    table = pd.DataFrame(rows)
    for col in ("total [%]", "loss model [%]", "dynamics [%]", "misranking [%]"):
        if not np.all(np.isfinite(table[col])):  # pragma: no cover - a programming error
            raise RuntimeError(f"gap_table: {col} is not finite")
    return table
