"""What several lectures' exercises share: the plant, the paper's surrogate, a crossing."""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["crossing", "plant", "surrogate"]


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


def crossing(time, values, level):
    """The time at which ``values`` first reaches ``level``, interpolated linearly."""
    k = int(np.argmax(values >= level))
    if values[k] < level:
        raise RuntimeError(f"the series never reaches {level}")
    t0, t1, v0, v1 = time[k - 1], time[k], values[k - 1], values[k]
    return t0 + (level - v0) / (v1 - v0) * (t1 - t0)
