"""The ``agecharge-edu`` command line (minutes and C-rates live here, SI inside)."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import numpy as np

from agecharge_edu.charging.protocols import CCCV, MSCC, TIME_SOLVERS
from agecharge_edu.charging.result import Status
from agecharge_edu.charging.strategies import DEFAULT_STRATEGY, STRATEGIES, interactive_strategies
from agecharge_edu.course.explorer import Setting
from agecharge_edu.course.site import LectureError
from agecharge_edu.estimation import designs
from agecharge_edu.plant.dfn import DFN
from agecharge_edu.plant.mesh import DEFAULT_MESH, PYBAMM_MESH
from agecharge_edu.plant.trajectory import PlantError
from agecharge_edu.storage import DiskFullError
from agecharge_edu.surrogate.model import SURROGATE_KINDS


def _positive(kind):
    def parse(text):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value

    return parse


def _folder(text: str) -> str:
    if os.path.isfile(text):
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    return text


def _declared_range(name: str) -> tuple:
    """The range a field of the explorer's :class:`Setting` declares (its metadata)."""
    (spec,) = (f for f in dataclasses.fields(Setting) if f.name == name)
    return spec.metadata["range"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="agecharge-edu",
        description="Ageing-aware fast charging of Li-ion batteries: a teaching toolkit.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser(
        "simulate",
        help="charge the DFN plant with a standard protocol",
        description="Charge the DFN plant (Chen2020 cell) with CC-CV or multi-stage CC "
        "and print a summary.",
    )
    protocols = tuple(TIME_SOLVERS)  # the protocols whose current is solved for a time
    sim.add_argument("--protocol", choices=protocols, default=protocols[0])
    group = sim.add_mutually_exclusive_group()
    group.add_argument(
        "--t-final",
        type=_positive(float),
        metavar="MIN",
        help="charge time in minutes: the CC current is solved for it (default 67)",
    )
    group.add_argument(
        "--c-rate",
        type=_positive(float),
        metavar="C",
        help="CC (first-stage) current as a C-rate of the nominal capacity",
    )
    sim.add_argument("--soc0", type=float, default=0.2, help="initial SOC (default 0.2)")
    sim.add_argument("--soc-target", type=float, default=0.9, help="final SOC (default 0.9)")
    sim.add_argument(
        "--v-max", type=float, default=None, help="CV voltage [V] (default: the cell's)"
    )
    sim.add_argument("--mesh", choices=("default", "pybamm"), default="default")
    sim.add_argument(
        "--ambient",
        type=float,
        default=None,
        metavar="CELSIUS",
        help="a thermal plant (lumped energy balance) in this ambient, -10 to 60 °C "
        "(default: isothermal at 25 °C)",
    )
    sim.add_argument(
        "--h",
        type=float,
        default=10.0,
        metavar="W_M2K",
        help="the thermal plant's heat-transfer coefficient [W/(m^2 K)] (default 10, "
        "natural convection)",
    )
    sim.add_argument("--plot", metavar="PNG", help="write a figure of the charge")
    sim.add_argument("--csv", metavar="CSV", help="write the trajectory as CSV")
    ch = sub.add_parser(
        "charge",
        help="charge the DFN plant with the MPC (closed or open loop) or a protocol",
        description="Charge the DFN plant from --soc0 to --soc-target in --t-final minutes, "
        "minimising the side-reaction loss (paper, Fig. 2), and print a summary. The "
        "surrogate is identified on first use and cached.",
        epilog="exit codes: 0 the target SOC was delivered (the DFN ends within SOC_TOLERANCE = "
        "0.002 of it); "
        "2 bad input or an infeasible request; 3 the charge ran but missed the target "
        "SOC (the summary, --json and --plot are still written, and stderr says why).",
    )
    ch.add_argument(
        "--strategy",
        choices=interactive_strategies(),  # those that take seconds, not minutes
        default=DEFAULT_STRATEGY,
    )
    ch.add_argument(
        "--t-final",
        type=_positive(float),
        default=67.0,
        metavar="MIN",
        help="charge time in minutes (default 67)",
    )
    ch.add_argument(
        "--gamma",
        type=float,
        default=1.0,
        help="forgetting factor of the closed loop's EKF, in (0, 1] (default 1)",
    )
    ch.add_argument(
        "--observer",
        choices=tuple(designs.DESIGNS),
        default=designs.DEFAULT_OBSERVER,
        help=f"the closed loop's observer design (default {designs.DEFAULT_OBSERVER}; 'paper' is the "
        "paper's filter and planner)",
    )
    ch.add_argument(
        "--surrogate",
        choices=SURROGATE_KINDS,
        default=None,
        help="the surrogate the MPC plans on (default scheduled, the SOC-scheduled model; "
        "paper with --observer paper: the paper's ARX)",
    )
    ch.add_argument(
        "--i-max",
        type=_current,
        default=None,
        metavar="RATE",
        help="current cap, as a C-rate ('1C') or in amperes ('5A'); default none",
    )
    ch.add_argument(
        "--i-min",
        type=_current,
        default=None,
        metavar="RATE",
        help="lowest current, like --i-max (default 0)",
    )
    ch.add_argument("--soc0", type=float, default=0.2, help="initial SOC (default 0.2)")
    ch.add_argument("--soc-target", type=float, default=0.9, help="final SOC (default 0.9)")
    ch.add_argument(
        "--intervals",
        type=_positive(int),
        default=100,
        help="piecewise-constant current intervals n (default 100)",
    )
    ch.add_argument("--no-progress", action="store_true", help="no progress bar")
    ch.add_argument("--plot", metavar="PNG", help="write a figure of the charge")
    ch.add_argument("--json", metavar="JSON", help="write the summary and time series as JSON")
    rp = sub.add_parser(
        "reproduce",
        help="regenerate every figure of the paper (3-8) and the results CSV",
        description="Run the Pareto sweep (every strategy at every charge time, on the DFN) "
        "and the 67-min charges, and write Figs. 3-8 and pareto.csv. Finished charges are "
        "cached: a rerun skips them.",
        epilog="exit codes: 0 done; 2 bad input or a full disk (the message names the "
        "folder); 4 the figures are written but some charges failed (their worker died "
        "twice; a rerun retries them); 130 interrupted (Ctrl-C; a rerun resumes).",
    )
    rp.add_argument(
        "--quick", action="store_true", help="three charge times (67, 100, 140 min), i_min = 0 only"
    )
    rp.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output folder (default figures, or figures/quick with --quick)",
    )
    rp.add_argument(
        "--jobs",
        type=_positive(int),
        default=None,
        metavar="N",
        help="worker processes (default: all cores)",
    )
    rp.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the charges on a dask.distributed scheduler, e.g. tcp://host:8786",
    )
    rp.add_argument(
        "--cache",
        default=None,
        metavar="DIR",
        help="case cache (default <AGECHARGE_CACHE or ~/.cache/agecharge-edu>/sweep)",
    )
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    lc = sub.add_parser(
        "lectures",
        help="execute every lecture and write the course as static HTML",
        description="Execute every lecture (lectures/NN-title.ipynb) top to bottom in a fresh "
        "kernel and write one HTML page per lecture, with its outputs, an index.html and "
        "the API reference in DIR/api.",
    )
    lc.add_argument("--html", required=True, metavar="DIR", help="output folder")
    lc.add_argument(
        "--source",
        default=None,
        metavar="DIR",
        help="the lectures' folder (default: lectures/ of this clone)",
    )
    lc.add_argument(
        "--quick", action="store_true", help="quick mode (AGECHARGE_QUICK=1): ~1 min per lecture"
    )
    lc.add_argument(
        "--timeout",
        type=_positive(float),
        default=900.0,
        metavar="S",
        help="seconds allowed per cell (default 900)",
    )
    lc.add_argument(
        "--no-reference",
        action="store_true",
        help="leave out the API reference (DIR/api; built from docs/api of this clone)",
    )
    cl = sub.add_parser(
        "check-lectures",
        help="check that every claim of the lectures' prose is backed by an asserting cell",
        description="Read every lecture's Markdown sentence by sentence and list the claims "
        "(a percentage, a comparison or verdict, a number quoted to two decimals) that no "
        "asserting code cell beside them backs, nor a <!-- backed: ID --> or <!-- given --> "
        "marker (agecharge_edu.course.prose). Exits 1 when one is unbacked.",
    )
    cl.add_argument(
        "--source",
        default=None,
        metavar="DIR",
        help="the lectures' folder (default: lectures/ of this clone)",
    )
    tn = sub.add_parser(
        "teacher-notes",
        help="write the exercises' worked solutions and model answers (for teachers)",
        description="Write every exercise's question, worked solution and answer as "
        "Markdown: a teacher's notebook. The references are computed (the DFN and the "
        "surrogates, cached): the first run takes minutes. The students' self-check does "
        "not import these answers.",
    )
    tn.add_argument(
        "--lecture", default=None, metavar="NN", help="one lecture's exercises (01 .. 09)"
    )
    tn.add_argument("--output", required=True, metavar="FILE", help="the Markdown file to write")
    ca = sub.add_parser(
        "cache",
        help="show what the disk cache holds, or clear it",
        description="Print where the cache is (AGECHARGE_CACHE, else ~/.cache/agecharge-edu), "
        "its size and what it holds: the surrogates, the sweep's cases and the validation "
        "runs by package version, and the corrupt entries set aside. With --clear, remove "
        "them (after listing what); files that are not the package's are left alone.",
    )
    ca.add_argument(
        "--cache",
        type=_folder,
        default=None,
        metavar="DIR",
        help="the cache folder (default <AGECHARGE_CACHE or ~/.cache/agecharge-edu>)",
    )
    clear = ca.add_mutually_exclusive_group()
    clear.add_argument(
        "--clear",
        action="store_true",
        help="remove every entry of the package (other files are left alone)",
    )
    clear.add_argument(
        "--clear-corrupt", action="store_true", help="remove the corrupt entries (*.corrupt) only"
    )
    ca.add_argument(
        "--older-than-version",
        action="store_true",
        help="with --clear: only the entries of older package versions (an unknown version "
        "counts as older)",
    )
    ca.set_defaults(usage_error=ca.error)
    ex = sub.add_parser(
        "explore",
        help="serve lecture 08's explorer as a local web app",
        description="Serve lecture 08's dashboard (Explorer.update behind controls) as a web "
        "page on http://127.0.0.1:PORT/ with Voila, until Ctrl-C or SIGTERM.",
    )
    ex.add_argument(
        "--port", type=int, default=8866, metavar="P", help="TCP port on 127.0.0.1 (default 8866)"
    )
    ex.add_argument("--no-browser", action="store_true", help="do not open a browser")
    ex.add_argument(
        "--intervals",
        type=int,
        default=50,
        metavar="N",
        help="the dashboard's initial plan intervals, {}-{} (default 50)".format(
            *_declared_range("n_intervals")
        ),
    )
    return parser


