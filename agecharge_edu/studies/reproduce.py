"""``agecharge-edu reproduce``: every figure of the paper (3-8) and the results CSV.

Fig. 3 validates both surrogates, Fig. 4 is the sweep's Pareto fronts, Figs. 5-6 the
closed loop's estimates and Figs. 7-8 the current profiles at 67 min (without and with
the 1C cap). The charges go through the sweep runner (parallel, cached, resumable).
"""

from __future__ import annotations

import os
import time

from agecharge_edu.charging.result import Status
from agecharge_edu.charging.strategies import STRATEGIES, reference_strategy
from agecharge_edu.config import deterministic
from agecharge_edu.studies.sweep import (
    GAMMAS,
    SCENARIOS,
    T_FINALS_MIN,
    Case,
    cases,
    run_cases,
    view,
)
from agecharge_edu.studies.sweep.runner import row_labels

__all__ = ["reproduce"]

#: Charge times of ``--quick`` [min].
QUICK_T_FINALS_MIN = (67, 100, 140)

FREE, CAPPED = tuple(SCENARIOS)
#: The key of :func:`_figure_cases` for the paper's own closed loops.
PAPER = "paper's filter"
#: The observer design (and surrogate kind) of the paper's own filter and planner.
_PAPER_DESIGN = "paper"
#: The charge time of Figs. 5-8 [min] and the forgetting factors drawn.
_FIGURE_T_MIN = 67.0
_FIGURE_GAMMAS = tuple(sorted(GAMMAS))

#: The file beside ``pareto.csv`` that holds each case's wall time (kept out of the tables).
TIMINGS = "timings.csv"


def _write_table(out_dir, name: str, table) -> None:
    """Write a results table without its wall times (they go to :data:`TIMINGS`)."""
    from agecharge_edu.storage import atomic_write

    table = table.drop(columns=["wall_time_s"], errors="ignore")
    atomic_write(os.path.join(out_dir, name), lambda tmp: table.to_csv(tmp, index=False))


def _observer_first(name: str) -> bool:
    """Sort key: the strategies with an observer before the open-loop ones."""
    return "observer" not in STRATEGIES[name].options


def _figure_cases(n_intervals: int = 100) -> dict:
    """The 67-min charges of Figs. 5-8, per scenario and with the paper's filter (``PAPER``)."""

    def of(strategy, scenario, **perturbation):
        gammas = _FIGURE_GAMMAS if "gamma" in STRATEGIES[strategy].case_fields else (None,)
        return [
            Case(strategy, scenario, _FIGURE_T_MIN, g, n_intervals, **perturbation) for g in gammas
        ]

    shown = [name for name, entry in STRATEGIES.items() if entry.figures]
    out = {scenario: [c for name in shown for c in of(name, scenario)] for scenario in SCENARIOS}
    planned = sorted((n for n in shown if STRATEGIES[n].needs_surrogate), key=_observer_first)
    out[PAPER] = [  # Figs. 5-6 as the paper draws them: its own filter and planner
        c
        for name in planned
        for c in of(
            name,
            FREE,
            surrogate=_PAPER_DESIGN,
            observer=_PAPER_DESIGN if "observer" in STRATEGIES[name].case_fields else None,
        )
    ]
    return out


def _sweep_cases(t_finals, scenarios) -> list:
    """The sweep's cases: every strategy, and the paper's own closed loop and DFN* from it."""
    own = [
        name
        for name, entry in STRATEGIES.items()
        if "observer" in entry.case_fields or _PAPER_DESIGN in entry.variants
    ]
    sweep = cases(t_finals, scenarios, tuple(STRATEGIES), GAMMAS)
    return sweep + cases(t_finals, (FREE,), own, GAMMAS, observers=(_PAPER_DESIGN,))


def _fig3(plant, save) -> None:
    """Fig. 3: both surrogates on the validation profile."""
    from agecharge_edu import plotting
    from agecharge_edu.surrogate.identification import identify
    from agecharge_edu.surrogate.model import validation_profile
    from agecharge_edu.surrogate.validation import validate

    surrogates = {kind: identify(plant, kind=kind) for kind in ("scheduled", _PAPER_DESIGN)}
    dfn = plant.simulate(validation_profile(plant), soc0=0.2)
    fig3 = {
        "SOC-scheduled": validate(surrogates["scheduled"], plant, dfn=dfn),
        "paper's ARX": validate(surrogates[_PAPER_DESIGN], plant, dfn=dfn),
    }
    axes = plotting.plot_validation(fig3)
    axes[0].figure.suptitle("Fig. 3: both surrogates on the validation profile", fontsize=11)
    save(axes[0].figure, "fig3-validation.png")


