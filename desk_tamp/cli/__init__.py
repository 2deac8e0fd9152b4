"""The ``desk-tamp`` command line: plan a desk, run it in physics, list desks, benchmarks.

Exit codes: 0 success (``run``: the desk ends tidy); 1 no plan (unsolvable or timed
out), or for ``run`` an action failed or the desk is not tidy; 2 bad input, with one
line on stderr naming the field and what would be valid.

One module per subcommand (:mod:`.plan`, :mod:`.run` with :mod:`.run_ur5e`,
:mod:`.perceive`, :mod:`.dataset`, :mod:`.bench` with :mod:`.bench_sweeps`); :mod:`.args`
holds what they share and :mod:`.observers` wires the simulator and perception into
observers.
"""

from __future__ import annotations

import argparse
import os
import sys

from desk_tamp.cli.args import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, Parser
from desk_tamp.errors import DeskTampError, InputError


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``desk-tamp`` and its subcommands."""
    from desk_tamp.cli.bench import add_bench_arguments
    from desk_tamp.cli.dataset import add_dataset_arguments
    from desk_tamp.cli.perceive import add_perceive_arguments
    from desk_tamp.cli.plan import add_plan_arguments
    from desk_tamp.cli.run import add_run_arguments

    parser = Parser(prog="desk-tamp", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    add_plan_arguments(sub.add_parser(
        "plan", help="plan the tidy-up of a desk and print the actions"))
    add_run_arguments(sub.add_parser(
        "run", help="plan, refine and execute a desk in pybullet or on the UR5e; judge it"))
    add_perceive_arguments(sub.add_parser(
        "perceive", help="RGB-D snapshot (or a rendered scene) -> perceived scene"))
    sub.add_parser("scenes", help="list the built-in scenes")
    add_dataset_arguments(sub.add_parser(
        "dataset", help="seeded synthetic RGB-D desks: snapshots, ground truth, YOLO labels"))
    add_bench_arguments(sub.add_parser("bench", help="benchmarks that print figures"))
    return parser


def cmd_scenes(args: argparse.Namespace) -> int:
    """``desk-tamp scenes``: list the built-in scenes with a line each."""
    from desk_tamp.scene.builtin import DEFAULT_SCENE, builtin_descriptions

    for name, description in builtin_descriptions():
        mark = " (default)" if name == DEFAULT_SCENE else ""
        print(f"{name:<8} {description}{mark}")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``desk-tamp`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from desk_tamp.cli.bench import cmd_bench
    from desk_tamp.cli.dataset import cmd_dataset
    from desk_tamp.cli.perceive import cmd_perceive
    from desk_tamp.cli.plan import cmd_plan
    from desk_tamp.cli.run import cmd_run

    handlers = {"plan": cmd_plan, "run": cmd_run, "perceive": cmd_perceive, "scenes": cmd_scenes,
                "bench": cmd_bench, "dataset": cmd_dataset}
    try:
        return handlers[args.command](args)
    except InputError as err:
        print(f"desk-tamp: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except DeskTampError as err:
        print(f"desk-tamp: {err}", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:
        # The reader went away (e.g. `| head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
