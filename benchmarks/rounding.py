"""How far rounding moves a closed loop whose plan rides a bound, and a free one.

    python benchmarks/rounding.py [--backend daqp|cvxpy]

Each closed loop (the paper's filter and surrogate at gamma 0.995, 100 min, whose plans
ride the plating bound; and the default loop at 67 min) runs on three plants that agree to
rounding: the numpy kernel, the same with its residual scaled by ``1 + 4.5e-16`` (an ulp
or two), and the compiled kernel. The surrogate is the same object in every run, so only
the plant's rounding differs. Printed: each run's DFN loss, final SOC and status, and the
loss's relative move from the numpy kernel's. A change that is not bit-identical is
judged against these moves: smaller is a tie. ``--backend cvxpy`` plans with the cvxpy
reference at the planner's default Clarabel tolerances instead of the default backend.
"""

from __future__ import annotations

import argparse
import contextlib

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.fused import FusedResidual
from agecharge_edu.surrogate.identification import identify

SCALE = 1.0 + 4.5e-16


@contextlib.contextmanager
def scaled_residual():
    """The numpy kernel's residual times :data:`SCALE` for the duration of the block."""
    original = FusedResidual.residual

    def residual(self, z, ctx, i_cell, out=None):
        return original(self, z, ctx, i_cell, out) * SCALE

    FusedResidual.residual = residual
    try:
        yield
    finally:
        FusedResidual.residual = original


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=("daqp", "cvxpy"), default="daqp")
    planner = {"backend": parser.parse_args().backend}
    plant = DFN()
    cases = (
        ("paper's filter, 100 min, gamma 0.995", 100, "paper",
         {"observer": "paper", "gamma": 0.995}),
        ("default closed loop, 67 min", 67, "scheduled", {}),
    )  # fmt: skip
    for label, minutes, kind, options in cases:
        surrogate = identify(plant, kind=kind)
        problem = ChargingProblem.from_minutes(minutes)
        print(f"{label} (backend {planner['backend']})")
        runs = {}
        for name, kernel, scaled in (
            ("numpy", "numpy", False),
            ("numpy, residual x (1 + 4.5e-16)", "numpy", True),
            ("numba", "numba", False),
        ):
            with scaled_residual() if scaled else contextlib.nullcontext():
                result = charge(
                    "closed-loop",
                    DFN(kernel=kernel),
                    problem,
                    surrogate=surrogate,
                    planner_options=planner,
                    **options,
                )
            runs[name] = result
            loss = float(result.trajectory.q_loss[-1])
            base = float(runs["numpy"].trajectory.q_loss[-1])
            print(
                f"  {name:33s} loss {1e3 * loss:.9f} mAh ({loss / base - 1:+.1e}), final SOC "
                f"{result.trajectory.soc[-1]:.6f}, {result.status.kind}"
            )


if __name__ == "__main__":
    main()
