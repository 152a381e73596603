"""Reproducible to the last digit: one BLAS thread, whatever ``--jobs`` or the core count,
and the environment that made a result written beside it."""

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from agecharge_edu import config, provenance
from agecharge_edu.charging.charger import closed_loop
from agecharge_edu.charging.offline_dfn import offline_dfn
from agecharge_edu.charging.problem import ChargingProblem
from agecharge_edu.charging.strategies import charge
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.studies.reproduce import reproduce
from agecharge_edu.studies.sweep.runner import run_case
from agecharge_edu.surrogate.identification import collect_data, identify
from agecharge_edu.surrogate.validation import validate


def _blas_threads_now() -> set:
    """The threads of every threaded BLAS loaded (SCS's, which cvxpy loads, is built
    without threads: always one)."""
    return {
        info["num_threads"]
        for info in threadpool_info()
        if info["user_api"] == "blas" and info.get("threading_layer") != "disabled"
    }


def _blas_threads_by_library() -> dict:
    return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_the_blas_setting_defaults_to_one_thread_and_refuses_nonsense(monkeypatch):
    monkeypatch.delenv("AGECHARGE_BLAS_THREADS", raising=False)
    assert config.blas_threads() == 1
    monkeypatch.setenv("AGECHARGE_BLAS_THREADS", "0")
    assert config.blas_threads() == 0
    for bad in ("-1", "two", "1.5"):
        monkeypatch.setenv("AGECHARGE_BLAS_THREADS", bad)
        with pytest.raises(ValueError, match="AGECHARGE_BLAS_THREADS must be a whole number >= 0"):
            config.blas_threads()


def test_a_deterministic_function_runs_on_one_blas_thread_and_restores_it(monkeypatch):
    monkeypatch.delenv("AGECHARGE_BLAS_THREADS", raising=False)
    seen = []
    import scipy.linalg  # noqa: F401  (its BLAS loaded before the outer limit)

    probe = config.deterministic(lambda: seen.append(_blas_threads_now()))
    with threadpool_limits(limits=2):
        before = _blas_threads_by_library()
        probe()
        after = _blas_threads_by_library()
    assert seen == [{1}]
    assert 2 in before.values()  # a threaded BLAS to limit (SCS's is a one-thread build)
    assert after == before  # restored, library by library
    monkeypatch.setenv("AGECHARGE_BLAS_THREADS", "0")  # leave BLAS as it is
    with threadpool_limits(limits=2):
        probe()
    assert seen[-1] == {2}


@pytest.mark.parametrize(
    "entry",
    [charge, closed_loop, offline_dfn, identify, collect_data, validate, run_case, reproduce],
    ids=lambda f: f.__name__,
)
def test_every_entry_point_of_a_computation_is_deterministic(entry):
    wrapper = config.deterministic(lambda: None)
    assert entry.__code__ is wrapper.__code__, f"{entry.__name__} is not @deterministic"
    assert entry.__wrapped__.__name__ == entry.__name__


def test_a_charge_steps_its_plant_on_one_blas_thread(monkeypatch):
    monkeypatch.delenv("AGECHARGE_BLAS_THREADS", raising=False)
    plant = DFN()
    seen = set()
    step = type(plant).step

    def watched(self, *args, **kwargs):
        if not seen:
            seen.update(_blas_threads_now())
        return step(self, *args, **kwargs)

    monkeypatch.setattr(type(plant), "step", watched)
    with threadpool_limits(limits=2):
        result = charge("cccv", plant, ChargingProblem.from_minutes(30, soc0=0.7))
    assert result.status == "ok"
    assert seen == {1}


def test_the_environment_record_names_every_package_and_recreates_it():
    record = provenance._environment_record()
    import clarabel
    import cvxpy

    assert record["distributions"]["numpy"] == np.__version__
    assert record["distributions"]["cvxpy"] == cvxpy.__version__
    assert record["distributions"]["clarabel"] == clarabel.__version__
    blas = [lib for lib in record["blas"] if lib["user_api"] == "blas"]  # (and OpenMP's)
    assert len(blas) >= 2 and all(lib["library"] and lib["version"] for lib in blas)
    text = provenance._constraints_text(record)
    pins = [line for line in text.splitlines() if not line.startswith("#")]
    assert f"numpy=={np.__version__}" in pins
    assert all("==" in line for line in pins)
    assert not any(line.startswith("agecharge-edu==") for line in pins)
    assert len(pins) == len(record["distributions"])
    assert "agecharge-edu" not in record["distributions"]
    from agecharge_edu import __version__

    assert record["package"]["version"] == __version__
    assert "/" not in json.dumps(record["blas"])  # no user's path


def test_provenance_is_written_whole_and_the_same_twice(tmp_path):
    first = [open(p, "rb").read() for p in provenance.write_provenance(tmp_path)]
    second = [open(p, "rb").read() for p in provenance.write_provenance(tmp_path)]
    assert first == second
    assert json.loads(first[0])["python"]["version"]
    assert sorted(os.listdir(tmp_path)) == ["constraints.txt", "environment.json"]


#: A small sweep, in a fresh process: the runner's rows as a CSV, without wall times.
SWEEP = """
import sys
import pandas as pd
from agecharge_edu.studies.sweep import Case, run_cases
cases = [
    Case("cccv", "i_min=0", 67.0, None, 100),
    Case("mscc", "i_min=0", 67.0, None, 100),
    Case("offline-surrogate", "i_min=0", 67.0, None, 100),
    Case("closed-loop", "i_min=0", 67.0, 0.999, 100),
]
rows = run_cases(cases, jobs=int(sys.argv[1]), cache_dir=sys.argv[2], progress=False)
pd.DataFrame(rows).drop(columns="wall_time_s").to_csv(sys.argv[3], index=False)
"""


