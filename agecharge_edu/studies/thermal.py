"""What the isothermal assumption hides: charges of the thermal DFN, judged on its own loss.

At each study point (charge time, ambient, cooling) the thermal plant
``DFN(thermal=LumpedThermal(ambient, h))`` is charged by:

- ``isothermal``: today's closed loop, which reads the temperature once, at the rest,
  and plans the whole charge on the surrogate blended there
  (``follow_temperature_K=None``);
- ``thermal``: the closed loop that follows the measured temperature (the observer and
  the planner on the blend at it, every 0.25 K) and keeps the temperature bound, its
  prediction the surrogate's heat model identified on this cooling, backed off by its
  validation error;
- ``offline-dfn``: the offline DFN optimum on the same thermal plant and bounds (its
  exact sensitivities cover the temperature);
- ``cccv`` and ``mscc``: the protocols, their currents solved for the charge time on the
  thermal plant.

Each is judged on the thermal DFN's own trajectory: its loss at the target SOC
(``ChargeResult.loss_at_target``, a short charge run on), the final SOC, and the largest
excursions past the voltage, plating and temperature bounds. The temperature bound
applies to every strategy's problem; the protocols do not read it (they are reported
against it).
"""

from __future__ import annotations

import time
from dataclasses import replace

from agecharge_edu.charging.problem import (
    ChargingProblem,
    InfeasibleProblemError,
    default_output_bounds,
)
from agecharge_edu.plant.trajectory import PlantError

__all__ = [
    "AMBIENTS_C",
    "BOUND_READERS",
    "COOLING",
    "STRATEGIES",
    "T_FINALS_MIN",
    "TEMPERATURE_MAX_C",
    "thermal_point",
    "thermal_study",
]

#: Charge times [min], ambients [°C] and coolings (heat-transfer coefficient [W/(m^2 K)])
#: of the study: natural convection (PyBaMM's Chen2020 value) and forced air.
T_FINALS_MIN = (60.0, 90.0, 120.0)
AMBIENTS_C = (10.0, 25.0, 40.0)
COOLING = {"poor": 10.0, "good": 50.0}
#: The temperature bound [°C].
TEMPERATURE_MAX_C = 45.0
#: The ways each point is charged.
STRATEGIES = ("isothermal", "thermal", "offline-dfn", "cccv", "mscc")


def _problem(t_final_min: float, bounded: bool, n_intervals: int) -> ChargingProblem:
    bounds = default_output_bounds()
    if bounded:
        bounds["temperature_K"] = (None, TEMPERATURE_MAX_C + 273.15)
    return ChargingProblem.from_minutes(t_final_min, n_intervals=n_intervals, output_bounds=bounds)


def _charge(strategy, plant, problem):
    from agecharge_edu.charging.strategies import charge

    if strategy == "isothermal":  # today's loop: the blend at the rest's temperature, no bound
        free = replace(problem, output_bounds=default_output_bounds())
        return charge("closed-loop", plant, free, follow_temperature_K=None)
    if strategy == "thermal":
        return charge("closed-loop", plant, problem)
    return charge(strategy, plant, problem)


