"""Every speed figure of the interactive goals, each beside PyBaMM's stepping of the same cell.

    python benchmarks/speed.py [--repeats 3] [--profile] [--identify] [--reproduce] [--full]

The reference is PyBaMM's ``Simulation.step`` (IDAKLU, ``save=False``) of the same
Chen2020 cell with the same side reaction, measured in the same run:

* **plant step**: our 1-s step (``DFN.step``, its numpy kernel, the default, and its
  compiled one) against PyBaMM's 1-s step, at our reduced default mesh and at PyBaMM's
  mesh (goal 0.05x);
* **closed loop**: a 67-min closed loop (gamma 0.999, 100 intervals: 4,020 plant and
  EKF steps, 100 plans) against PyBaMM taking 1,800 one-second steps of a 1C charge
  (goal 0.25x), with the default planner (the condensed subproblem by DAQP), its
  reference (``backend="cvxpy"``: cvxpy and Clarabel), the QP model of the loss and
  the numpy observer (the compiled step's reference); and each one's median warm
  re-plan (goal 5 ms);
* **explorer**: one ``Explorer.update`` per strategy at its default setting, computed
  (no cache hit; goal 1 s each, CC-CV's search included);
* with ``--profile``: where one closed loop's time goes (``cProfile``): the plans
  (and, of them, the condensed subproblems, their DAQP solves and the interval model),
  the plant steps and the observer updates, as shares of the charge;
* with ``--identify``: identifying the SOC-scheduled surrogate from an empty cache, in a
  subprocess, serially and with ``jobs=2`` (goal 15 s, one run each);
* with ``--reproduce``: ``agecharge-edu reproduce --quick`` from an empty cache, in a
  subprocess (goal 60 s, one run);
* with ``--full``: the full ``agecharge-edu reproduce --jobs 2`` from an empty cache
  (goal 8 min on 2 cores, one run).

Each figure but the reproduce runs is the median of ``--repeats`` runs. Nothing here is
a timed test: the goals are printed beside the figures.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import plant_step  # this folder's plant-step benchmark: the same two timings

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH

ONE_C_STEPS = 1800  # the reference: 1,800 one-second steps of PyBaMM at 1C


def _median(function, repeats: int) -> float:
    return statistics.median(function() for _ in range(repeats))


def _row(name: str, ours: float, reference: float, goal: float, unit: str = "s") -> None:
    ratio = ours / reference
    verdict = "met" if ratio <= goal else "not met"
    print(f"  {name:46s} {ours:9.4f} {unit:3s} ratio {ratio:6.3f}  (goal <= {goal:g}: {verdict})")


def plant_steps(repeats: int) -> float:
    """The plant-step figures; returns PyBaMM's 1,800 steps at 1C (the reference)."""
    one_c = DFN().cell.nominal_capacity_Ah
    print(f"plant: 1-s steps at 1C ({one_c:g} A) from SOC 0.2, {ONE_C_STEPS} steps per run")
    reference = None
    for label, mesh, goal in (
        ("reduced default 10/5/10, r 10", DEFAULT_MESH, 0.05),
        ("PyBaMM's mesh 20/20/20, r 20", PYBAMM_MESH, 0.05),
    ):
        theirs = _median(lambda m=mesh: plant_step.theirs(m, ONE_C_STEPS, one_c), repeats)
        print(f"  PyBaMM, {label:38s} {1e3 * theirs / ONE_C_STEPS:9.4f} ms per step")
        for kernel in plant_step.KERNELS:  # the numpy reference (default), then the compiled one
            ours = _median(
                lambda m=mesh, k=kernel: plant_step.ours(m, ONE_C_STEPS, one_c, k), repeats
            )
            name = f"ours ({kernel}), {label}"
            _row(name, 1e3 * ours / ONE_C_STEPS, 1e3 * theirs / ONE_C_STEPS, goal, "ms")
        if mesh is DEFAULT_MESH:
            reference = theirs
    print(f"  reference: PyBaMM's {ONE_C_STEPS} steps at 1C, reduced mesh: {reference:.2f} s")
    return reference


def closed_loop(repeats: int, reference: float) -> None:
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.surrogate.identification import identify
    from agecharge_edu.surrogate.validation import validation_error

    plant = DFN()
    surrogate = identify(plant)  # from the cache, outside the clock
    validation_error(surrogate)  # the margins' back-off: validated (or read) outside it
    problem = ChargingProblem.from_minutes(67)

    def one(planner_options=None, plans=None, observer_kernel="auto"):
        start = time.perf_counter()
        result = charge(
            "closed-loop",
            plant,
            problem,
            surrogate=surrogate,
            gamma=0.999,
            planner_options=planner_options,
            observer_kernel=observer_kernel,
        )
        if plans is not None:
            plans.append(float(statistics.median(result.plan_times_s[1:])))
        return time.perf_counter() - start

    print("closed loop: 67 min, gamma 0.999, 100 intervals")
    warm = {}
    for label, options, kernel in (
        ("one charge, the default (backend daqp)", None, "auto"),
        ("  the same, backend cvxpy (the reference)", {"backend": "cvxpy"}, "auto"),
        ("  the same, the quadratic loss model", {"loss_model": "quadratic"}, "auto"),
        ("  the same, the numpy observer (the reference)", None, "numpy"),
    ):
        plans = warm.setdefault(label, [])
        seconds = _median(lambda o=options, p=plans, c=kernel: one(o, p, c), repeats)
        _row(label, seconds, reference, 0.25)
    for label, plans in warm.items():
        ms = 1e3 * statistics.median(plans)
        verdict = "met" if ms <= 5.0 else "not met"
        print(
            f"  median warm re-plan, {label.strip():36s} {ms:7.2f} ms   (goal <= 5 ms: {verdict})"
        )


