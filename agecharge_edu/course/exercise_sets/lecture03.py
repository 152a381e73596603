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
    ),
    Discussion(
        "03.3",
        "The DFN's voltage channel has an infinite DC gain, its ce0 channel a finite one "
        "(exercise 03.1), and the ce0 gain is the same at SOC 0.2, 0.5 and 0.8. Why?",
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
    ),
]
