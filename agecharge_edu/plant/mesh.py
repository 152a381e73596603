"""Finite-volume meshes for the DFN plant."""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ["DEFAULT_MESH", "PYBAMM_MESH", "Mesh", "at_delta_n", "at_delta_p"]


@dataclass(frozen=True)
class Mesh:
    """Number of finite volumes per region and per particle (uniform spacing).

    Parameters
    ----------
    negative, separator, positive : int
        Cells across the negative electrode, the separator and the positive
        electrode (the ``x`` direction).
    particle_negative, particle_positive : int
        Radial shells in each negative and positive particle.
    """

    negative: int = 10
    separator: int = 5
    positive: int = 10
    particle_negative: int = 10
    particle_positive: int = 10

    def __post_init__(self):
        for name in (f.name for f in fields(self)):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 2:
                raise ValueError(f"Mesh.{name} must be an integer >= 2, got {value!r}")


#: The reduced default, chosen by the convergence study ``benchmarks/mesh_study.py``.
DEFAULT_MESH = Mesh(10, 5, 10, 10, 10)

#: PyBaMM's classic DFN mesh: 20 finite volumes per region and per particle.
PYBAMM_MESH = Mesh(20, 20, 20, 20, 20)


def at_delta_n(v):
    """Negative-electrode node values (first axis) extrapolated linearly to ``delta_n``."""
    return 1.5 * v[-1] - 0.5 * v[-2]


def at_delta_p(v):
    """Positive-electrode node values extrapolated linearly to ``x = L - delta_p``."""
    return 1.5 * v[0] - 0.5 * v[1]
