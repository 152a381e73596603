"""Where the scheduled surrogate's voltage error on the held-out pulsed charge sits.

The surrogate issue's goal is a voltage RMSE of at most 3 mV on a dynamic profile used
for no fitting; on :func:`agecharge_edu.surrogate.model.pulse_profile` the scheduled model
misses it. This prints where the error is: how much of it falls within seconds of a
current change and in the rests, by SOC band, how deep the pulses deplete the
electrolyte, and whether the negative particle's surface explains it (the negative OCP
at the surrogate's ``sn_surf`` against the DFN's). With ``--correction`` it also
measures the structure's own fit error on its identification charges and tries a
least-squares voltage correction in the surrogate's predicted electrolyte
concentrations, fitted on those charges and judged on the held-out profiles.

    python benchmarks/pulse_error.py [--correction]
"""

import argparse

import numpy as np

from agecharge_edu.metrics import rmse
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.studies.discretisation import dynamic_profile
from agecharge_edu.surrogate.identification import identify
from agecharge_edu.surrogate.model import pulse_profile, validation_profile
from agecharge_edu.surrogate.scheduled import collect


def step_currents(current, n):
    """The current of the step that led to each of ``n`` trajectory samples (0 at t=0)."""
    return np.r_[0.0, current][:n]


def where(plant, surrogate):
    cell = plant.cell
    current = pulse_profile(plant)
    dfn = plant.simulate(current, soc0=0.2)
    pred = surrogate.simulate(current, soc0=0.2)
    err = pred.voltage - dfn.voltage
    i = step_currents(current, err.size)
    since = np.zeros(err.size, dtype=int)
    count = 10**6
    for t in range(err.size):
        count = 0 if t > 0 and i[t] != i[t - 1] else count + 1
        since[t] = count
    rest = i == 0.0
    total = np.sum(err**2)
    print(f"pulsed charge: voltage RMSE {1e3 * rmse(pred.voltage, dfn.voltage):.2f} mV")
    for lo, hi in ((0, 5), (6, 30), (31, None)):
        m = (since >= lo) if hi is None else (since >= lo) & (since <= hi)
        span = f"{lo}+ s" if hi is None else f"{lo}-{hi} s"
        print(
            f"  {span:7s} after a current change: {m.mean():.2f} of the time, "
            f"{np.sum(err[m] ** 2) / total:.2f} of the squared error"
        )
    print(
        f"  in the rests: {rest.mean():.2f} of the time, "
        f"{np.sum(err[rest] ** 2) / total:.2f} of the squared error; RMS by SOC band:"
    )
    for a in np.arange(0.2, 0.9, 0.1):
        m = rest & (dfn.soc >= a) & (dfn.soc < a + 0.1)
        if m.any():
            print(
                f"    SOC {a:.1f}-{a + 0.1:.1f}: {1e3 * np.sqrt(np.mean(err[m] ** 2)):.1f} mV"
                f" (ce0 down to {dfn.ce0[m].min():.2f})"
            )
    k = int(np.argmax(np.abs(err)))
    print(
        f"  largest error {1e3 * err[k]:+.1f} mV at t = {k} s (SOC {dfn.soc[k]:.3f}, current "
        f"{i[k]:.2f} A, sn_surf DFN {dfn.sn_surf[k]:.3f}, surrogate {pred.sn_surf[k]:.3f})"
    )
    d_un = -(cell.negative.ocp(pred.sn_surf) - cell.negative.ocp(dfn.sn_surf))
    print(
        f"  the negative OCP at the surrogate's sn_surf against the DFN's: "
        f"{1e3 * np.sqrt(np.mean(d_un**2)):.2f} mV RMS, correlation with the error "
        f"{np.corrcoef(err, d_un)[0, 1]:.2f}"
    )
    print(
        f"  electrolyte at the collectors: ce0 down to {dfn.ce0.min():.2f}, ceL up to "
        f"{dfn.ceL.max():.2f}; the surrogate's ce0 RMSE {rmse(pred.ce0, dfn.ce0):.4f}"
    )


def electrolyte_features(current, pred):
    i = step_currents(current, pred.voltage.size)
    c0, cl = pred.ce0, pred.ceL
    log_part = np.log(np.clip(cl, 1e-3, None) / np.clip(c0, 1e-3, None)) - (cl - c0)
    return np.column_stack(
        [i * (c0 - 1), i * (c0 - 1) ** 2, i * (cl - 1), i * (cl - 1) ** 2, (c0 - 1) ** 2,
         (cl - 1) ** 2, log_part]
    )  # fmt: skip


def correction(plant, surrogate):
    socs, currents, trajectories = collect(plant, surrogate.design, seed=0)
    features, residuals = [], []
    for s0, current, dfn in zip(socs, currents, trajectories, strict=True):
        pred = surrogate.simulate(current, soc0=s0)
        features.append(electrolyte_features(current, pred))
        residuals.append(dfn.voltage - pred.voltage)
    x, y = np.vstack(features), np.concatenate(residuals)
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    print(
        f"\nthe {len(currents)} identification charges: voltage RMSE "
        f"{1e3 * np.sqrt(np.mean(y**2)):.2f} mV, with the electrolyte correction fitted on "
        f"them {1e3 * np.sqrt(np.mean((y - x @ coef) ** 2)):.2f} mV; held out:"
    )
    for name, current in (
        ("validation", validation_profile(plant)),
        ("pulsed charge", pulse_profile(plant)),
        ("dynamic (discharge pulses)", dynamic_profile()),
    ):
        dfn = plant.simulate(current, soc0=0.2)
        pred = surrogate.simulate(current, soc0=0.2)
        before = dfn.voltage - pred.voltage
        after = before - electrolyte_features(current, pred) @ coef
        print(
            f"  {name:27s} {1e3 * np.sqrt(np.mean(before**2)):.2f} -> "
            f"{1e3 * np.sqrt(np.mean(after**2)):.2f} mV"
        )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--correction", action="store_true", help="also the correction study")
    args = ap.parse_args()
    plant = DFN()
    surrogate = identify(plant)
    where(plant, surrogate)
    if args.correction:
        correction(plant, surrogate)