@pytest.mark.slow
def test_a_sweep_is_bit_identical_whatever_jobs_and_blas_threads(tmp_path, scheduled):
    """--jobs 1 with the BLAS left to its default against --jobs 2 with two BLAS threads
    asked for (``OPENBLAS_NUM_THREADS=2``): the same table to the last digit. The
    surrogate comes from the session's cache (``scheduled``), so both plan on it."""
    outputs = []
    for jobs, threads in ((1, None), (2, "2")):
        env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
        env.pop("AGECHARGE_BLAS_THREADS", None)
        if threads is not None:
            env["OPENBLAS_NUM_THREADS"] = threads
        out = tmp_path / f"jobs{jobs}.csv"
        subprocess.run(
            [sys.executable, "-c", SWEEP, str(jobs), str(tmp_path / f"sweep{jobs}"), str(out)],
            check=True,
            env=env,
            timeout=600,
        )
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]
    table = pd.read_csv(tmp_path / "jobs1.csv")
    assert list(table["status"]) == ["ok"] * 4


ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
KEYS = ["strategy", "scenario", "t_final_min", "gamma", "observer", "surrogate"]


@pytest.mark.parametrize("name", ["pareto.csv", "charges-67min.csv"])
def test_the_committed_quick_reference_is_the_full_run_on_their_shared_cases(name):
    """figures/quick/ and figures/ come from one environment (their constraints are the
    same file), so every case both hold has the same numbers to the last bit."""
    assert (ROOT / "figures/quick/constraints.txt").read_text() == (
        ROOT / "figures/constraints.txt"
    ).read_text()
    full, quick = pd.read_csv(ROOT / "figures" / name), pd.read_csv(ROOT / "figures/quick" / name)
    both = full.merge(quick, on=KEYS, suffixes=("_full", "_quick"), validate="one_to_one")
    assert len(both) >= 10
    for column in ("q_loss_Ah", "q_loss_at_target_Ah", "final_soc", "charge_time_min"):
        full_values, quick_values = both[f"{column}_full"], both[f"{column}_quick"]
        assert np.array_equal(full_values, quick_values, equal_nan=True), column
    assert (both["status_full"] == both["status_quick"]).all()


COMPARE = ROOT / "benchmarks" / "compare_pareto.py"


def _compare_script(old, new, *options) -> subprocess.CompletedProcess:
    """``benchmarks/compare_pareto.py`` run as a user runs it, in a new interpreter."""
    args = [sys.executable, str(COMPARE), *options, str(old), str(new)]
    return subprocess.run(args, capture_output=True, text=True, timeout=120)


def _compare(old, new, *options) -> subprocess.CompletedProcess:
    """The same script's ``main`` in this process: its exit code (argparse's errors
    included), what it prints and what it writes to stderr."""
    import contextlib
    import importlib.util
    import io

    spec = importlib.util.spec_from_file_location("compare_pareto", COMPARE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = module.main([*options, str(old), str(new)])
        except SystemExit as exc:  # parser.error: exit code 2, the message on stderr
            code = exc.code
    return subprocess.CompletedProcess(["compare_pareto.py"], code, out.getvalue(), err.getvalue())


def test_the_comparison_tells_identity_from_drift_and_drift_from_a_change(tmp_path):
    reference = ROOT / "figures/quick/pareto.csv"
    table = pd.read_csv(reference)
    identical = _compare_script(reference, reference, "--tolerance", "0")
    assert identical.returncode == 0 and "identical, wall times aside" in identical.stdout
    assert _compare(reference, reference, "--tolerance", "0").stdout == identical.stdout
    for factor, default_agrees in ((1 + 1e-4, True), (1 + 2e-3, False)):
        moved = table.copy()
        moved.loc[3, "q_loss_at_target_Ah"] *= factor
        moved["wall_time_s"] = 0.0  # wall times never count
        path = tmp_path / f"moved-{factor}.csv"
        moved.to_csv(path, index=False)
        exact = _compare(reference, path, "--tolerance", "0")
        assert exact.returncode == 1 and "NOT identical: 1 cells" in exact.stdout
        default = _compare(reference, path)
        assert (default.returncode == 0) is default_agrees, default.stdout
    subset = tmp_path / "subset.csv"
    table.iloc[:5].to_csv(subset, index=False)
    assert _compare(reference, subset, "--shared", "--tolerance", "0").returncode == 0
    refused = _compare(reference, reference, "--tolerance", "-1")
    assert refused.returncode == 2 and "--tolerance must be >= 0" in refused.stderr
    other = table.assign(t_final_min=table["t_final_min"] + 1000.0)  # no case in common
    other.to_csv(tmp_path / "other.csv", index=False)
    refused = _compare(reference, tmp_path / "other.csv", "--shared")
    assert refused.returncode == 2 and "share no case" in refused.stderr
    refused = _compare(reference, subset)  # a subset without --shared
    assert refused.returncode == 2 and "--shared compares those" in refused.stderr


def test_a_saved_figure_names_no_software_and_is_the_same_file_twice(tmp_path):
    """matplotlib writes its version into a PNG by default: the same pixels from another
    matplotlib would then be another file."""
    from PIL import Image

    from agecharge_edu import plotting

    paths = []
    for name in ("a.png", "b.png"):
        fig = plotting.pyplot().figure(figsize=(2, 2))
        fig.gca().plot([0, 1], [0, 1])
        paths.append(plotting.save(fig, tmp_path / name))
    assert open(paths[0], "rb").read() == open(paths[1], "rb").read()
    assert "Software" not in Image.open(paths[0]).info
