"""The thermal plant against PyBaMM's lumped thermal DFN (issue 32's goals).

``DFN(thermal=LumpedThermal(...))`` against PyBaMM's DFN with ``{"thermal": "lumped"}``
(``references.pybamm.run_pybamm(..., thermal=...)``: the same Chen2020 cell, side
reaction, thermal values and Arrhenius-scaled transport) on two profiles, a 1.5C CC
charge (7.5 A for 1500 s from SOC 0.1) and the dynamic profile with rests
(``studies.discretisation.dynamic_profile()``, from SOC 0.2), at ambient 10 and 25 °C
and h = 10 (PyBaMM Chen2020's natural convection) and 50 W/(m^2 K) (forced air). The
settings keep the cell inside the property functions' 263.15-333.15 K: the warmest
case, the CC charge at 25 °C with h = 10, peaks near 51 °C; at 40 °C ambient it would
pass 60 °C.

Printed: the goals' measures (voltage RMSE, temperature RMSE from sample 1 on, as
``references.pybamm.thermal_agreement`` compares; the peaks; the final Q_l's error)
at PyBaMM's mesh (the plant's mesh = PyBaMM's) and, a second block, the plant at its
reduced default mesh against the same PyBaMM runs; the heat by source at the end of
the CC charge, ours (``DFN.heat_sources``) against PyBaMM's; the wall time of each run
(ours: building the plant and ``simulate``; PyBaMM: building, discretising and solving).

With ``--diagnose``, where the differences come from: the heat by source in the first
100 s of the CC charge (after a current step the plant's mixing heat leads PyBaMM's:
the two take the particle's surface concentration differently, the plant from the
boundary flux, PyBaMM by linear extrapolation of the last two shells); the plant run
along PyBaMM's own temperature (the part of the Q_l error the temperature explains);
and the 10 °C cases on finer common meshes (the differences are discretisation: they
shrink as both models converge).

    python benchmarks/thermal_pybamm.py [--diagnose]
"""

import argparse
import dataclasses
import time

import numpy as np

from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH, Mesh
from agecharge_edu.plant.thermal import LumpedThermal
from agecharge_edu.references.pybamm import (
    PYBAMM_HEAT_SOURCES,
    build_pybamm_simulation,
    run_pybamm,
    thermal_agreement,
)
from agecharge_edu.studies.discretisation import dynamic_profile

#: ``{name: (current [A] per 1-s step, initial SOC)}``.
PROFILES = {"cc-1.5C": (np.full(1500, 7.5), 0.1), "dynamic": (dynamic_profile(), 0.2)}
#: ``(ambient [K], h [W/(m^2 K)])``.
SETTINGS = [(283.15, 10.0), (283.15, 50.0), (298.15, 10.0), (298.15, 50.0)]
#: A finer mesh common to both models (``--diagnose``): every goal met on it.
FINE_MESH = Mesh(40, 20, 40, 40, 40)
#: The goals: voltage RMSE [V], temperature RMSE [K], |peak difference| [K], |Q_l error|.
GOALS = (5e-3, 0.3, 0.5, 0.02)


def _timed(run, *args, **kwargs):
    start = time.perf_counter()
    out = run(*args, **kwargs)
    return out, time.perf_counter() - start


def _ours(mesh, thermal, current, soc0):
    return DFN(mesh=mesh, thermal=thermal).simulate(current, soc0=soc0)


def _runs():
    """PyBaMM's runs and ours at both meshes, with their wall times."""
    runs = []
    for ambient, h in SETTINGS:
        thermal = LumpedThermal(ambient_K=ambient, h_W_m2K=h)
        for name, (current, soc0) in PROFILES.items():
            ref, t_ref = _timed(run_pybamm, current, soc0=soc0, thermal=thermal)
            row = dict(profile=name, ambient=ambient, h=h, ref=ref, t_ref=t_ref)
            for label, mesh in (("pybamm_mesh", PYBAMM_MESH), ("default_mesh", DEFAULT_MESH)):
                ours, t_ours = _timed(_ours, mesh, thermal, current, soc0)
                row[label], row["t_" + label] = ours, t_ours
            runs.append(row)
    return runs


