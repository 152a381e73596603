"""Lecture 03's exercises: the surrogates' analysis."""

from __future__ import annotations

import functools

import numpy as np

from agecharge_edu.course.exercise_sets._shared import plant
from agecharge_edu.course.exercise_sets.base import Discussion, Exercise

#: Poles closer to 1 than this are the SOC integrator and the conserved amounts.
_AT_ONE = 1e-6


@functools.lru_cache(maxsize=4)
def _modes(soc):
    """Poles and residues ``(C v_i)(w_i^T b)`` of the DFN's linearisation at ``soc``."""
    sys = plant().linearize(soc)
    A, b, C = np.asarray(sys.A), np.asarray(sys.B)[:, 0], np.asarray(sys.C)
    lam, V = np.linalg.eig(A)
    return lam.real, ((C @ V) * np.linalg.solve(V, b)).real, np.asarray(sys.D)[:, 0], sys


def _ref_03_1():
    lam, residues, d, sys = _modes(0.2)
    k = list(sys.output_labels).index("ce0")
    keep = lam < 1.0 - _AT_ONE
    return float(np.sum(residues[k, keep] / (1.0 - lam[keep])) + d[k])


def _ref_03_2():
    lam, _, _, _ = _modes(0.8)
    slowest = lam[lam < 1.0 - _AT_ONE].max()
    return float(1.0 - slowest**3600)


def _ref_03_4():
    from scipy.optimize import brentq

    mu_2 = brentq(lambda mu: np.sin(mu) - mu * np.cos(mu), 2.0 * np.pi, 2.5 * np.pi)
    neg = plant().cell.negative
    return float(neg.particle_radius_m**2 / (mu_2**2 * neg.diffusivity_m2_s))


#: The lecture's exercises, in order.
EXERCISES = [
    Exercise(
        "03.1",
        "Predict first: does the ce0 channel of the DFN's linearisation have a finite DC "
        "gain, although the DFN has a pole at 1 (the SOC integrator)? Then compute the "
        "value a 1 A step of the linearisation at SOC 0.2 settles to in ce0 (per ampere).",
        "1/A",
        _ref_03_1,
        rel=0.02,
        hint="sum the modes' first-order terms r_i / (1 - lambda_i) without the poles at 1 "
        "(their residue in ce0 is zero), or run control.forced_response long enough that "
        "ce0 stops moving (the slowest mode at SOC 0.2 is in the poles table)",
        worked="At z = 1 the modal sum gives H(1) = d + sum_i r_i / (1 - lambda_i). The three "
        "poles at 1 (the SOC integrator, the lithium in the solid, the salt in the "
        "electrolyte) have no residue in ce0: a rest state's electrolyte is uniform at "
        "every SOC, so moving along the integrator does not change ce0. Dropped, the rest "
        "of the sum is finite. A step run for 5000 s or more (a few of the slowest "
        "time constants at SOC 0.2) gives the same number: the electrolyte's steady "
        "concentration drop at x = 0 for a 1 A charge.",
    ),
    Exercise(
        "03.2",
        "Predict then verify: the DFN's slowest mode at SOC 0.8 (besides the three poles "
        "at 1) is in the poles table. What fraction of its final value does its step "
        "response reach in one hour? Predict before computing whether a one-hour charge "
        "can tell that mode from an integrator.",
        "-",
        _ref_03_2,
        rel=0.02,
        hint="a discrete pole lambda reaches 1 - lambda^k of its final value after k steps; "
        "for k much smaller than its time constant that is about k / tau",
        worked="A pole lambda = exp(-dt / tau) contributes a step response proportional to "
        "1 - lambda^k. With tau several hundred thousand seconds, after k = 3600 steps "
        "this is about 3600 / tau: about one percent, and the response is still a "
        "straight line in time, which is what an integrator gives. Over a charge the "
        "mode cannot be told from an integrator, so a model identified on charges "
        "(the ARX) cannot pin its time constant: one reason its slowest pole is no "
        "physical mode.",
    ),
    Discussion(
        "03.3",
        "The DFN's voltage channel has an infinite DC gain, its ce0 channel a finite one "
        "(exercise 03.1), and the ce0 gain is the same at SOC 0.2, 0.5 and 0.8. Why?",
        "A constant charging current adds lithium to the negative electrode at a constant "
        "rate forever: the SOC ramps, the open-circuit voltage follows it, so the "
        "voltage grows without bound. That is the pole at 1 with a residue dOCV/ds times "
        "ds/dI in the voltage. The electrolyte does not accumulate anything: at steady "
        "state lithium enters it in one electrode as fast as it leaves in the other, so "
        "its concentration profile settles to the steady solution of the transport "
        "equation, and the integrator's residue in ce0 is zero (a rest state's "
        "electrolyte is uniform at every SOC). The gain is SOC independent because at DC "
        "every particle must take the same share of the current: if one charged faster "
        "than its neighbours its surface OCV would drift away from theirs without "
        "bound, which the steady state does not allow. With a uniform pore-wall flux the "
        "electrolyte's steady profile depends only on transport (D_e, t+, porosity, "
        "thicknesses), not on the kinetics or the SOC. The SOC-dependent slow modes only "
        "set how long ce0 takes to get there.",
    ),
    Exercise(
        "03.4",
        "Derive, then check. The negative particle's second-slowest diffusion mode: between "
        "which two multiples of pi / 2 does the second positive root mu_2 of tan(mu) = mu "
        "lie, and what is the time constant R_n^2 / (mu_2^2 D_n) of that mode? Predict "
        "first in which decade of the DFN's poles table it falls.",
        "s",
        _ref_03_4,
        rel=0.02,
        hint="tan(mu) = mu is sin(mu) - mu cos(mu) = 0; find the next interval after "
        "(pi, 3 pi / 2) where that function changes sign and use brentq as section 1 does; "
        "R_n and D_n are plant.cell.negative.particle_radius_m and .diffusivity_m2_s",
        worked="Write tan(mu) = mu as f(mu) = sin(mu) - mu cos(mu) = 0, smooth everywhere. "
        "Between the poles of tan, f changes sign once per branch: f(2 pi) = -2 pi < 0 and "
        "f(5 pi / 2) = 1 > 0, so mu_2 lies in (2 pi, 5 pi / 2), just below 5 pi / 2 "
        "(tan grows to meet the line mu there). Solve f = 0 on that interval (brentq). "
        "The mode decays as exp(-mu_2^2 D_n t / R_n^2), so its time constant is "
        "R_n^2 / (mu_2^2 D_n): R_n^2 / D_n (section 1 prints it) divided by mu_2^2, "
        "about three times mu_1^2, so about a third of the slowest particle mode's time "
        "constant, in the 10-100 s decade. The particle's modes form a ladder "
        "mu_k ~ (k + 1/2) pi falling off as 1/k^2: none of them is near the ARX's "
        "slowest pole.",
    ),
]