def _command_cache(args) -> int:
    from agecharge_edu import cache, config
    from agecharge_edu._version import __version__

    if args.older_than_version and not args.clear:
        args.usage_error("argument --older-than-version: only with --clear")
    root = args.cache if args.cache is not None else config.cache_root()
    try:
        entries = cache.cache_entries(root)
    except NotADirectoryError:
        args.usage_error(f"the cache folder {root} ({config.CACHE_VARIABLE}) is a file")
    print(cache.describe(entries, root))
    if args.clear or args.clear_corrupt:
        chosen = cache.select(entries, args.older_than_version, args.clear_corrupt)
        if args.clear_corrupt:
            what = "the corrupt entries"
        elif args.older_than_version:
            what = f"the entries older than version {__version__} (an unknown version counts)"
        else:
            what = "every entry of the package"
        print(f"\nRemoving {what}:")
        print(cache.describe(chosen, root, header=False))
        files, size = cache.remove(chosen, root)
        print(f"Removed {files} files ({cache.human_size(size)}).")
    return 0


def _command_explore(args) -> int:
    from agecharge_edu.course.webapp import serve

    serve(
        port=args.port,
        open_browser=not args.no_browser,
        settings={"n_intervals": args.intervals, "t_final_min": 90.0},
    )
    return 0


