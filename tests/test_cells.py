"""The Chen2020 cell against PyBaMM's own parameter set, value by value."""

import dataclasses

import numpy as np
import pytest

from agecharge_edu.plant import cells
from agecharge_edu.plant.cells import SideReaction, chen2020

pybamm = pytest.importorskip("pybamm")
pytestmark = pytest.mark.pybamm


@pytest.fixture(scope="module")
def pv():
    return pybamm.ParameterValues("Chen2020")


SCALARS = [
    ("negative.thickness_m", "Negative electrode thickness [m]"),
    ("negative.porosity", "Negative electrode porosity"),
    ("negative.active_fraction", "Negative electrode active material volume fraction"),
    ("negative.bruggeman_electrolyte", "Negative electrode Bruggeman coefficient (electrolyte)"),
    ("negative.bruggeman_electrode", "Negative electrode Bruggeman coefficient (electrode)"),
    ("negative.particle_radius_m", "Negative particle radius [m]"),
    ("negative.c_max_mol_m3", "Maximum concentration in negative electrode [mol.m-3]"),
    ("negative.diffusivity_m2_s", "Negative particle diffusivity [m2.s-1]"),
    ("negative.conductivity_S_m", "Negative electrode conductivity [S.m-1]"),
    ("negative.c_init_mol_m3", "Initial concentration in negative electrode [mol.m-3]"),
    ("separator.thickness_m", "Separator thickness [m]"),
    ("separator.porosity", "Separator porosity"),
    ("separator.bruggeman_electrolyte", "Separator Bruggeman coefficient (electrolyte)"),
    ("positive.thickness_m", "Positive electrode thickness [m]"),
    ("positive.porosity", "Positive electrode porosity"),
    ("positive.active_fraction", "Positive electrode active material volume fraction"),
    ("positive.bruggeman_electrolyte", "Positive electrode Bruggeman coefficient (electrolyte)"),
    ("positive.bruggeman_electrode", "Positive electrode Bruggeman coefficient (electrode)"),
    ("positive.particle_radius_m", "Positive particle radius [m]"),
    ("positive.c_max_mol_m3", "Maximum concentration in positive electrode [mol.m-3]"),
    ("positive.diffusivity_m2_s", "Positive particle diffusivity [m2.s-1]"),
    ("positive.conductivity_S_m", "Positive electrode conductivity [S.m-1]"),
    ("positive.c_init_mol_m3", "Initial concentration in positive electrode [mol.m-3]"),
    ("electrolyte.c0_mol_m3", "Initial concentration in electrolyte [mol.m-3]"),
    ("electrolyte.transference_number", "Cation transference number"),
    ("temperature_K", "Reference temperature [K]"),
    ("v_min_V", "Lower voltage cut-off [V]"),
    ("v_max_V", "Upper voltage cut-off [V]"),
    ("nominal_capacity_Ah", "Nominal cell capacity [A.h]"),
    ("side_reaction.U2_V", "SEI open-circuit potential [V]"),
]


def _get(obj, dotted):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize(("field", "name"), SCALARS)
def test_scalar_matches_pybamm(pv, field, name):
    assert _get(chen2020(), field) == pytest.approx(pv[name], rel=1e-12)


def test_area_and_side_reaction(pv):
    cell = chen2020()
    area = pv["Electrode height [m]"] * pv["Electrode width [m]"]
    assert cell.electrode_area_m2 == pytest.approx(area, rel=1e-12)
    side = cell.side_reaction
    # i02 is PyBaMM's exchange current scaled by 1e-3, R_f its resistivity
    # times its initial thickness, 2 alpha_c2 = 1 the asymmetric transfer coefficient
    assert side.i02_A_m2 == pytest.approx(
        1e-3 * pv["SEI reaction exchange current density [A.m-2]"]
    )
    assert side.R_f_Ohm_m2 == pytest.approx(
        pv["SEI resistivity [Ohm.m]"] * pv["Initial SEI thickness [m]"]
    )
    assert 2 * side.alpha_c2 == 1.0


def _pybamm_function(pv, name, *args):
    value = pv[name](*args)
    return float(value.evaluate() if hasattr(value, "evaluate") else value)


@pytest.mark.parametrize("sto", [0.05, 0.2, 0.5, 0.8, 0.95])
def test_ocps_match_pybamm(pv, sto):
    cell = chen2020()
    assert float(cell.negative.ocp(sto)) == pytest.approx(
        _pybamm_function(pv, "Negative electrode OCP [V]", sto), rel=1e-12
    )
    assert float(cell.positive.ocp(sto)) == pytest.approx(
        _pybamm_function(pv, "Positive electrode OCP [V]", sto), rel=1e-12
    )


