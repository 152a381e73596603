"""The public API is documented (numpydoc sections where there are parameters)."""

import importlib
import inspect
import pkgutil

import pytest

import agecharge_edu
from agecharge_edu.charging import protocols
from agecharge_edu.course import exercises, explorer, site
from agecharge_edu.plant import ageing, dfn
from agecharge_edu.studies import discretisation, lifetime, robustness

#: Every module of the package (a new module is checked without being listed here).
MODULES = [agecharge_edu] + [
    importlib.import_module(info.name)
    for info in pkgutil.walk_packages(agecharge_edu.__path__, "agecharge_edu.")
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
        discretisation.mesh_study,
        explorer.Explorer.update,
        site.build_course,
        lifetime.project_lifetime,
        robustness.study,
        robustness.cases,
        robustness.charge_case,
        exercises.check,
        ageing.aged_cell,
        ageing.cell_at_temperature,
    ],
)
def test_numpydoc_sections(func):
    doc = inspect.getdoc(func)
    assert "Parameters\n----------" in doc and "Returns\n-------" in doc