def _command_check_lectures(args) -> int:
    import json

    from agecharge_edu.course.prose import find_claims, unbacked_claims
    from agecharge_edu.course.site import find_lectures

    unbacked_total = 0
    for path in find_lectures(args.source):
        notebook = json.loads(path.read_text())
        try:
            found, unbacked = find_claims(notebook), unbacked_claims(notebook)
        except ValueError as exc:
            raise ValueError(f"{path.name}: {exc}") from None
        given = sum(c.backed_by == "given" for c in found)
        print(
            f"{path.name}: {len(found)} claims, {len(found) - given - len(unbacked)} backed "
            f"by a cell, {given} given, {len(unbacked)} unbacked"
        )
        for claim in unbacked:
            print(f"  cell {claim.cell}: {claim.sentence} ({claim.problem})")
        unbacked_total += len(unbacked)
    return 1 if unbacked_total else 0


def _command_teacher_notes(args) -> int:
    from agecharge_edu.course.teacher import teacher_notes
    from agecharge_edu.storage import write_text

    notes = teacher_notes(args.lecture)
    write_text(args.output, notes)
    print(f"wrote the teacher's notes to {args.output}")
    return 0


def _command_lectures(args) -> int:
    from agecharge_edu.course.site import build_course

    pages = build_course(
        args.html,
        source=args.source,
        quick=args.quick,
        timeout=args.timeout,
        reference=not args.no_reference,
    )
    print(f"wrote {len(pages)} lectures and {os.path.join(args.html, 'index.html')}")
    return 0