def thermal_point(
    t_final_min: float,
    ambient_C: float,
    cooling: str,
    strategy: str,
    bounded: bool = True,
    n_intervals: int = 100,
) -> dict:
    """One charge of the study: its row.

    Parameters
    ----------
    t_final_min : float
        Charge time [min].
    ambient_C : float
        Ambient [°C], in -10..60.
    cooling : str
        A key of :data:`COOLING`.
    strategy : str
        One of :data:`STRATEGIES`.
    bounded : bool
        With the temperature bound :data:`TEMPERATURE_MAX_C`.
    n_intervals : int

    Returns
    -------
    dict
        The point, ``status``, ``final_soc``, ``q_loss_at_target_Ah`` (None: unreached),
        ``extension_s``, ``peak_temperature_C``, ``over_temperature_K``,
        ``over_voltage_mV``, ``plating_mV`` (how far ``eta2`` went below its bound),
        ``wall_time_s``; a charge the plant could not take (``PlantError``, e.g. a cell
        that passed 60 °C) or a protocol that cannot last the charge time has the status
        ``failed: <why>`` and no measures.
    """
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.plant.thermal import LumpedThermal

    if cooling not in COOLING:
        raise ValueError(f"cooling must be one of {tuple(COOLING)}, got {cooling!r}")
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    thermal = LumpedThermal(ambient_K=ambient_C + 273.15, h_W_m2K=COOLING[cooling])
    plant = DFN(thermal=thermal)
    problem = _problem(t_final_min, bounded, n_intervals)
    point = dict(
        t_final_min=float(t_final_min),
        ambient_C=float(ambient_C),
        cooling=cooling,
        h_W_m2K=COOLING[cooling],
        strategy=strategy,
        bounded=bool(bounded),
    )
    start = time.perf_counter()
    try:
        result = _charge(strategy, plant, problem)
    except (PlantError, InfeasibleProblemError) as exc:  # reported, not scored
        return {**point, "status": f"failed: {exc}", **dict.fromkeys(_MEASURES)}
    wall = time.perf_counter() - start
    at = result.loss_at_target(plant)
    traj = result.trajectory
    v_max = problem.output_bounds["voltage"][1]
    eta2_min = problem.output_bounds["eta2"][0]
    peak = float(traj.temperature_K.max())
    return dict(
        **point,
        status=str(result.status),
        final_soc=float(result.final_soc),
        q_loss_Ah=float(result.q_loss_Ah),
        q_loss_at_target_Ah=at.q_loss_Ah,
        extension_s=float(at.extension_s),
        peak_temperature_C=peak - 273.15,
        over_temperature_K=max(0.0, peak - (TEMPERATURE_MAX_C + 273.15)),
        over_voltage_mV=1e3 * max(0.0, float(traj.voltage.max()) - v_max),
        plating_mV=1e3 * max(0.0, eta2_min - float(traj.eta2.min())),
        wall_time_s=wall,
    )


#: A row's measures (None in a row whose charge failed).
_MEASURES = (
    "final_soc",
    "q_loss_Ah",
    "q_loss_at_target_Ah",
    "extension_s",
    "peak_temperature_C",
    "over_temperature_K",
    "over_voltage_mV",
    "plating_mV",
    "wall_time_s",
)

#: The strategies a temperature bound changes (the others do not read it).
BOUND_READERS = ("thermal", "offline-dfn")


def _point(task):
    return thermal_point(*task)


def thermal_study(
    t_finals_min=T_FINALS_MIN,
    ambients_C=AMBIENTS_C,
    coolings=tuple(COOLING),
    strategies=STRATEGIES,
    unbounded: bool = True,
    n_intervals: int = 100,
    jobs: int | None = None,
    progress=None,
):
    """Every strategy at every study point: :func:`thermal_point`'s rows.

    Parameters
    ----------
    t_finals_min, ambients_C, coolings, strategies
        The grid (defaults: the whole study).
    unbounded : bool
        Also charge the strategies a temperature bound changes (:data:`BOUND_READERS`)
        without it: the bound's cost.
    n_intervals : int
    jobs : int, optional
        Processes (default 1: in this one).
    progress : callable, optional
        Called with each row as it is done (in this process only).

    Returns
    -------
    pandas.DataFrame
        One row per (charge time, ambient, cooling, strategy, bounded).
    """
    import pandas as pd

    if jobs is not None and not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be None or a positive integer, got {jobs!r}")
    tasks = [
        (t, ambient, cooling, strategy, bounded, n_intervals)
        for t in t_finals_min
        for ambient in ambients_C
        for cooling in coolings
        for strategy in strategies
        for bounded in ((True, False) if unbounded and strategy in BOUND_READERS else (True,))
    ]
    if jobs is None or jobs == 1:
        rows = []
        for task in tasks:
            rows.append(_point(task))
            if progress is not None:
                progress(rows[-1])
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs) as pool:
            rows = list(pool.map(_point, tasks))
    return pd.DataFrame(rows)
