"""``desk-tamp bench ...``: the benchmarks that print figures.

The core benchmarks live in ``desk_tamp.bench`` (planning, coverage, refinement,
motion, hardware loop), the physics ones in ``desk_tamp.sim.experiments`` (rollout,
perception, and the sweeps of :mod:`desk_tamp.cli.bench_sweeps`). Each is imported
when its command runs.
"""

from __future__ import annotations

import argparse
from typing import Any

from desk_tamp.cli.args import (
    Parser,
    check_builtin_names,
    object_range,
    positive_float,
    positive_int,
    seed,
)
from desk_tamp.cli.bench_sweeps import (
    add_bench_faults_arguments,
    add_bench_primitives_arguments,
    add_bench_pry_rig_arguments,
    add_bench_scenes_arguments,
)
from desk_tamp.errors import InputError
from desk_tamp.quiet_stdout import QuietStdout


def add_bench_arguments(bench: argparse.ArgumentParser) -> None:
    """The ``bench`` subcommand's benchmarks and their arguments."""
    from desk_tamp.bench.hardware_loop import HARDWARE_LOOP_SCENE
    from desk_tamp.symbolic.solve import PLANNER_CHOICES

    bench_sub = bench.add_subparsers(dest="bench", required=True, parser_class=Parser)
    planning = bench_sub.add_parser("planning", help="symbolic plan time and length")
    planning.add_argument("--runs", type=positive_int, default=5,
                          help="timed runs per problem; the median is reported (default: 5)")
    planning.add_argument("--sizes", type=positive_int, nargs="+", default=[10, 20, 40, 80],
                          help="random desk sizes (default: 10 20 40 80)")
    planning.add_argument("--seeds", type=positive_int, default=3,
                          help="random desks per size (default: 3)")
    planning.add_argument("--planners", nargs="+", choices=PLANNER_CHOICES,
                          default=list(PLANNER_CHOICES),
                          help="backends to compare (default: auto pyperplan fd)")
    planning.add_argument("--time-limit", type=positive_float, default=10.0, metavar="SECONDS",
                          help="planner time limit per call (default: 10)")
    planning.add_argument("--json", action="store_true", help="print the records as JSON")
    coverage = bench_sub.add_parser("coverage", help="random varied desks: valid, solved, "
                                                     "refined; every failure explained")
    coverage.add_argument("--desks", type=positive_int, default=50,
                          help="number of random desks (default: 50)")
    coverage.add_argument("--objects", type=object_range, default=(1, 20), metavar="A-B",
                          help="objects per desk, drawn uniformly from A to B (default: 1-20)")
    coverage.add_argument("--seed", type=int, default=0, help="seed of the desks (default: 0)")
    coverage.add_argument("--symbolic-only", action="store_true",
                          help="plan symbolically only; skip refinement")
    coverage.add_argument("--planner", choices=PLANNER_CHOICES, default="auto",
                          help="symbolic planner backend (default: auto)")
    coverage.add_argument("--time-limit", type=positive_float, default=10.0, metavar="SECONDS",
                          help="planner time limit per call (default: 10)")
    coverage.add_argument("--json", action="store_true", help="print the records as JSON")
    refinement = bench_sub.add_parser("refinement",
                                      help="scene -> timed trajectories; motion time")
    refinement.add_argument("scenes", nargs="*", help="built-in scenes (default: the 36 paper "
                                                      "scenes)")
    refinement.add_argument("--seed", type=seed, default=0, help="seed of the motion planner")
    rollout = bench_sub.add_parser("rollout", help="pybullet rollouts: verdict, wall time, "
                                                   "real-time factor")
    rollout.add_argument("scenes", nargs="*", help="built-in scenes (default: C211 C221 C331 "
                                                   "C351 demo)")
    rollout.add_argument("--seed", type=seed, default=0, help="seed of the rollouts")
    rollout.add_argument("--json", action="store_true", help="print the records as JSON")
    rollout.add_argument("--perception", action="store_true",
                         help="plan from the rendered desk camera, as run --perception")
    rollout.add_argument("--attempts", type=positive_int, default=3, metavar="N",
                         help="tries per ground action, as run --attempts (default: 3)")
    rollout.add_argument("--pads", action="store_true",
                         help="simulate the gripper with fingertip pads (the pry's)")
    add_bench_scenes_arguments(bench_sub.add_parser(
        "scenes", help="the 36 paper scenes x seeds, perturbed, beside the paper's table"))
    add_bench_primitives_arguments(bench_sub.add_parser(
        "primitives", help="the paper's primitive studies in physics, beside its numbers"))
    add_bench_pry_rig_arguments(bench_sub.add_parser(
        "pry-rig", help="one book pry on a minimal desk, traced phase by phase"))
    add_bench_faults_arguments(bench_sub.add_parser(
        "faults", help="scenes under injected faults, with and without recovery, "
                       "verdicts cross-checked"))
    hardware_loop = bench_sub.add_parser(
        "hardware-loop", help="servo-loop jitter against the pybullet RobotLink; pre-flight "
                              "time per trajectory")
    hardware_loop.add_argument("scene", nargs="?", default=HARDWARE_LOOP_SCENE,
                               help="built-in scene whose whole plan is streamed (default: "
                                    f"{HARDWARE_LOOP_SCENE})")
    hardware_loop.add_argument("--seed", type=seed, default=0, help="seed of the motion planner")
    hardware_loop.add_argument("--json", action="store_true", help="print the record as JSON")
    bench_perception = bench_sub.add_parser("perception",
                                            help="perception time and per-class accuracy")
    add_bench_perception_arguments(bench_perception)


