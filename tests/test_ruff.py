"""The code base is ruff clean and formatted, and the pre-commit hooks check what the
suite checks (the brief's definition of done; CONTRIBUTING.md)."""

import importlib.util
import json
import pathlib
import subprocess
import sys

import yaml

ROOT = pathlib.Path(__file__).parents[1]


def _ruff(*args):
    # ruff is in the test and dev extras; run the one installed next to this interpreter
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, str(ROOT)], capture_output=True, text=True
    )


def test_ruff_check_is_clean():
    done = _ruff("check")
    assert done.returncode == 0, done.stdout + done.stderr


def test_ruff_format_leaves_every_file_as_it_is():
    done = _ruff("format", "--check")
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_pre_commit_hooks_run_ruff_and_the_notebook_check():
    config = yaml.safe_load((ROOT / ".pre-commit-config.yaml").read_text())
    hooks = {h["id"]: h for repo in config["repos"] for h in repo["hooks"]}
    assert hooks["ruff-check"]["entry"].startswith("ruff check")
    assert hooks["ruff-format"]["entry"] == "ruff format"
    script = hooks["strip-notebook-outputs"]["entry"].split()[-1]
    assert (ROOT / script).is_file()


def _strip_outputs():
    spec = importlib.util.spec_from_file_location("strip_outputs", ROOT / ".ci/strip_outputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_notebook_hook_strips_outputs_and_leaves_a_clean_lecture_byte_for_byte(tmp_path):
    strip = _strip_outputs().strip
    lecture = sorted((ROOT / "lectures").glob("01-*.ipynb"))[0]
    clean = tmp_path / "clean.ipynb"
    clean.write_bytes(lecture.read_bytes())
    assert not strip(clean)
    assert clean.read_bytes() == lecture.read_bytes()

    nb = json.loads(lecture.read_text())
    code = next(c for c in nb["cells"] if c["cell_type"] == "code")
    code["outputs"] = [{"output_type": "stream", "name": "stdout", "text": ["1\n"]}]
    code["execution_count"] = 3
    dirty = tmp_path / "dirty.ipynb"
    dirty.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")
    assert strip(dirty)
    assert dirty.read_bytes() == lecture.read_bytes()
