# pre-commit hooks: `pip install -e ".[dev]" && pre-commit install`, then every commit
# runs them on its staged files (`pre-commit run --all-files` runs them on everything).
# They are local hooks that use the ruff of the `dev` extra, so they need no network
# and check exactly what the test suite checks (tests/test_ruff.py, tests/test_lectures.py).
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --fix --exit-non-zero-on-fix
        language: system
        types_or: [python, jupyter]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types_or: [python, jupyter]
      - id: strip-notebook-outputs
        name: notebooks without outputs
        entry: python .ci/strip_outputs.py
        language: system
        files: ^lectures/.*\.ipynb$