def _table(runs, mesh_key):
    print(
        f"{'profile':9s} {'T_amb':>6s} {'h':>4s} {'V rmse':>7s} {'T rmse':>7s} "
        f"{'peak ours':>9s} {'PyBaMM':>7s} {'diff':>6s} {'Q_l err':>8s}  goals"
    )
    print(
        f"{'':9s} {'[°C]':>6s} {'':>4s} {'[mV]':>7s} {'[K]':>7s} {'[°C]':>9s} {'[°C]':>7s} "
        f"{'[K]':>6s} {'[%]':>8s}"
    )
    for row in runs:
        a = thermal_agreement(row[mesh_key], row["ref"])
        met = (
            a.voltage_rmse_V <= GOALS[0],
            a.temperature_rmse_K <= GOALS[1],
            abs(a.peak_difference_K) <= GOALS[2],
            abs(a.q_loss_error) <= GOALS[3],
        )
        flags = "".join("." if ok else "x" for ok in met)
        print(
            f"{row['profile']:9s} {row['ambient'] - 273.15:6.0f} {row['h']:4.0f} "
            f"{1e3 * a.voltage_rmse_V:7.2f} {a.temperature_rmse_K:7.3f} "
            f"{a.peak_K - 273.15:9.2f} {a.peak_reference_K - 273.15:7.2f} "
            f"{a.peak_difference_K:+6.3f} {100 * a.q_loss_error:+8.2f}  {flags}"
        )


def _heat_at_end_of_cc(ambient, h):
    """The heat by source [W] after the CC charge's last step: ours and PyBaMM's."""
    current, soc0 = PROFILES["cc-1.5C"]
    thermal = LumpedThermal(ambient_K=ambient, h_W_m2K=h)
    plant = DFN(mesh=PYBAMM_MESH, thermal=thermal)
    start = plant.simulate(current[:-1], soc0=soc0).final_state
    new, _ = plant.step(start, float(current[-1]))
    ours = plant.heat_of(start, new)
    sim = build_pybamm_simulation(soc0=soc0, thermal=thermal)
    n = current.size
    sim.step(
        dt=float(n),
        t_interp=np.linspace(0.0, n, n + 1),
        inputs={"Current function [A]": -float(current[-1])},
    )
    sol = sim.solution
    print(
        f"\nheat at the end of the 1.5C CC charge (t = {n} s), ambient "
        f"{ambient - 273.15:.0f} °C, h = {h:.0f}, PyBaMM's mesh [W]:"
    )
    print(f"{'source':42s} {'ours':>8s} {'PyBaMM':>8s} {'diff':>8s}")
    total_ref = 0.0
    for name, fields in PYBAMM_HEAT_SOURCES.items():
        q = sum(getattr(ours, f) for f in fields)
        q_ref = float(sol[name].entries[-1])
        total_ref += q_ref
        print(f"{name:42s} {q:8.4f} {q_ref:8.4f} {q - q_ref:+8.4f}")
    print(
        f"{'  of which ohmic, solid / electrolyte (ours)':42s} "
        f"{ours.ohmic_solid:8.4f} {ours.ohmic_electrolyte:8.4f}"
    )
    print(f"{'total':42s} {ours.total:8.4f} {total_ref:8.4f} {ours.total - total_ref:+8.4f}")
    print(
        f"{'cell temperature [°C]':42s} {new.temperature_K - 273.15:8.3f} "
        f"{float(sol['Volume-averaged cell temperature [K]'].entries[-1]) - 273.15:8.3f}"
    )


def _wall_times(runs):
    print("\nwall time of each run [s] (ours: DFN(...) and simulate; PyBaMM: build and solve)")
    print(
        f"{'profile':9s} {'T_amb':>6s} {'h':>4s} {'ours 20':>8s} {'ours 10':>8s} "
        f"{'PyBaMM':>8s} {'ratio 20':>9s} {'ratio 10':>9s}"
    )
    for row in runs:
        print(
            f"{row['profile']:9s} {row['ambient'] - 273.15:6.0f} {row['h']:4.0f} "
            f"{row['t_pybamm_mesh']:8.2f} {row['t_default_mesh']:8.2f} {row['t_ref']:8.2f} "
            f"{row['t_pybamm_mesh'] / row['t_ref']:9.3f} {row['t_default_mesh'] / row['t_ref']:9.3f}"
        )