def _command_reproduce(args) -> int:
    from agecharge_edu.studies.reproduce import reproduce

    out = args.out or (os.path.join("figures", "quick") if args.quick else "figures")
    table = reproduce(
        out,
        quick=args.quick,
        jobs=args.jobs,
        scheduler=args.scheduler,
        cache_dir=args.cache,
        progress=not args.no_progress,
    )
    from agecharge_edu.charging.result import SOC_TOLERANCE
    from agecharge_edu.studies.sweep import label

    status = table["status"].map(Status.parse)
    failed = status.map(lambda s: s.kind == "failed")
    ran = table[status.map(lambda s: s.charged)]
    missed = ~ran["status"].map(lambda s: Status.parse(s).ok)
    print(
        f"{int(status.map(lambda s: s.ok).sum())} of {len(table)} charges delivered the target SOC "
        f"(within {SOC_TOLERANCE:g}), {int(missed.sum())} missed it (marked *), "
        f"{len(table) - len(ran) - int(failed.sum())} infeasible"
        + (f", {int(failed.sum())} failed" if failed.any() else "")
        + "; capacity loss [mAh] on the DFN:"
    )
    own = ran["observer"].eq("paper").map({True: ", paper's filter", False: ""})
    text = (1e3 * ran["q_loss_Ah"]).map("{:.3f}".format) + missed.map({True: "*", False: ""})
    wide = text.groupby([ran["scenario"], label(ran) + own, ran["t_final_min"]]).first()
    print(wide.unstack("t_final_min").fillna("").to_string())
    lost = table.attrs.get("failed", [])
    if lost:
        print(
            f"agecharge-edu: {len(lost)} charges failed (their worker died twice; the "
            f"figures are written without them; rerun to retry them): {'; '.join(lost)}",
            file=sys.stderr,
        )
        return 4
    return 0


def _current(text: str):
    """``"1C"`` (a C-rate of the nominal capacity) or ``"5A"``: kept as (value, unit)."""
    t = text.strip().upper()
    unit = t[-1:] if t[-1:] in ("C", "A") else None
    try:
        value = float(t[:-1] if unit else t)
    except ValueError:
        value = float("nan")
    if unit is None or not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(
            f"give a non-negative C-rate like '1C' or a current like '5A', got {text!r}"
        )
    return value, unit


def _amperes(spec, nominal_Ah: float):
    if spec is None:
        return None
    value, unit = spec
    return value * nominal_Ah if unit == "C" else value


