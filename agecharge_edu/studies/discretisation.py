"""Small studies on the plant that the lectures and benchmarks share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from agecharge_edu.metrics import rmse
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import Mesh
from agecharge_edu.plant.trajectory import PlantTrajectory

__all__ = ["MeshStudy", "cc_tradeoff", "dynamic_profile", "mesh_study"]


@dataclass(frozen=True)
class MeshStudy:
    """Errors of several meshes against a reference trajectory.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per mesh: unknowns, the RMSEs, the relative ``Q_l`` error, wall time.
    reference : PlantTrajectory
    """

    table: pd.DataFrame
    reference: PlantTrajectory


def dynamic_profile() -> np.ndarray:
    """The validation profile of the plant: 2,700 one-second currents [A] (1C, rest, 1C
    discharge, 1.5C, rest, 2C discharge pulse, 0.5C)."""
    return np.concatenate(
        [
            np.full(600, 5.0),
            np.zeros(300),
            np.full(120, -5.0),
            np.full(900, 7.5),
            np.zeros(120),
            np.full(60, -10.0),
            np.full(600, 2.5),
        ]
    )


def mesh_study(meshes, current, reference: PlantTrajectory | Mesh, cell=None, soc0=0.2):
    """Run ``current`` on each mesh and compare with ``reference``.

    Parameters
    ----------
    meshes : sequence of Mesh
    current : array_like
        Current profile [A], one value per 1-s step.
    reference : PlantTrajectory or Mesh
        A reference trajectory (e.g. PyBaMM's) or a fine mesh to compute one on.
    cell : Cell, optional
    soc0 : float

    Returns
    -------
    MeshStudy
    """
    import time

    if isinstance(reference, Mesh):
        reference = DFN(cell, reference).simulate(current, soc0=soc0)
    rows = []
    for mesh in meshes:
        plant = DFN(cell, mesh)
        start = time.perf_counter()
        traj = plant.simulate(current, soc0=soc0)
        wall = time.perf_counter() - start
        rows.append(
            dict(
                mesh=f"{mesh.negative}/{mesh.separator}/{mesh.positive}, r {mesh.particle_negative}/{mesh.particle_positive}",
                unknowns=plant.n_unknowns,
                voltage_rmse_V=rmse(traj.voltage, reference.voltage),
                q_loss_rel_error=float(traj.q_loss[-1] / reference.q_loss[-1] - 1.0),
                sn_surf_rmse=rmse(traj.sn_surf, reference.sn_surf),
                ce0_rmse=rmse(traj.ce0, reference.ce0),
                ceL_rmse=rmse(traj.ceL, reference.ceL),
                wall_s=wall,
            )
        )
    return MeshStudy(pd.DataFrame(rows), reference)


def cc_charge_current(plant: DFN, minutes: float, soc0=0.2, soc_final=0.9) -> float:
    """The constant current [A] that charges ``plant`` ``soc0 -> soc_final`` in ``minutes``."""
    return plant.capacity_Ah * (soc_final - soc0) * 60.0 / minutes


def cc_tradeoff(plant: DFN, minutes, soc0=0.2, soc_final=0.9) -> pd.DataFrame:
    """``Q_l`` of CC charges ``soc0 -> soc_final`` lasting each of ``minutes``.

    Returns
    -------
    pandas.DataFrame
        Columns ``t_f_min``, ``current_A``, ``q_loss_Ah``, ``q_loss_pct``,
        ``v_end_V``, ``sn_surf_max``, ``ce0_min``, ``ceL_max``.
    """
    rows = []
    for m in minutes:
        current = cc_charge_current(plant, m, soc0, soc_final)
        traj = plant.simulate(np.full(int(round(60 * m)), current), soc0=soc0)
        rows.append(
            dict(
                t_f_min=m,
                current_A=current,
                q_loss_Ah=traj.q_loss[-1],
                q_loss_pct=100 * traj.q_loss[-1] / plant.capacity_Ah,
                v_end_V=traj.voltage[-1],
                sn_surf_max=traj.sn_surf.max(),
                ce0_min=traj.ce0.min(),
                ceL_max=traj.ceL.max(),
            )
        )
    return pd.DataFrame(rows)