def _fig4(table, save) -> None:
    """Fig. 4 of the fair strategies, and with the paper's own closed loop."""
    from agecharge_edu import plotting

    paper = table["observer"].eq(_PAPER_DESIGN).to_numpy()
    axes = plotting.plot_pareto(table[~paper], relative=True)
    axes[0].figure.suptitle("Fig. 4: capacity loss on the DFN against charge time", fontsize=11)
    save(axes[0].figure, "fig4-pareto.png")
    observed = [name for name, entry in STRATEGIES.items() if "observer" in entry.case_fields]
    own = (table["strategy"].isin([*observed, reference_strategy()]).to_numpy()) | paper
    axes = plotting.plot_pareto(table[own & (table["scenario"] == FREE).to_numpy()])
    axes[0].figure.suptitle(
        "Fig. 4 with the paper's filter: hollow = target SOC missed", fontsize=11
    )
    save(axes[0].figure, "fig4-paper-filter.png")


def _figs5_to_8(figs, views, plant, save, log) -> None:
    """Figs. 5-6 (the estimates) and Figs. 7-8 (the current profiles) at 67 min."""
    from agecharge_edu import plotting

    def estimating(group):  # the charges with an estimate, the observers' first
        return sorted(
            (v for v in group if v.soc_est is not None), key=lambda v: _observer_first(v.strategy)
        )

    free = views(figs[FREE])
    estimates, own = estimating(free), estimating(views(figs[PAPER]))
    for quantity, name in (
        ("soc", "fig5-closed-loop-soc"),
        ("voltage", "fig6-closed-loop-voltage"),
    ):
        axes = plotting.plot_estimates(estimates, quantity)
        save(axes[0].figure, name + ".png")
        axes = plotting.plot_estimates(own, quantity)  # the paper's filter, as published
        axes[0].figure.suptitle("with the paper's filter", fontsize=10)
        save(axes[0].figure, name + "-paper-filter.png")
    one_c = plant.cell.nominal_capacity_Ah
    ax = plotting.plot_current_profiles(free, one_c, title="Fig. 7: 67 min, I >= 0")
    save(ax.figure, "fig7-current-profiles.png")
    if CAPPED in figs:
        capped = views(figs[CAPPED])
        ax = plotting.plot_current_profiles(capped, one_c, title="Fig. 8: 67 min, 0 <= I <= 1C")
        save(ax.figure, "fig8-current-profiles-1C.png")
    else:
        log("Fig. 8 (the 1C cap) needs the capped scenario: run without --quick")


def _write_figure_tables(out_dir, figs, rows_of) -> None:
    """``charges-67min.csv`` (the figures' charges) and :data:`TIMINGS`."""
    import pandas as pd

    from agecharge_edu.storage import atomic_write

    shown = dict.fromkeys(c for group in figs.values() for c in group)
    _write_table(out_dir, "charges-67min.csv", pd.DataFrame([rows_of[c] for c in shown]))
    timings = pd.DataFrame(
        [{**row_labels(c), "wall_time_s": row.get("wall_time_s")} for c, row in rows_of.items()]
    )
    atomic_write(os.path.join(out_dir, TIMINGS), lambda tmp: timings.to_csv(tmp, index=False))


def _failed(rows_of) -> list:
    """The cases that failed (their worker died twice), named for the log."""
    return [
        f"{c.strategy}{'' if c.gamma is None else f' {c.gamma:g}'} at {c.t_final_min:g} min "
        f"({c.scenario}{'' if c.observer is None else ', ' + c.observer})"
        for c, r in rows_of.items()
        if Status.parse(r["status"]).kind == "failed"
    ]


#: The columns of a charge's row that the oracle study's table leaves out (its timings).
_ORACLE_UNTIMED = ("wall_time_s", "median_plan_s")


@deterministic
def oracle_study(out_dir="figures", jobs: int | None = None) -> str:
    """Lecture 08's oracle study, every case (held out and tuned on) at 60 and 90 min:
    :func:`agecharge_edu.studies.robustness.study`'s rows, written as ``oracle.csv``.

    Parameters
    ----------
    out_dir : str
        Output folder.
    jobs : int, optional
        Processes (default 1).

    Returns
    -------
    str
        The path written.
    """
    from agecharge_edu.studies.robustness import ORACLE_CASES, TUNING_CASES, study

    rows = study({**ORACLE_CASES, **TUNING_CASES}, jobs=jobs)
    _write_table(out_dir, "oracle.csv", rows.drop(columns=list(_ORACLE_UNTIMED), errors="ignore"))
    return os.path.join(out_dir, "oracle.csv")


