"""``desk-tamp bench scenes``, ``primitives``, ``faults`` and ``pry-rig``: the physics sweeps.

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

from desk_tamp.cli.args import MAX_SEED, bounded_float, check_builtin_names, positive_int, seed
from desk_tamp.errors import InputError


def _add_sweep_arguments(parser: argparse.ArgumentParser, *, out: str) -> None:
    parser.add_argument("--seed", type=seed, default=0,
                        help="first trial seed; trial k uses seed + k (default: 0)")
    parser.add_argument("--workers", type=positive_int, default=1,
                        help="parallel worker processes (default: 1)")
    parser.add_argument("--out", type=Path, default=Path(out),
                        help=f"output folder: report, figures, trials/*.json (default: {out}); "
                             "finished trials there are not run again")
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help="run the trials on a Ray cluster (host:port from 'ray start "
                             "--head'), or 'local' to start one here with --workers CPUs "
                             "(needs the ray extra)")
    parser.add_argument("--compare", type=Path, default=None, metavar="DIR",
                        help="the --out folder of an earlier sweep: print how many trials "
                             "ended differently and whether the platforms match")
    parser.add_argument("--reports", action="store_true",
                        help="also write each trial's rollout report (Markdown with images) "
                             "to OUT/reports/KEY/ (trials run now, not those resumed)")


def add_bench_scenes_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``desk-tamp bench scenes``."""
    parser.add_argument("scenes", nargs="*",
                        help="built-in scenes (default: the 36 paper scenes C211 … C513)")
    parser.add_argument("--seeds", type=positive_int, default=5,
                        help="trials (perturbed copies) per scene (default: 5, as the paper)")
    parser.add_argument("--perturb-xy-m", type=bounded_float(0.0, 0.1, unit="m"), default=0.01,
                        metavar="M",
                        help="position noise half-width per stack (default: 0.01 m; 0: none)")
    parser.add_argument("--perturb-yaw-deg", type=bounded_float(0.0, 45.0, unit="deg"),
                        default=3.0, metavar="DEG",
                        help="yaw noise half-width per stack (default: 3°; 0: none)")
    parser.add_argument("--attempts", type=positive_int, default=1, metavar="N",
                        help="tries per ground action (default: 1, as the paper counts; "
                             "3 is what 'desk-tamp run' does)")
    _add_sweep_arguments(parser, out="bench-results/scenes")


def _check_seed_range(first: int, count: int) -> None:
    """Trial seeds run from ``first`` to ``first + count - 1``: all must be valid seeds."""
    if first + count - 1 > MAX_SEED:
        raise InputError("--seed", f"{first} + {count} trials passes {MAX_SEED}; valid: a "
                                   f"first seed of at most {MAX_SEED - count + 1}")


def _check_ray(address: str) -> None:
    """``--ray``: "local" or host:port, and Ray importable (else InputError, exit 2)."""
    import importlib.util
    import re

    if address != "local" and not re.fullmatch(r"(ray://)?[\w.-]+:\d{1,5}", address):
        raise InputError("--ray", f"{address!r}; valid: 'local' or a cluster's host:port")
    if importlib.util.find_spec("ray") is None:
        raise InputError("--ray", "needs Ray: pip install 'desk-tamp[ray]'")


def _command_line() -> str:
    return "desk-tamp " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def _check_scenes_and_seeds(args: argparse.Namespace) -> None:
    """Raise :class:`InputError` for a scene that is not built in or seeds out of range."""
    check_builtin_names(args.scenes)
    _check_seed_range(args.seed, args.seeds)


def cmd_bench_scenes(args: argparse.Namespace) -> int:
    """Run the whole-task benchmark, write the report, print its tables; return 0."""
    from desk_tamp.quiet_stdout import QuietStdout

    _check_scenes_and_seeds(args)
    with QuietStdout():
        from desk_tamp.sim.experiments.scenes_bench import (
            PAPER_SCENES,
            scene_tables,
            scene_trials,
            write_scene_report,
        )
        from desk_tamp.sim.experiments.sweep import run_sweep  # noqa: F401 (banner muted)

    specs = scene_trials(names=tuple(args.scenes) or PAPER_SCENES, seeds=args.seeds,
                         base_seed=args.seed, xy_m=args.perturb_xy_m,
                         yaw_rad=math.radians(args.perturb_yaw_deg),
                         max_attempts=args.attempts)
    return _sweep_and_report(specs, args, write_report=write_scene_report, tables=scene_tables)