def cmd_bench(args: argparse.Namespace) -> int:
    """``desk-tamp bench ...``: run a benchmark and print its figures."""
    if args.bench in ("scenes", "primitives", "faults", "pry-rig"):
        from desk_tamp.cli.bench_sweeps import (
            cmd_bench_faults,
            cmd_bench_primitives,
            cmd_bench_pry_rig,
            cmd_bench_scenes,
        )

        return {"scenes": cmd_bench_scenes, "primitives": cmd_bench_primitives,
                "faults": cmd_bench_faults, "pry-rig": cmd_bench_pry_rig}[args.bench](args)
    if args.bench == "perception":
        return cmd_bench_perception(args)
    if args.bench == "hardware-loop":
        from desk_tamp.bench.hardware_loop import run_hardware_loop_bench
        from desk_tamp.scene.builtin import BUILTIN_NAMES

        if args.scene not in BUILTIN_NAMES:
            raise InputError("scene", f"{args.scene!r} is not a built-in scene; see "
                                      "'desk-tamp scenes'")
        return run_hardware_loop_bench(name=args.scene, seed=args.seed, as_json=args.json)
    if args.bench in ("refinement", "rollout"):
        check_builtin_names(args.scenes)
    if args.bench == "rollout":
        return _bench_rollout(args)
    if args.bench == "coverage":
        if args.seed < 0:
            raise InputError("--seed", f"{args.seed} is not valid; valid: a non-negative integer")
        from desk_tamp.bench.coverage import run_coverage_bench

        return run_coverage_bench(desks=args.desks, objects=args.objects, seed=args.seed,
                                  planner=args.planner, time_limit_s=args.time_limit,
                                  refine=not args.symbolic_only, as_json=args.json)
    if args.bench == "refinement":
        from desk_tamp.bench.refinement import run_refinement_bench

        return run_refinement_bench(names=args.scenes or None, seed=args.seed)
    from desk_tamp.bench.planning import run_planning_bench

    return run_planning_bench(runs=args.runs, sizes=args.sizes, seeds=args.seeds,
                              planners=args.planners, time_limit_s=args.time_limit,
                              as_json=args.json)


def _bench_rollout(args: argparse.Namespace) -> int:
    """``bench rollout``: the physics rollouts, observed by perception with --perception."""
    with QuietStdout():
        from desk_tamp.sim.experiments.rollout_bench import run_rollout_bench
    observer_for, observation = None, ""
    if args.perception:
        from desk_tamp.cli.observers import PERCEPTION_OBSERVATION, perception_observer

        def observer_for(scene: Any) -> Any:
            return perception_observer(scene, seed=args.seed)

        observation = PERCEPTION_OBSERVATION
    return run_rollout_bench(names=tuple(args.scenes) or None, seed=args.seed,
                             as_json=args.json, observer_for=observer_for,
                             observation=observation, max_attempts=args.attempts,
                             pads=args.pads)


def add_bench_perception_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``bench perception`` subcommand's arguments (call with its sub-parser)."""
    parser.add_argument("scenes", nargs="*", help="built-in scenes (default: the 36 paper "
                                                  "scenes)")
    parser.add_argument("--seeds", type=seed, nargs="+", default=[0, 1, 2],
                        help="world and depth-noise seeds per scene (default: 0 1 2)")
    parser.add_argument("--no-plan", action="store_true",
                        help="skip the symbolic-plan comparison")
    parser.add_argument("--random", type=int, default=None, metavar="N",
                        help="score N generated desks (as 'desk-tamp dataset' draws them) "
                             "instead of the built-in scenes")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="with --random: the desks' seed (default: 0)")
    parser.add_argument("--json", action="store_true", help="print the records as JSON")


def cmd_bench_perception(args: argparse.Namespace) -> int:
    """``desk-tamp bench perception``: render each scene x seed, perceive, score, print."""
    from desk_tamp.sim.experiments.perception_bench import run_perception_bench

    check_builtin_names(args.scenes)
    if args.random is not None:
        return _bench_random(args)

    def render(scene: Any, seed: int) -> Any:
        with QuietStdout():  # pybullet prints its build time on import
            from desk_tamp.sim.desk_snapshot import render_snapshot

            return render_snapshot(scene, seed=seed)

    return run_perception_bench(render=render, names=args.scenes or None, seeds=args.seeds,
                                plan=not args.no_plan, as_json=args.json)


def _bench_random(args: argparse.Namespace) -> int:
    """``bench perception --random N``: the desks ``desk-tamp dataset`` would write."""
    from desk_tamp.dataset import MAX_DESKS, generated_desks, render_desk
    from desk_tamp.sim.experiments.perception_bench import run_perception_bench

    if args.scenes:
        raise InputError("scenes", "--random scores generated desks; give no scene names")
    if not 1 <= args.random <= MAX_DESKS:
        raise InputError("--random", f"{args.random}; valid: 1 to {MAX_DESKS}")
    if args.seed < 0:
        raise InputError("--seed", f"{args.seed}; valid: a non-negative integer")
    desks = list(generated_desks(args.random, seed=args.seed))
    looks = {scene.name: appearance for _, scene, appearance, _ in desks}

    def render(scene: Any, seed: int) -> Any:
        with QuietStdout():
            return render_desk(scene, looks[scene.name], seed=seed)

    return run_perception_bench(
        render=render, plan=not args.no_plan, as_json=args.json,
        frames=[(scene, render_seed) for _, scene, _, render_seed in desks],
        title=f"{args.random} generated desks, seed {args.seed}")