def _early_heat(ambient=283.15, h=10.0, times=(1, 2, 5, 10, 20, 50, 100)):
    """The heat by source [W] in the first 100 s of the CC charge, ours and PyBaMM's."""
    current, soc0 = PROFILES["cc-1.5C"]
    thermal = LumpedThermal(ambient_K=ambient, h_W_m2K=h)
    plant = DFN(mesh=PYBAMM_MESH, thermal=thermal)
    sim = build_pybamm_simulation(soc0=soc0, thermal=thermal)
    n = max(times)
    sim.step(
        dt=float(n),
        t_interp=np.linspace(0.0, n, n + 1),
        inputs={"Current function [A]": -float(current[0])},
    )
    sol = sim.solution
    print(
        f"\nthe first {n} s of the CC charge, ambient {ambient - 273.15:.0f} °C, h = {h:.0f}: "
        "heat [W] ours / PyBaMM, and the voltage [V]"
    )
    print(f"{'t [s]':>5s} {'ohmic':>15s} {'irreversible':>15s} {'mixing':>15s} {'voltage':>15s}")
    state = plant.initial_state(soc0)
    for k in range(1, n + 1):
        new, out = plant.step(state, float(current[0]))
        if k in times:
            q = plant.heat_of(state, new)
            ref = [float(sol[name].entries[k]) for name in PYBAMM_HEAT_SOURCES]
            print(
                f"{k:5d} {q.ohmic_solid + q.ohmic_electrolyte:7.4f}/{ref[0]:7.4f} "
                f"{q.reaction:7.4f}/{ref[1]:7.4f} {q.mixing:7.4f}/{ref[3]:7.4f} "
                f"{out.voltage:7.4f}/{float(sol['Voltage [V]'].entries[k]):7.4f}"
            )
        state = new


def _along_pybamms_temperature(runs):
    """Q_l's error with the plant stepped at PyBaMM's temperature (T_k held over each step)."""
    print("\nQ_l error [%] with the plant's own temperature and along PyBaMM's (PyBaMM's mesh)")
    for row in runs:
        current, soc0 = PROFILES[row["profile"]]
        plant = DFN(
            mesh=PYBAMM_MESH, thermal=LumpedThermal(ambient_K=row["ambient"], h_W_m2K=row["h"])
        )
        state, ref = plant.initial_state(soc0), row["ref"]
        for k, value in enumerate(current):
            state = dataclasses.replace(state, temperature_K=float(ref.temperature_K[k]))
            state, _ = plant.step(state, float(value))
        own = thermal_agreement(row["pybamm_mesh"], ref).q_loss_error
        along = state.q_loss_Ah / ref.q_loss[-1] - 1.0
        print(
            f"{row['profile']:9s} {row['ambient'] - 273.15:4.0f} °C h {row['h']:3.0f}: "
            f"own {100 * own:+6.2f}, along PyBaMM's {100 * along:+6.2f}"
        )


def _finer_meshes():
    """The 10 °C cases with both models on finer common meshes."""
    print("\nthe 10 °C cases with the plant and PyBaMM on the same finer mesh")
    for mesh in (PYBAMM_MESH, Mesh(20, 20, 20, 40, 40), FINE_MESH):
        for name, h in (("cc-1.5C", 50.0), ("dynamic", 10.0)):
            current, soc0 = PROFILES[name]
            thermal = LumpedThermal(ambient_K=283.15, h_W_m2K=h)
            ours = DFN(mesh=mesh, thermal=thermal).simulate(current, soc0=soc0)
            ref = run_pybamm(current, soc0=soc0, thermal=thermal, mesh=mesh)
            a = thermal_agreement(ours, ref)
            print(
                f"x {mesh.negative}/{mesh.separator}/{mesh.positive}, r {mesh.particle_negative}"
                f" {name:9s} h {h:3.0f}: V {1e3 * a.voltage_rmse_V:5.2f} mV, "
                f"T {a.temperature_rmse_K:.3f} K, Q_l {100 * a.q_loss_error:+6.2f} %"
            )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--diagnose", action="store_true", help="where the differences come from")
    args = ap.parse_args()
    DFN(mesh=DEFAULT_MESH, thermal=LumpedThermal()).simulate(np.full(5, 1.0))  # compile first
    runs = _runs()
    print("the plant at PyBaMM's mesh (20/20/20, r 20) against PyBaMM's lumped DFN there")
    print("goals (a dot met, x missed): V rmse <= 5 mV, T rmse <= 0.3 K, peak within 0.5 K,")
    print("Q_l within 2 %; RMSEs from sample 1 on (the states after each step)")
    _table(runs, "pybamm_mesh")
    print("\nthe plant at its reduced default mesh (10/5/10, r 10) against the same PyBaMM runs")
    _table(runs, "default_mesh")
    _heat_at_end_of_cc(283.15, 10.0)
    _heat_at_end_of_cc(298.15, 50.0)
    _wall_times(runs)
    if args.diagnose:
        _early_heat()
        _along_pybamms_temperature(runs)
        _finer_meshes()
