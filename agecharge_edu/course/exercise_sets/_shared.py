"""What several lectures' exercises share: the plant and the paper's surrogate."""

from __future__ import annotations

import functools

__all__ = ["plant", "surrogate"]


@functools.lru_cache(maxsize=1)
def plant():
    """The DFN at its default mesh (Chen2020), built once."""
    from agecharge_edu.plant.dfn import DFN

    return DFN()


@functools.lru_cache(maxsize=1)
def surrogate():
    """The paper's surrogate (the one lectures 02-05 build and the exercises ask about)."""
    from agecharge_edu.surrogate.identification import identify

    return identify(plant(), kind="paper")
