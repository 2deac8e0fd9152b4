"""CLI glue for ``desk-tamp bench scenes`` and ``desk-tamp bench primitives``.

Each command builds its trial specs, runs them through
:func:`desk_tamp.sim.experiments.sweep.run_sweep` (records in ``--out``/trials,
resumable), writes the Markdown report and PNG figures into ``--out`` and prints the
tables (Markdown) on stdout; progress goes to stderr. Only argparse and the core are
imported here; the simulator is imported when a command runs.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from desk_tamp.errors import InputError


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text}: must be an integer >= 1")
    return value


def _add_sweep_arguments(parser: argparse.ArgumentParser, *, out: str) -> None:
    parser.add_argument("--seed", type=int, default=0,
                        help="first trial seed; trial k uses seed + k (default: 0)")
    parser.add_argument("--workers", type=_positive_int, default=1,
                        help="parallel worker processes (default: 1)")
    parser.add_argument("--out", type=Path, default=Path(out),
                        help=f"output folder: report, figures, trials/*.json (default: {out}); "
                             "finished trials there are not run again")


def add_bench_scenes_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``desk-tamp bench scenes``."""
    parser.add_argument("scenes", nargs="*",
                        help="built-in scenes (default: the 36 paper scenes C211 … C513)")
    parser.add_argument("--seeds", type=_positive_int, default=5,
                        help="trials (perturbed copies) per scene (default: 5, as the paper)")
    parser.add_argument("--perturb-xy-m", type=float, default=0.01, metavar="M",
                        help="position noise half-width per stack (default: 0.01 m; 0: none)")
    parser.add_argument("--perturb-yaw-deg", type=float, default=3.0, metavar="DEG",
                        help="yaw noise half-width per stack (default: 3°; 0: none)")
    _add_sweep_arguments(parser, out="bench-results/scenes")


def _command_line() -> str:
    return "desk-tamp " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def cmd_bench_scenes(args: argparse.Namespace) -> int:
    """Run the whole-task benchmark, write the report, print its tables; return 0."""
    from desk_tamp.scene.builtin import BUILTIN_NAMES
    from desk_tamp.sim.experiments.sweep import quiet_stdout_fd

    unknown = [n for n in args.scenes if n not in BUILTIN_NAMES]
    if unknown:
        raise InputError("scenes", f"{unknown[0]!r} is not a built-in scene; see "
                                   "'desk-tamp scenes'")
    with quiet_stdout_fd():
        from desk_tamp.sim.experiments.scenes_bench import (
            PAPER_SCENES,
            scene_tables,
            scene_trials,
            write_scene_report,
        )
        from desk_tamp.sim.experiments.sweep import run_sweep  # noqa: F401 (banner muted)

    specs = scene_trials(names=tuple(args.scenes) or PAPER_SCENES, seeds=args.seeds,
                         base_seed=args.seed, xy_m=args.perturb_xy_m,
                         yaw_rad=math.radians(args.perturb_yaw_deg))
    return _sweep_and_report(specs, args, write_report=write_scene_report, tables=scene_tables)