def profile() -> None:
    """Shares of one 67-min closed loop's time: plans, plant steps, observer updates."""
    import cProfile
    import pstats

    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge
    from agecharge_edu.surrogate.identification import identify

    plant = DFN()
    surrogate = identify(plant)
    problem = ChargingProblem.from_minutes(67)
    charge("closed-loop", plant, problem, surrogate=surrogate, gamma=0.999)  # warm caches
    profiler = cProfile.Profile()
    result = profiler.runcall(
        charge, "closed-loop", plant, problem, surrogate=surrogate, gamma=0.999
    )
    stats = pstats.Stats(profiler).stats
    total = max(entry[3] for entry in stats.values())  # the outermost call's cumulative time

    def cumulative(module: str, function: str) -> float:
        return sum(
            entry[3]
            for (path, _, name), entry in stats.items()
            if path.replace("\\", "/").endswith(module) and name == function
        )

    print(f"profile: one 67-min closed loop, {total:.2f} s under cProfile")
    for label, module, function in (
        ("plans (ShrinkingHorizonMPC.plan)", "agecharge_edu/charging/mpc.py", "plan"),
        ("plant steps (DFN.step)", "agecharge_edu/plant/stepping.py", "step"),
        ("observer updates (SurrogateEKF.update)", "agecharge_edu/estimation/designs.py", "update"),
        (
            "  of the plans: the condensed subproblems",
            "agecharge_edu/charging/condensed.py",
            "solve",
        ),
        ("  of the plans: their DAQP solves", "agecharge_edu/charging/condensed.py", "_qp_on"),
        ("  of the plans: the interval model", "agecharge_edu/charging/prediction.py", "_samples"),
    ):
        print(f"  {label:46s} {100 * cumulative(module, function) / total:5.1f} %")
    plans = result.plan_times_s
    print(f"  {plans.size} plans, median {1e3 * float(statistics.median(plans)):.1f} ms each")


def explorer(repeats: int) -> None:
    from agecharge_edu.charging.strategies import interactive_strategies
    from agecharge_edu.course.explorer import Explorer, Setting

    plant = DFN()
    Explorer(plant).surrogate(Setting().surrogate)  # identified (or loaded) outside the clock
    empty = tempfile.mkdtemp()
    print("explorer: one computed update per strategy at its default setting (goal 1 s)")
    for strategy in interactive_strategies():

        def one(s=strategy):
            explorer = Explorer(plant, sweep_cache=empty)  # nothing cached in memory
            start = time.perf_counter()
            explorer.update(strategy=s)
            return time.perf_counter() - start

        seconds = _median(one, repeats)
        verdict = "met" if seconds <= 1.0 else "not met"
        print(f"  {strategy:46s} {seconds:9.4f} s   ({verdict})")


def identification(reference: float) -> None:
    print("identifying the scheduled surrogate from an empty cache (one run each, Python and")
    print("the plant kernel's compilation included)")
    for jobs in (1, 2):
        code = (
            "from agecharge_edu.plant.dfn import DFN; "
            "from agecharge_edu.surrogate.identification import identify; "
            f"identify(DFN(), jobs={jobs})"
        )
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "AGECHARGE_CACHE": cache}
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
            seconds = time.perf_counter() - start
        verdict = "met" if seconds <= 15.0 else "not met"
        print(
            f"  {f'identify(DFN(), jobs={jobs})':46s} {seconds:9.1f} s   ({seconds / reference:.1f}x "
            f"PyBaMM's reference; goal <= 15 s: {verdict})"
        )


def reproduce(quick: bool, reference: float | None) -> None:
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "agecharge_edu.cli", "reproduce", "--out", out]
        command += ["--no-progress"] + (["--quick"] if quick else ["--jobs", "2"])
        env = {**os.environ, "AGECHARGE_CACHE": cache, "MPLBACKEND": "Agg"}
        start = time.perf_counter()
        subprocess.run(command, env=env, check=True, capture_output=True)
        seconds = time.perf_counter() - start
    label = "agecharge-edu reproduce --quick" if quick else "agecharge-edu reproduce --jobs 2"
    goal = 60.0 if quick else 480.0
    print(f"{'quick' if quick else 'full'} reproduce from an empty cache (one run)")
    if reference is not None:
        print(f"  ({seconds / reference:.1f}x PyBaMM's 1,800 steps at 1C)")
    verdict = "met" if seconds <= goal else "not met"
    print(f"  {label:46s} {seconds:9.1f} s   (goal <= {goal:g} s: {verdict})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per median (default 3)")
    parser.add_argument("--profile", action="store_true", help="where a closed loop's time goes")
    parser.add_argument("--identify", action="store_true", help="also time an identification")
    parser.add_argument("--reproduce", action="store_true", help="also time reproduce --quick")
    parser.add_argument("--full", action="store_true", help="also time the full reproduce")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    reference = plant_steps(args.repeats)
    closed_loop(args.repeats, reference)
    explorer(args.repeats)
    if args.profile:
        profile()
    if args.identify:
        identification(reference)
    if args.reproduce:
        reproduce(True, reference)
    if args.full:
        reproduce(False, None)


if __name__ == "__main__":
    main()