def thermal_files(out_dir="figures", jobs: int | None = None) -> tuple:
    """Lecture 09's thermal study (:func:`agecharge_edu.studies.thermal.thermal_study`, the
    whole grid, with and without the temperature bound): ``thermal.csv`` and its fronts
    at the three ambients, ``thermal.png``.

    Parameters
    ----------
    out_dir : str
        Output folder.
    jobs : int, optional
        Processes (default 1).

    Returns
    -------
    tuple of str
        The paths written.
    """
    from agecharge_edu import plotting
    from agecharge_edu.studies.thermal import thermal_study

    table = thermal_study(jobs=jobs)
    _write_table(out_dir, "thermal.csv", table)
    axes = plotting.plot_thermal_fronts(table)
    path = plotting.save(axes[0].figure, os.path.join(out_dir, "thermal.png"))
    return os.path.join(out_dir, "thermal.csv"), path


@deterministic
def reproduce(
    out_dir="figures",
    quick: bool = False,
    jobs: int | None = None,
    scheduler=None,
    cache_dir=None,
    progress: bool = True,
    log=print,
):
    """Run the sweep and the figure charges; write Figs. 3-8 (3-7 if ``quick``),
    ``pareto.csv``, ``charges-67min.csv``, the provenance files, ``timings.csv`` and
    (unless ``quick``) lecture 08's ``oracle.csv`` (``oracle_study``) and lecture 09's
    ``thermal.csv`` and ``thermal.png`` (``thermal_files``).

    Parameters
    ----------
    out_dir : str
        Output folder.
    quick : bool
        Three charge times (67, 100, 140 min) and ``i_min = 0`` only (no Fig. 8).
    jobs, scheduler, cache_dir, progress
        As :func:`agecharge_edu.studies.sweep.run_cases`.
    log : callable
        Where progress messages go.

    Returns
    -------
    pandas.DataFrame
        The sweep's table; ``table.attrs["failed"]`` names the cases that failed.
    """
    import pandas as pd

    from agecharge_edu import plotting
    from agecharge_edu.plant.dfn import DFN
    from agecharge_edu.provenance import write_provenance

    start = time.perf_counter()
    os.makedirs(out_dir, exist_ok=True)
    t_finals = QUICK_T_FINALS_MIN if quick else T_FINALS_MIN
    scenarios = (FREE,) if quick else tuple(SCENARIOS)
    sweep = _sweep_cases(t_finals, scenarios)
    figs = {k: v for k, v in _figure_cases().items() if k in scenarios or k == PAPER}
    extra = [c for group in figs.values() for c in group if c not in sweep]
    plant = DFN()
    log(
        f"{len(sweep)} sweep cases + {len(extra)} figure cases on {jobs or os.cpu_count()} "
        "workers (the surrogates are identified first, and cached)"
    )
    rows = run_cases(
        sweep + extra, jobs=jobs, scheduler=scheduler, cache_dir=cache_dir, progress=progress
    )
    table = pd.DataFrame(rows[: len(sweep)])
    _write_table(out_dir, "pareto.csv", table)
    for path in write_provenance(out_dir):  # what made it: versions, platform, BLAS
        log(f"wrote {path}")

    def save(fig, name):
        log(f"wrote {plotting.save(fig, os.path.join(out_dir, name))}")

    _fig3(plant, save)
    _fig4(table, save)
    rows_of = dict(zip(sweep + extra, rows, strict=True))
    _write_figure_tables(out_dir, figs, rows_of)

    def views(group):  # infeasible requests (e.g. MSCC under the cap) have no series
        for c in group:
            status = Status.parse(rows_of[c]["status"])
            if not status.ok:
                log(f"{c.strategy} at {c.t_final_min:g} min ({c.scenario}): {status}")
        return [view(c, cache_dir) for c in group if Status.parse(rows_of[c]["status"]).charged]

    _figs5_to_8(figs, views, plant, save, log)
    if not quick:
        log(f"wrote {oracle_study(out_dir, jobs)}")
        for path in thermal_files(out_dir, jobs):
            log(f"wrote {path}")
    table.attrs["failed"] = list(dict.fromkeys(_failed(rows_of)))
    log(f"reproduce: {time.perf_counter() - start:.0f} s")
    return table