@pytest.mark.parametrize("c_e", [200.0, 1000.0, 1800.0])
def test_electrolyte_matches_pybamm(pv, c_e):
    el = chen2020().electrolyte
    T = 298.15
    assert float(el.diffusivity(c_e)) == pytest.approx(
        _pybamm_function(pv, "Electrolyte diffusivity [m2.s-1]", c_e, T), rel=1e-12
    )
    assert float(el.conductivity(c_e)) == pytest.approx(
        _pybamm_function(pv, "Electrolyte conductivity [S.m-1]", c_e, T), rel=1e-12
    )


@pytest.mark.parametrize(("c_e", "c_ss"), [(500.0, 5000.0), (1000.0, 20000.0), (1500.0, 30000.0)])
def test_exchange_current_matches_pybamm(pv, c_e, c_ss):
    cell = chen2020()
    for el, side in ((cell.negative, "Negative"), (cell.positive, "Positive")):
        c_ss_here = min(c_ss, 0.9 * el.c_max_mol_m3)
        ours = el.rate_constant * np.sqrt(c_e * c_ss_here * (el.c_max_mol_m3 - c_ss_here))
        theirs = _pybamm_function(
            pv,
            f"{side} electrode exchange-current density [A.m-2]",
            c_e,
            c_ss_here,
            el.c_max_mol_m3,
            298.15,
        )
        assert ours == pytest.approx(theirs, rel=1e-12)


@pytest.mark.parametrize(
    ("fn", "dfn_", "points"),
    [
        (cells.graphite_ocp_chen2020, cells.graphite_docp_chen2020, [0.03, 0.2, 0.6, 0.65]),
        (cells.nmc_ocp_chen2020, cells.nmc_docp_chen2020, [0.3, 0.5, 0.8]),
        (
            cells.electrolyte_diffusivity_nyman2008,
            cells.electrolyte_ddiffusivity_nyman2008,
            [300, 1000, 2000],
        ),
        (
            cells.electrolyte_conductivity_nyman2008,
            cells.electrolyte_dconductivity_nyman2008,
            [300, 1000, 2000],
        ),
    ],
)
def test_derivatives_match_finite_differences(fn, dfn_, points):
    for x in points:
        h = 1e-6 * max(1.0, abs(x))
        fd = (fn(x + h) - fn(x - h)) / (2 * h)
        assert float(dfn_(x)) == pytest.approx(float(fd), rel=1e-6)


def test_soc_window_matches_pybamm_initial_state(pv):
    """PyBaMM's set_initial_state(0.2) gives these stoichiometries (0.2032, 0.7359)."""
    x, y = chen2020().window.stoichiometries(0.2)
    pv = pv.copy()
    pv.set_initial_state(0.2)
    assert x == pytest.approx(
        pv["Initial concentration in negative electrode [mol.m-3]"] / 33133.0, rel=1e-6
    )
    assert y == pytest.approx(
        pv["Initial concentration in positive electrode [mol.m-3]"] / 63104.0, rel=1e-6
    )
    assert x == pytest.approx(0.2032, abs=1e-4)
    assert y == pytest.approx(0.7359, abs=1e-4)
    cell = chen2020()
    assert cell.ocv(0.0) == pytest.approx(2.5, abs=1e-9)
    assert cell.ocv(1.0) == pytest.approx(4.2, abs=1e-9)


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        ("negative", dict(porosity=1.2), "porosity"),
        ("negative", dict(particle_radius_m=-1.0), "particle_radius_m"),
        ("positive", dict(c_init_mol_m3=1e6), "c_init_mol_m3"),
        ("positive", dict(porosity=0.5, active_fraction=0.6), "porosity + active_fraction"),
        ("separator", dict(porosity=0.0), "porosity"),
        ("electrolyte", dict(transference_number=1.5), "transference_number"),
    ],
)
def test_non_physical_values_name_the_field(path, value, field):
    cell = chen2020()
    with pytest.raises(ValueError, match=field.replace("+", r"\+")):
        dataclasses.replace(getattr(cell, path), **value)


def test_non_physical_cell_fields():
    cell = chen2020()
    with pytest.raises(ValueError, match="v_max_V"):
        dataclasses.replace(cell, v_max_V=2.0)
    with pytest.raises(ValueError, match="electrode_area_m2"):
        dataclasses.replace(cell, electrode_area_m2=0.0)
    with pytest.raises(ValueError, match="i02_A_m2"):
        SideReaction(i02_A_m2=-1.0)
    with pytest.raises(ValueError, match="alpha_c2"):
        SideReaction(alpha_c2=0.0)
