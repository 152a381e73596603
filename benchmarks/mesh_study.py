"""The convergence study that chose the plant's reduced default mesh.

Runs the dynamic test profile (charge, rest, discharge pulses) on a ladder of
meshes and compares each with PyBaMM's DFN at its default mesh (or, without
PyBaMM, with our plant on a fine mesh), printing the error table. PyBaMM's particles
are uniform finite volumes as the plant's, or with ``--particles polynomial`` its
polynomial Galerkin method (its own default since 26.12).

    python benchmarks/mesh_study.py [--particles {finite-volume,polynomial}]
"""

import argparse

from agecharge_edu.plant.mesh import Mesh
from agecharge_edu.references.pybamm import PARTICLE_METHODS, pybamm_available, run_pybamm
from agecharge_edu.studies.discretisation import dynamic_profile, mesh_study

MESHES = [
    Mesh(4, 2, 4, 4, 4),
    Mesh(6, 3, 6, 6, 6),
    Mesh(8, 4, 8, 8, 8),
    Mesh(10, 5, 10, 6, 6),
    Mesh(10, 5, 10, 10, 10),
    Mesh(15, 8, 15, 15, 15),
    Mesh(20, 20, 20, 20, 20),
]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", choices=PARTICLE_METHODS, default="finite-volume")
    args = ap.parse_args()
    current = dynamic_profile()
    if pybamm_available():
        reference = run_pybamm(current, particles=args.particles)
        name = f"PyBaMM DFN, 20/20/20, r 20, {args.particles} particles"
    else:
        reference, name = Mesh(40, 20, 40, 40, 40), "our plant, 40/20/40, r 40"
    study = mesh_study(MESHES, current, reference)
    print("reference:", name)
    print(study.table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