FAULT_CONDITIONS = ("none", "noise", "friction", "pressure", "drop", "nudge", "all")
"""``bench faults --conditions`` choices (``desk_tamp.sim.experiments.faults.CONDITIONS``)."""


def add_bench_faults_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``desk-tamp bench faults``."""
    parser.add_argument("scenes", nargs="*",
                        help="built-in scenes (default: the 36 paper scenes C211 … C513)")
    parser.add_argument("--seeds", type=positive_int, default=1,
                        help="perturbed copies per scene, as bench scenes (default: 1)")
    parser.add_argument("--conditions", nargs="+", choices=FAULT_CONDITIONS,
                        default=list(FAULT_CONDITIONS),
                        help="faults to inject: none, each alone, all together (default: "
                             "every condition)")
    parser.add_argument("--attempts", type=positive_int, nargs="+", default=[1, 3],
                        metavar="N", help="tries per ground action to compare (default: 1 3)")
    _add_sweep_arguments(parser, out="bench-results/faults")


def cmd_bench_faults(args: argparse.Namespace) -> int:
    """Run the fault-injection benchmark, write the report, print its tables; return 0."""
    from desk_tamp.quiet_stdout import QuietStdout

    _check_scenes_and_seeds(args)
    with QuietStdout():
        from desk_tamp.sim.experiments.faults_bench import (
            fault_tables,
            fault_trials,
            write_fault_report,
        )
        from desk_tamp.sim.experiments.scenes_bench import PAPER_SCENES

    specs = fault_trials(names=tuple(args.scenes) or PAPER_SCENES, seeds=args.seeds,
                         base_seed=args.seed, conditions=tuple(args.conditions),
                         attempts=tuple(dict.fromkeys(args.attempts)))
    return _sweep_and_report(specs, args, write_report=write_fault_report, tables=fault_tables)


def add_bench_primitives_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``desk-tamp bench primitives``."""
    parser.add_argument("--studies", nargs="+", choices=("contact", "paper", "pry", "rulers"),
                        default=["contact", "paper", "pry", "rulers"],
                        help="which studies to run (default: all)")
    parser.add_argument("--trials", type=positive_int, default=10,
                        help="trials per condition (default: 10, as the paper)")
    parser.add_argument("--heights-mm", type=bounded_float(1, 100, unit="mm"),
                        nargs="+", metavar="MM",
                        help="contact study block heights (default: 5 7 9 12 16 20)")
    parser.add_argument("--gsms", type=bounded_float(30, 300, unit="g/m²"),
                        nargs="+", metavar="GSM",
                        help="paper study grammages (default: 60 80 100 120 150)")
    parser.add_argument("--positions-mm", type=bounded_float(5, 150, unit="mm"),
                        nargs="+", metavar="MM",
                        help="paper study grasp positions (default: 30 50 70 90)")
    parser.add_argument("--thicknesses-mm", type=bounded_float(1, 60, unit="mm"),
                        nargs="+", metavar="MM",
                        help="pry study book thicknesses (default: 2.5 6.5 9 12 24)")
    parser.add_argument("--angles-deg", type=bounded_float(0, 45, unit="deg"),
                        nargs="+", metavar="DEG",
                        help="pry study prying angles (default: 0 3 6 9 12 15)")
    parser.add_argument("--pads", action="store_true",
                        help="simulate the gripper with fingertip pads (the pry's; "
                             "default: without)")
    _add_sweep_arguments(parser, out="bench-results/primitives")


def cmd_bench_primitives(args: argparse.Namespace) -> int:
    """Run the primitive studies, write the report, print its tables; return 0."""
    from desk_tamp.quiet_stdout import QuietStdout

    _check_seed_range(args.seed, args.trials)
    with QuietStdout():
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
    from desk_tamp.sim.experiments.compare import compare_records, load_earlier
    from desk_tamp.sim.experiments.report import markdown_table
    from desk_tamp.sim.experiments.sweep import run_sweep

    earlier = load_earlier(args.compare) if args.compare is not None else None
    if args.ray is not None:
        _check_ray(args.ray)
    records = run_sweep(specs, out_dir=args.out, workers=args.workers, ray_address=args.ray,
                        progress=sys.stderr,
                        reports_dir=args.out / "reports" if args.reports else None)
    report = write_report(records, args.out, command=_command_line())
    for table in tables(records):
        print(markdown_table(table))
    if earlier is not None:
        comparison = compare_records(records, earlier)
        print(markdown_table(comparison.table()))
        print(f"compared with {args.compare}: {comparison.summary()}", file=sys.stderr)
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