def _command_charge(args) -> int:
    from agecharge_edu.charging.problem import ChargingProblem
    from agecharge_edu.charging.strategies import charge

    if not 0.0 < args.gamma <= 1.0:
        raise ValueError(f"--gamma must lie in (0, 1], got {args.gamma}")
    plant = DFN()
    nominal = plant.cell.nominal_capacity_Ah
    i_min = _amperes(args.i_min, nominal)
    problem = ChargingProblem.from_minutes(
        args.t_final,
        soc0=args.soc0,
        soc_final=args.soc_target,
        n_intervals=args.intervals,
        i_min_A=0.0 if i_min is None else i_min,
        i_max_A=_amperes(args.i_max, nominal),
    )
    problem.check(plant.capacity_Ah)  # before identifying a surrogate
    options = {}
    bar = None
    entry = STRATEGIES[args.strategy]
    if entry.needs_surrogate:
        from agecharge_edu.estimation.designs import design_of
        from agecharge_edu.surrogate.identification import identify

        kind = args.surrogate or design_of(args.observer).surrogate_kind
        print(f"surrogate       {kind}, identifying (cached after the first run) ...", flush=True)
        options["surrogate"] = identify(plant, kind=kind)
    if {"gamma", "observer"} <= entry.options:  # the closed loop
        options.update(gamma=args.gamma, observer=args.observer)
        if not args.no_progress:
            from tqdm import tqdm

            bar = tqdm(total=problem.n_intervals, unit="plan", desc="closed loop", file=sys.stderr)
            options["progress"] = bar.update
    try:
        result = charge(args.strategy, plant, problem, **options)
    finally:
        if bar is not None:
            bar.close()
    _print_charge(result, plant)
    status = result.status
    if args.json:
        result.to_json(args.json, plant.capacity_Ah)
        print(f"wrote {args.json}")
    if args.plot:
        from agecharge_edu.plotting import plot_charges, save

        axes = plot_charges([result])
        print(f"wrote {save(axes[0].figure, args.plot)}")
    if not status.ok:
        print(
            f"agecharge-edu: {_missed(status, problem.soc_final, result.final_soc)}",
            file=sys.stderr,
        )
        return 3
    return 0


def _missed(status: Status, target: float, final: float) -> str:
    """The stderr line of a charge whose ``status`` (ChargeResult.status) is not ok."""
    if status.kind == "short":
        why = status.reason.partition(" (")[2]  # "<what was binding>)"
        return f"target SOC {target:g} not reached: {final:.4f}" + (f" ({why}" if why else "")
    if status.kind == "over":
        return f"target SOC {target:g} overshot: {final:.4f}"
    return f"target SOC {target:g} missed: {status}"


def _print_charge(result, plant) -> None:
    summary = result.summary(plant.capacity_Ah)
    traj = result.trajectory
    name = result.label
    print(f"strategy        {name}")
    print(f"SOC             {traj.soc[0]:.3f} -> {result.final_soc:.4f}")
    print(f"status          {summary['status']}")
    print(
        f"charge time     {result.charge_time_s / 60:.2f} min  (peak {traj.current.max():.3f} A = "
        f"{traj.current.max() / plant.cell.nominal_capacity_Ah:.2f}C)"
    )
    print(f"capacity loss   {summary['q_loss_Ah']:.4e} Ah = {summary['q_loss_pct']:.4f} % (DFN)")
    for key, value in result.max_violation.items():
        print(f"violation       {key:8s} {value:.3g}")
    if result.soc_est is not None and "observer" in STRATEGIES[result.strategy].options:
        print(
            f"estimation      SOC RMSE {result.soc_rmse:.4f}, voltage RMSE {1e3 * result.voltage_rmse:.2f} mV"
        )
    if result.plan_times_s.size:
        print(
            f"plans           {result.plan_times_s.size}, median {1e3 * np.median(result.plan_times_s):.0f} ms, "
            f"max {1e3 * result.plan_times_s.max():.0f} ms, fallbacks {result.fallbacks}"
        )
    print(f"wall time       {result.wall_time_s:.2f} s")


