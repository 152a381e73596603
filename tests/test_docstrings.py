"""The public API is documented (numpydoc sections where there are parameters)."""

import inspect

import pytest

import agecharge_edu
from agecharge_edu import (
    ageing,
    analysis,
    arx,
    cells,
    course,
    dfn,
    estimation,
    exercises,
    experiments,
    explore,
    lifetime,
    mesh,
    metrics,
    mpc,
    observer,
    ocp_reference,
    offline_dfn,
    plotting,
    protocols,
    reference,
    reproduce,
    studies,
    surrogate,
    sweep,
    validation,
)
from agecharge_edu.experiments import robustness

MODULES = [
    agecharge_edu,
    ageing,
    analysis,
    arx,
    cells,
    course,
    dfn,
    estimation,
    exercises,
    experiments,
    explore,
    lifetime,
    mesh,
    metrics,
    mpc,
    observer,
    ocp_reference,
    offline_dfn,
    plotting,
    protocols,
    reference,
    reproduce,
    studies,
    surrogate,
    robustness,
    sweep,
    validation,
]


def _public(module):
    for name in getattr(module, "__all__", []):
        obj = getattr(module, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            yield f"{module.__name__}.{name}", obj


ITEMS = dict(item for module in MODULES for item in _public(module))


@pytest.mark.parametrize("name", sorted(ITEMS))
def test_has_docstring(name):
    doc = inspect.getdoc(ITEMS[name])
    assert doc and len(doc) > 20, f"{name} lacks a docstring"


@pytest.mark.parametrize("name", sorted(n for n, o in ITEMS.items() if inspect.isclass(o)))
def test_public_methods_documented(name):
    for attr, member in inspect.getmembers(ITEMS[name], inspect.isfunction):
        if not attr.startswith("_"):
            assert inspect.getdoc(member), f"{name}.{attr} lacks a docstring"


@pytest.mark.parametrize(
    "func",
    [
        dfn.DFN.step,
        dfn.DFN.step_voltage,
        dfn.DFN.simulate,
        dfn.DFN.initial_state,
        protocols.cccv_for_time,
        reference.pybamm_simulation,
        studies.mesh_study,
        explore.Explorer.update,
        course.build_course,
        lifetime.project_lifetime,
        robustness.mismatch_study,
        robustness.sensor_study,
        robustness.initial_soc_study,
        exercises.check,
        ageing.aged_cell,
        ageing.cell_at_temperature,
    ],
)
def test_numpydoc_sections(func):
    doc = inspect.getdoc(func)
    assert "Parameters\n----------" in doc and "Returns\n-------" in doc