def add_bench_primitives_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``desk-tamp bench primitives``."""
    parser.add_argument("--studies", nargs="+", choices=("contact", "paper", "pry", "rulers"),
                        default=["contact", "paper", "pry", "rulers"],
                        help="which studies to run (default: all)")
    parser.add_argument("--trials", type=_positive_int, default=10,
                        help="trials per condition (default: 10, as the paper)")
    parser.add_argument("--heights-mm", type=float, nargs="+", metavar="MM",
                        help="contact study block heights (default: 5 7 9 12 16 20)")
    parser.add_argument("--gsms", type=float, nargs="+", metavar="GSM",
                        help="paper study grammages (default: 60 80 100 120 150)")
    parser.add_argument("--positions-mm", type=float, nargs="+", metavar="MM",
                        help="paper study grasp positions (default: 30 50 70 90)")
    parser.add_argument("--thicknesses-mm", type=float, nargs="+", metavar="MM",
                        help="pry study book thicknesses (default: 2.5 6.5 9 12 24)")
    parser.add_argument("--angles-deg", type=float, nargs="+", metavar="DEG",
                        help="pry study prying angles (default: 0 3 6 9 12 15)")
    parser.add_argument("--pads", action="store_true",
                        help="simulate the gripper with fingertip pads (the pry's; "
                             "default: without)")
    _add_sweep_arguments(parser, out="bench-results/primitives")


def cmd_bench_primitives(args: argparse.Namespace) -> int:
    """Run the primitive studies, write the report, print its tables; return 0."""
    from desk_tamp.sim.experiments.sweep import quiet_stdout_fd

    with quiet_stdout_fd():
        from desk_tamp.sim.experiments.primitives_bench import primitive_tables, primitive_trials
        from desk_tamp.sim.experiments.primitives_report import write_primitive_report
        from desk_tamp.sim.experiments.sweep import run_sweep  # noqa: F401 (banner muted)

    grid = {}
    for name, arg, scale in (("heights_m", args.heights_mm, 1e-3),
                             ("gsms", args.gsms, 1.0),
                             ("positions_m", args.positions_mm, 1e-3),
                             ("thicknesses_m", args.thicknesses_mm, 1e-3),
                             ("angles_deg", args.angles_deg, 1.0)):
        if arg:
            grid[name] = tuple(v * scale for v in arg)
    specs = primitive_trials(studies=tuple(args.studies), trials=args.trials,
                             base_seed=args.seed, pads=args.pads, **grid)
    return _sweep_and_report(specs, args, write_report=write_primitive_report,
                             tables=primitive_tables)


def _sweep_and_report(specs: Sequence[Any], args: argparse.Namespace, *,
                      write_report: Callable[..., Any],
                      tables: Callable[[Any], Sequence[Any]]) -> int:
    """Run ``specs``, write the report, print its tables (stdout) and its path (stderr)."""
    from desk_tamp.sim.experiments.report import markdown_table
    from desk_tamp.sim.experiments.sweep import run_sweep

    records = run_sweep(specs, out_dir=args.out, workers=args.workers)
    report = write_report(records, args.out, command=_command_line())
    for table in tables(records):
        print(markdown_table(table))
    print(f"report: {report}", file=sys.stderr)
    return 0


def add_bench_pry_rig_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``desk-tamp bench pry-rig``."""
    parser.add_argument("--thickness-mm", type=float, default=9.0, metavar="MM",
                        help="the pried book's thickness (default: 9 mm)")
    parser.add_argument("--angle-deg", type=float, default=None, metavar="DEG",
                        help="prying angle (default: asin(thickness / 0.095 m))")
    parser.add_argument("--seed", type=int, default=0,
                        help="perturbs the desk and draws the spine gap, as a study trial "
                             "(default: 0)")
    parser.add_argument("--png", type=Path, default=None, metavar="FILE",
                        help="write a side view of the contact, close and pry phases")
    parser.add_argument("--json", action="store_true",
                        help="print every sample as JSON instead of the per-phase trace")
    parser.add_argument("--no-pads", action="store_true",
                        help="the gripper without fingertip pads (default: with, the "
                             "pry's PADDED_GRIPPER)")


def cmd_bench_pry_rig(args: argparse.Namespace) -> int:
    """Run one pry on the rig; print its trace; exit 0 if the book ends on the target."""
    from desk_tamp.primitives.pry_grasp import PRY_FINGERTIP_SPAN_M
    from desk_tamp.quiet_stdout import QuietStdout

    if not (math.isfinite(args.thickness_mm) and 0.0 < args.thickness_mm
            < PRY_FINGERTIP_SPAN_M * 1000.0):
        raise InputError("--thickness-mm", f"{args.thickness_mm}; valid: above 0 and below "
                                           f"{PRY_FINGERTIP_SPAN_M * 1000:.0f} mm")
    if args.angle_deg is not None and not (math.isfinite(args.angle_deg)
                                           and 0.0 <= args.angle_deg < 45.0):
        raise InputError("--angle-deg", f"{args.angle_deg}; valid: 0 to below 45 degrees")
    if args.png is not None and args.png.suffix.lower() != ".png":
        raise InputError("--png", f"{str(args.png)!r}; valid: a file name ending in .png")
    with QuietStdout():
        from desk_tamp.sim.experiments.pry_rig import (
            format_trace,
            run_rig,
            trace_json,
            write_side_view,
        )
    with QuietStdout():
        result = run_rig(thickness_m=args.thickness_mm / 1000.0, angle_deg=args.angle_deg,
                         seed=args.seed, pads=not args.no_pads)
    print(trace_json(result) if args.json else format_trace(result))
    if args.png is not None:
        write_side_view(result, args.png)
        print(f"side view: {args.png}", file=sys.stderr)
    return 0 if result.stacked else 1