def _thermal(args):
    """The ``LumpedThermal`` of ``--ambient`` and ``--h``, or None (isothermal)."""
    if args.ambient is None:
        return None
    from agecharge_edu.plant.thermal import LumpedThermal

    try:
        return LumpedThermal(ambient_K=args.ambient + 273.15, h_W_m2K=args.h)
    except ValueError as exc:  # in the CLI's units
        raise ValueError(
            f"--ambient must lie in [-10, 60] °C and --h be >= 0 W/(m^2 K), got "
            f"{args.ambient} °C and {args.h}"
        ) from exc


def _command_simulate(args) -> int:
    thermal = _thermal(args)
    plant = DFN(mesh=PYBAMM_MESH if args.mesh == "pybamm" else DEFAULT_MESH, thermal=thermal)
    v_max = plant.cell.v_max_V if args.v_max is None else args.v_max
    start = time.perf_counter()
    if args.c_rate is not None:
        current = args.c_rate * plant.cell.nominal_capacity_Ah
        if args.protocol == "cccv":
            proto = CCCV(current, v_max, args.soc_target)
        else:
            proto = MSCC(
                (current, 0.7 * current, 0.4 * current), (0.5, 0.7), v_max, args.soc_target
            )
        charge = proto.run(plant, args.soc0)
    else:
        t_final = 60.0 * (67.0 if args.t_final is None else args.t_final)
        charge = TIME_SOLVERS[args.protocol](
            plant, t_final, soc0=args.soc0, soc_target=args.soc_target, v_max_V=v_max
        )
    wall = time.perf_counter() - start
    traj = charge.trajectory
    cap = plant.capacity_Ah
    c_rate = traj.current.max() / plant.cell.nominal_capacity_Ah
    print(f"protocol        {args.protocol.upper()}  {charge.protocol}")
    print(
        f"cell            {plant.cell.name}, capacity {cap:.3f} Ah (SOC window), mesh {plant.mesh}"
    )
    print(f"SOC             {traj.soc[0]:.3f} -> {traj.soc[-1]:.3f}")
    print(
        f"charge time     {charge.charge_time_s / 60:.2f} min  (peak current {traj.current.max():.3f} A = {c_rate:.2f}C)"
    )
    print(
        f"capacity loss   {charge.q_loss_Ah:.4e} Ah = {100 * charge.q_loss_Ah / cap:.4f} % of capacity"
    )
    print(f"max voltage     {traj.voltage.max():.4f} V")
    if thermal is not None:
        print(
            f"temperature     {traj.temperature_K[0] - 273.15:.1f} -> peak "
            f"{traj.temperature_K.max() - 273.15:.2f} °C (ambient {args.ambient:g} °C, "
            f"h {args.h:g} W/(m^2 K))"
        )
    print(
        f"max sn_surf     {traj.sn_surf.max():.4f}   min ce0 {traj.ce0.min():.3f}   max ceL {traj.ceL.max():.3f}"
    )
    print(f"wall time       {wall:.2f} s")
    if args.csv:
        traj.to_csv(args.csv)
        print(f"wrote {args.csv}")
    if args.plot:
        from agecharge_edu.plotting import plot_trajectory, save

        axes = plot_trajectory(
            traj, label=f"{args.protocol.upper()}, {charge.charge_time_s / 60:.1f} min"
        )
        print(f"wrote {save(axes[0].figure, args.plot)}")
    return 0


def main(argv=None) -> int:
    """Entry point of the ``agecharge-edu`` console script."""
    args = build_parser().parse_args(argv)
    commands = {
        "simulate": _command_simulate,
        "charge": _command_charge,
        "reproduce": _command_reproduce,
        "lectures": _command_lectures,
        "explore": _command_explore,
        "cache": _command_cache,
        "check-lectures": _command_check_lectures,
        "teacher-notes": _command_teacher_notes,
    }
    try:
        return commands[args.command](args)
    except (
        ValueError,
        PlantError,
        FileNotFoundError,
        LectureError,
        ImportError,
        DiskFullError,  # a full disk: the message names the folder and says to free space
    ) as exc:
        print(f"agecharge-edu: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line, no traceback
        kept = " (the finished charges are cached: a rerun resumes)"
        print(
            f"agecharge-edu: interrupted{kept if args.command == 'reproduce' else ''}",
            file=sys.stderr,
        )
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
