"""The ``desk-tamp`` command line: plan a desk, run it in physics, list desks, benchmarks.

Exit codes: 0 success (``run``: the desk ends tidy); 1 no plan (unsolvable or timed
out), or for ``run`` an action failed or the desk is not tidy; 2 bad input, with one
line on stderr naming the field and what would be valid.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any, NoReturn

from desk_tamp.cli_args import seed
from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.quiet_stdout import QuietStdout

EXIT_OK = 0
EXIT_NO_PLAN = 1
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message} (see '{self.prog} --help')\n")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def _fraction(text: str) -> float:
    value = _positive_float(text)
    if value > 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _object_range(text: str) -> tuple[int, int]:
    low, sep, high = text.partition("-")
    try:
        bounds = (int(low), int(high if sep else low))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a range A-B of object counts") from None
    if not 1 <= bounds[0] <= bounds[1] <= 200:
        raise argparse.ArgumentTypeError(f"must be A-B with 1 <= A <= B <= 200, got {text!r}")
    return bounds


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``desk-tamp`` and its subcommands."""
    from desk_tamp.symbolic.solve import PLANNER_CHOICES

    parser = _Parser(prog="desk-tamp", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    plan = sub.add_parser("plan", help="plan the tidy-up of a desk and print the actions")
    plan.add_argument("scene", nargs="?", default=None,
                      help="a scene file or a built-in name (default: the built-in default)")
    plan.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    plan.add_argument("--emit-pddl", metavar="DIR", type=Path,
                      help="write domain.pddl and problem.pddl into DIR")
    plan.add_argument("--planner", choices=PLANNER_CHOICES, default="auto",
                      help="symbolic planner backend: auto picks pyperplan (in-process) or "
                           "Fast Downward by the size of each independent part (default: "
                           "auto)")
    plan.add_argument("--time-limit", type=_positive_float, default=10.0, metavar="SECONDS",
                      help="wall-time limit of the planner call (default: 10)")
    plan.add_argument("--symbolic-only", action="store_true",
                      help="skip geometric refinement: print the symbolic plan only")
    plan.add_argument("--out", metavar="FILE", type=Path,
                      help="write the full timed trajectory (JSON) to FILE")
    plan.add_argument("--speed", type=_fraction, default=1.0, metavar="FRACTION",
                      help="scale of the joint velocity limits, 0 < f <= 1 (acceleration by "
                           "f²; default: 1)")
    plan.add_argument("--seed", type=seed, default=0, help="seed of the motion planner")
    plan.add_argument("--show", metavar="FILE.png", type=Path,
                      help="draw the desk and the plan's numbered actions (top-down) to FILE.png")

    run = sub.add_parser("run", help="plan, refine and execute a desk in pybullet or on the "
                                     "UR5e; judge it")
    run.add_argument("scene", nargs="?", default=None,
                     help="scene file or built-in name (default: the demo desk)")
    run.add_argument("--seed", type=seed, default=0,
                     help="seed of the motion planner and the world's random parts")
    run.add_argument("--json", action="store_true", help="machine-readable record on stdout")
    run.add_argument("--gui", action="store_true", help="show the pybullet GUI (needs a display)")
    run.add_argument("--video", metavar="FILE", type=Path,
                     help="record the rollout to FILE.mp4 or FILE.gif")
    run.add_argument("--report", metavar="DIR", type=Path,
                     help="write a Markdown report with images (plan, before/after each "
                          "action, timeline) into DIR")
    run.add_argument("--perception", action="store_true",
                     help="plan from the desk camera's RGB-D image (rendered, with D415 noise) "
                          "instead of the simulated state")
    run.add_argument("--feedback", choices=("state", "open-loop"), default="state",
                     help="state: observe the desk and plan each action from it (default); "
                          "open-loop: refine the whole plan once and execute it blind")
    run.add_argument("--attempts", type=_positive_int, default=3, metavar="N",
                     help="tries per ground action with state feedback: a failed action is "
                          "recovered from by observing again and replanning (default: 3; "
                          "1 stops at the first failure)")
    from desk_tamp.cli_hardware import add_hardware_run_arguments

    add_hardware_run_arguments(run)

    from desk_tamp.cli_perceive import add_bench_perception_arguments, add_perceive_arguments

    perceive = sub.add_parser("perceive", help="RGB-D snapshot (or a rendered scene) -> "
                                               "perceived scene")
    add_perceive_arguments(perceive)

    sub.add_parser("scenes", help="list the built-in scenes")

    from desk_tamp.dataset import add_dataset_arguments

    add_dataset_arguments(sub.add_parser(
        "dataset", help="seeded synthetic RGB-D desks: snapshots, ground truth, YOLO labels"))

    bench = sub.add_parser("bench", help="benchmarks that print figures")
    bench_sub = bench.add_subparsers(dest="bench", required=True, parser_class=_Parser)
    planning = bench_sub.add_parser("planning", help="symbolic plan time and length")
    planning.add_argument("--runs", type=_positive_int, default=5,
                          help="timed runs per problem; the median is reported (default: 5)")
    planning.add_argument("--sizes", type=_positive_int, nargs="+", default=[10, 20, 40, 80],
                          help="random desk sizes (default: 10 20 40 80)")
    planning.add_argument("--seeds", type=_positive_int, default=3,
                          help="random desks per size (default: 3)")
    planning.add_argument("--planners", nargs="+", choices=PLANNER_CHOICES,
                          default=list(PLANNER_CHOICES),
                          help="backends to compare (default: auto pyperplan fd)")
    planning.add_argument("--time-limit", type=_positive_float, default=10.0, metavar="SECONDS",
                          help="planner time limit per call (default: 10)")
    planning.add_argument("--json", action="store_true", help="print the records as JSON")
    coverage = bench_sub.add_parser("coverage", help="random varied desks: valid, solved, "
                                                     "refined; every failure explained")
    coverage.add_argument("--desks", type=_positive_int, default=50,
                          help="number of random desks (default: 50)")
    coverage.add_argument("--objects", type=_object_range, default=(1, 20), metavar="A-B",
                          help="objects per desk, drawn uniformly from A to B (default: 1-20)")
    coverage.add_argument("--seed", type=int, default=0, help="seed of the desks (default: 0)")
    coverage.add_argument("--symbolic-only", action="store_true",
                          help="plan symbolically only; skip refinement")
    coverage.add_argument("--planner", choices=PLANNER_CHOICES, default="auto",
                          help="symbolic planner backend (default: auto)")
    coverage.add_argument("--time-limit", type=_positive_float, default=10.0, metavar="SECONDS",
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
    rollout.add_argument("--attempts", type=_positive_int, default=3, metavar="N",
                         help="tries per ground action, as run --attempts (default: 3)")
    rollout.add_argument("--pads", action="store_true",
                         help="simulate the gripper with fingertip pads (the pry's)")
    from desk_tamp.cli_experiments import (
        add_bench_faults_arguments,
        add_bench_primitives_arguments,
        add_bench_pry_rig_arguments,
        add_bench_scenes_arguments,
    )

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
    hardware_loop.add_argument("scene", nargs="?", default="C511",
                               help="built-in scene whose whole plan is streamed (default: "
                                    "C511)")
    hardware_loop.add_argument("--seed", type=seed, default=0, help="seed of the motion planner")
    hardware_loop.add_argument("--json", action="store_true", help="print the record as JSON")
    bench_perception = bench_sub.add_parser("perception",
                                            help="perception time and per-class accuracy")
    add_bench_perception_arguments(bench_perception)
    return parser


def resolve_scene(name: str | None, *, field: str = "scene") -> Any:
    """Load ``name`` as a scene file, else as a built-in scene; None gives the default.

    An unknown name raises InputError on ``field`` (the argument that named it).
    """
    from desk_tamp.scene import load
    from desk_tamp.scene.builtin import BUILTIN_NAMES, DEFAULT_SCENE, builtin_scene

    if name is None:
        return builtin_scene(DEFAULT_SCENE)
    path = Path(name)
    if path.exists() or name.endswith(".json"):
        return load(path)
    if name in BUILTIN_NAMES:
        return builtin_scene(name)
    raise InputError(field, f"{name!r} is neither a scene file nor a built-in scene; "
                            "see 'desk-tamp scenes'")


def _display_args(step: Any) -> list[str]:
    """The objects of a step, without the domain's counters and the `table` filler slots."""
    args = list(step.key[1:])
    if step.action == "push-grasp-table-edge":
        # Its wait slots: `table` fills the unused ones.
        args = [args[0], *(a for a in args[1:] if a != "table")]
    return args


def _plan_record(scene: Any, scene_plan: Any) -> dict[str, Any]:
    result = scene_plan.result
    return {
        "scene": scene.name,
        "objects": len(scene.objects),
        "planner": result.planner,
        "status": result.status.value,
        "reason": result.reason,
        "planner_choice": scene_plan.choice,
        "parts": [{"objects": list(p.objects), "ground_actions": p.actions,
                   "planner": p.planner, "status": p.status.value, "time_s": p.time_s,
                   "plan_length": p.plan_length} for p in scene_plan.parts],
        "plan_time_s": result.time_s,
        "grounding_time_s": scene_plan.grounding_time_s,
        "plan_length": len(result.plan),
        "plan": [{"action": s.action, "args": list(s.args),
                  "objects": _display_args(s)} for s in result.plan],
        "valid": scene_plan.replay.goal_reached if scene_plan.replay else None,
        "notes": list(scene_plan.grounding.notes),
        "cut_by_time_limit": result.cut_by_time_limit,
    }


def _write_pddl(directory: Path, problem: str) -> None:
    from desk_tamp.symbolic.pddl import domain_text

    if directory.exists() and not directory.is_dir():
        raise InputError("--emit-pddl", f"{str(directory)!r} exists and is not a directory")
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in (("domain.pddl", domain_text()), ("problem.pddl", problem)):
        tmp = directory / f".{name}.tmp"
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(directory / name)


def cmd_plan(args: argparse.Namespace) -> int:
    """``desk-tamp plan``: ground, plan, replay, and (unless --symbolic-only) refine."""
    from desk_tamp.symbolic.solve import plan_scene

    scene = resolve_scene(args.scene)
    if args.out is not None and args.symbolic_only:
        raise InputError("--out", "needs refinement; drop --symbolic-only")
    if args.out is not None and args.out.is_dir():
        raise InputError("--out", f"{str(args.out)!r} is a directory; give a file name")
    if args.show is not None:
        from desk_tamp.viz.plan_picture import check_show_path

        check_show_path(args.show)
    scene_plan = plan_scene(scene, planner=args.planner, time_limit_s=args.time_limit)
    if args.emit_pddl is not None:
        _write_pddl(args.emit_pddl, scene_plan.grounding.problem_pddl())
    record = _plan_record(scene, scene_plan)
    symbolic_ok = bool(scene_plan.result.solved and scene_plan.replay
                       and scene_plan.replay.goal_reached)
    tamp = None
    if symbolic_ok and not args.symbolic_only:
        from desk_tamp.refine.tamp import plan_and_refine

        tamp = plan_and_refine(scene, planner=args.planner, time_limit_s=args.time_limit,
                               speed_fraction=args.speed, seed=args.seed)
        record["refinement"] = _refinement_record(tamp)
        if args.out is not None and tamp.status.value == "solved":
            tamp.trajectory().save(args.out)
    if args.show is not None:
        record["picture"] = _show_plan(args.show, scene, scene_plan, tamp)
    if args.json:
        print(json.dumps(record, indent=2))
    else:
        _print_plan(scene, scene_plan)
        if tamp is not None:
            _print_refinement(tamp)
    if not symbolic_ok:
        return EXIT_NO_PLAN
    return EXIT_OK if tamp is None or tamp.status.value == "solved" else EXIT_NO_PLAN


def _show_plan(path: Path, scene: Any, scene_plan: Any, tamp: Any) -> str:
    """Draw the plan (refined actions with their sketches when refined) to ``path``."""
    from desk_tamp.viz.plan_picture import PlannedAction, draw_plan

    if tamp is not None:
        actions = [PlannedAction(a.step, a.sketch) for a in tamp.actions]
        title = f"scene {scene.name}: refinement {tamp.status.value}, {len(actions)} actions"
        if tamp.status.value != "solved":
            title += f"\n{tamp.reason[:90]}"
    else:
        actions = [PlannedAction(step) for step in scene_plan.result.plan]
        title = f"scene {scene.name}: {scene_plan.result.status.value}, {len(actions)} " \
                "actions (symbolic)"
    stack = scene_plan.grounding.stack
    order = [o for o in (stack.base, *stack.stacked) if o is not None]
    order += [a for action in actions for a in action.step.args if a in stack.movers]
    goal = scene_plan.grounding.goal
    draw_plan(scene, actions, path=path, goal=goal, stack_order=list(dict.fromkeys(order)),
              title=title)
    return str(path)


def _print_plan(scene: Any, scene_plan: Any) -> None:
    result = scene_plan.result
    head = (f"scene {scene.name}: {len(scene.objects)} objects; "
            f"{result.status.value} in {1000 * result.time_s:.1f} ms "
            f"(+ grounding {1000 * scene_plan.grounding_time_s:.1f} ms)")
    print(head + (f", {len(result.plan)} actions" if result.solved else ""))
    print(f"planner: {scene_plan.choice}")
    for i, step in enumerate(result.plan, start=1):
        print(f"{i:3d}. {step.action:<22} {' '.join(_display_args(step))}")
    for note in scene_plan.grounding.notes:
        print(f"note: {note}")
    if not result.solved:
        print(f"no plan: {result.reason}")
    elif scene_plan.replay is not None and not scene_plan.replay.goal_reached:
        print(f"plan rejected by replay: {scene_plan.replay.reason}")


def _refinement_record(tamp: Any) -> dict[str, Any]:
    return {
        "status": tamp.status.value,
        "reason": tamp.reason,
        "time_s": tamp.time_s,
        "motion_duration_s": tamp.trajectory().duration_s,
        "actions": [{"action": a.step.action, "objects": _display_args(a.step),
                     "variant": a.variant, "segments": a.segments,
                     "duration_s": a.trajectory.duration_s, "planning_time_s": a.timing.total_s,
                     "alternatives_tried": a.sketches_tried} for a in tamp.actions],
        "failures": [f.summary() for f in tamp.failures],
        "replans": len(tamp.symbolic) - 1,
        "cut_by_time_limit": tamp.cut_by_time_limit,
    }


def _print_refinement(tamp: Any) -> None:
    print(f"refinement: {tamp.status.value} in {tamp.time_s:.2f} s, motion "
          f"{tamp.trajectory().duration_s:.1f} s, {len(tamp.symbolic) - 1} replans")
    for i, a in enumerate(tamp.actions, start=1):
        print(f"{i:3d}. {a.step.action:<22} {' '.join(_display_args(a.step)):<18} "
              f"{a.segments:2d} segments {a.trajectory.duration_s:6.2f} s motion "
              f"{1000 * a.timing.total_s:7.0f} ms planning  [{a.variant}]")
    for failure in tamp.failures:
        print(f"replanned around: {failure.summary()}")
    if tamp.status.value != "solved":
        print(f"refinement failed: {tamp.reason}")


def cmd_run(args: argparse.Namespace) -> int:
    """``desk-tamp run``: plan, refine, execute (pybullet or the UR5e), print each action
    and the verdict."""
    from desk_tamp.cli_hardware import check_run_options, cmd_run_ur5e, preflight_for

    scene = resolve_scene(args.scene)
    check_run_options(args)
    if args.executor == "ur5e":
        return cmd_run_ur5e(args, scene)
    if args.video is not None and args.video.suffix.lower() not in (".mp4", ".gif"):
        raise InputError("--video", f"{str(args.video)!r} has no video extension; valid: "
                                    "FILE.mp4 or FILE.gif")
    preflight = preflight_for(args, scene, behind_base=args.perception)
    with QuietStdout():
        from desk_tamp.execution.loop import Feedback, RolloutStatus
        from desk_tamp.execution.report import ProgressDisplay, print_rollout, rollout_record
        from desk_tamp.sim.rollout import rollout

    observe = None
    if args.perception:
        from desk_tamp.cli_perceive import PERCEPTION_OBSERVATION, perception_observer

        observe = perception_observer(scene, seed=args.seed)
    with QuietStdout():
        result = rollout(scene, seed=args.seed, gui=args.gui, video_path=args.video,
                         feedback=Feedback(args.feedback), observe=observe,
                         clear_view=args.perception,
                         observation=PERCEPTION_OBSERVATION if args.perception else "",
                         max_attempts=args.attempts, speed_fraction=preflight.speed_fraction,
                         workspace=preflight.workspace, report_dir=args.report,
                         on_event=ProgressDisplay(sys.stderr))
    if args.json:
        print(json.dumps(rollout_record(result), indent=2))
    else:
        print_rollout(result)
    if result.status is RolloutStatus.REFUSED:
        return EXIT_BAD_INPUT
    return EXIT_OK if result.tidy else EXIT_NO_PLAN


def cmd_scenes(args: argparse.Namespace) -> int:
    """``desk-tamp scenes``: list the built-in scenes with a line each."""
    from desk_tamp.scene.builtin import DEFAULT_SCENE, builtin_descriptions

    for name, description in builtin_descriptions():
        mark = " (default)" if name == DEFAULT_SCENE else ""
        print(f"{name:<8} {description}{mark}")
    return EXIT_OK


def cmd_bench(args: argparse.Namespace) -> int:
    """``desk-tamp bench ...``: run a benchmark and print its figures."""
    if args.bench in ("scenes", "primitives", "faults"):
        from desk_tamp.cli_experiments import (
            cmd_bench_faults,
            cmd_bench_primitives,
            cmd_bench_scenes,
        )

        return {"scenes": cmd_bench_scenes, "primitives": cmd_bench_primitives,
                "faults": cmd_bench_faults}[args.bench](args)
    if args.bench == "pry-rig":
        from desk_tamp.cli_experiments import cmd_bench_pry_rig

        return cmd_bench_pry_rig(args)
    if args.bench == "perception":
        from desk_tamp.cli_perceive import cmd_bench_perception

        return cmd_bench_perception(args)
    if args.bench == "hardware-loop":
        from desk_tamp.bench.hardware_loop import run_hardware_loop_bench
        from desk_tamp.scene.builtin import BUILTIN_NAMES

        if args.scene not in BUILTIN_NAMES:
            raise InputError("scene", f"{args.scene!r} is not a built-in scene; see "
                                      "'desk-tamp scenes'")
        return run_hardware_loop_bench(name=args.scene, seed=args.seed, as_json=args.json)
    if args.bench in ("refinement", "rollout"):
        from desk_tamp.scene.builtin import BUILTIN_NAMES

        unknown = [n for n in args.scenes if n not in BUILTIN_NAMES]
        if unknown:
            raise InputError("scenes", f"{unknown[0]!r} is not a built-in scene; see "
                                       "'desk-tamp scenes'")
    if args.bench == "rollout":
        with QuietStdout():
            from desk_tamp.sim.bench import run_rollout_bench
        return run_rollout_bench(names=tuple(args.scenes) or None, seed=args.seed,
                                 as_json=args.json, perception=args.perception,
                                 max_attempts=args.attempts, pads=args.pads)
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


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``desk-tamp`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from desk_tamp.cli_perceive import cmd_perceive
    from desk_tamp.dataset import cmd_dataset

    handlers = {"plan": cmd_plan, "run": cmd_run, "perceive": cmd_perceive, "scenes": cmd_scenes,
                "bench": cmd_bench, "dataset": cmd_dataset}
    try:
        return handlers[args.command](args)
    except InputError as err:
        print(f"desk-tamp: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except DeskTampError as err:
        print(f"desk-tamp: {err}", file=sys.stderr)
        return EXIT_NO_PLAN
    except BrokenPipeError:
        # The reader went away (e.g. `| head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
