"""A bitwise fingerprint of five charges, for a change that must keep every number.

    python benchmarks/fingerprint.py [--observer-kernel numpy] > after.txt
    diff before.txt after.txt

The offline surrogate plan and four closed loops (the default, the paper's filter at
gamma 0.995, a biased and noisy sensor under a 1C cap at 100 min, the arx-forgetting
design on the paper's ARX), each printed with its loss (``repr``: every digit), its
fallbacks and a hash of its current, loss and SOC-estimate trajectories. Two runs of
the same code print the same lines; ``--observer-kernel numpy`` runs the closed loops
with the numpy filter (the compiled observer's reference).
"""

import argparse
import hashlib

import numpy as np

from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.dfn import DFN

CASES = (
    ("offline-surrogate", ChargingProblem.from_minutes(67), {}),
    ("closed-loop", ChargingProblem.from_minutes(67), {}),
    ("closed-loop", ChargingProblem.from_minutes(67), dict(observer="paper", gamma=0.995)),
    (
        "closed-loop",
        ChargingProblem.from_minutes(100, i_max_A=5.0),
        dict(gamma=0.995, current_bias_A=0.05, voltage_noise_V=0.002),
    ),
    (
        "closed-loop",
        ChargingProblem.from_minutes(67),
        dict(observer="arx-forgetting", surrogate="paper"),
    ),
)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--observer-kernel", choices=("auto", "numba", "numpy"), default="auto")
    args = parser.parse_args()
    plant = DFN()
    for i, (strategy, problem, options) in enumerate(CASES):
        if strategy == "closed-loop":
            options = {**options, "observer_kernel": args.observer_kernel}
        r = charge(strategy, plant, problem, **options)
        estimate = b"" if r.soc_est is None else np.asarray(r.soc_est).tobytes()
        data = r.trajectory.current.tobytes() + r.trajectory.q_loss.tobytes() + estimate
        digest = hashlib.sha256(data).hexdigest()[:16]
        print(i, strategy, options, f"{r.q_loss_Ah!r}", r.fallbacks, digest, flush=True)


if __name__ == "__main__":
    main()
