"""The ``agecharge-edu`` command line (minutes and C-rates live here, SI inside)."""

from __future__ import annotations

import argparse
import os
import sys
import time

from .dfn import DFN, PlantError
from .mesh import DEFAULT_MESH, PYBAMM_MESH
from .protocols import CCCV, MSCC, cccv_for_time, mscc_for_time


def _positive(kind):
    def parse(text):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value

    return parse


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
    sim.add_argument("--protocol", choices=("cccv", "mscc"), default="cccv")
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
    sim.add_argument("--plot", metavar="PNG", help="write a figure of the charge")
    sim.add_argument("--csv", metavar="CSV", help="write the trajectory as CSV")
    return parser


def _simulate(args) -> int:
    plant = DFN(mesh=PYBAMM_MESH if args.mesh == "pybamm" else DEFAULT_MESH)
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
        helper = cccv_for_time if args.protocol == "cccv" else mscc_for_time
        charge = helper(plant, t_final, soc0=args.soc0, soc_target=args.soc_target, v_max_V=v_max)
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
    print(
        f"max sn_surf     {traj.sn_surf.max():.4f}   min ce0 {traj.ce0.min():.3f}   max ceL {traj.ceL.max():.3f}"
    )
    print(f"wall time       {wall:.2f} s")
    if args.csv:
        traj.to_csv(args.csv)
        print(f"wrote {args.csv}")
    if args.plot:
        from .plotting import _plt, plot_trajectory

        plt = _plt()
        axes = plot_trajectory(
            traj, label=f"{args.protocol.upper()}, {charge.charge_time_s / 60:.1f} min"
        )
        folder = os.path.dirname(os.path.abspath(args.plot))
        os.makedirs(folder, exist_ok=True)
        axes[0].figure.savefig(args.plot, dpi=120)
        plt.close(axes[0].figure)
        print(f"wrote {args.plot}")
    return 0


def main(argv=None) -> int:
    """Entry point of the ``agecharge-edu`` console script."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "simulate":
            return _simulate(args)
    except (ValueError, PlantError) as exc:
        print(f"agecharge-edu: error: {exc}", file=sys.stderr)
        return 2
    return 1  # pragma: no cover


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
