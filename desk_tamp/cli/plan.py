"""``desk-tamp plan``: ground, plan, replay and (unless --symbolic-only) refine a desk;
print the actions, or the record as JSON."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from desk_tamp.cli.args import (
    EXIT_FAILED,
    EXIT_OK,
    fraction,
    positive_float,
    resolve_scene,
    seed,
)
from desk_tamp.errors import InputError


def add_plan_arguments(plan: argparse.ArgumentParser) -> None:
    """The ``plan`` subcommand's arguments (call with its sub-parser)."""
    from desk_tamp.symbolic.solve import PLANNER_CHOICES

    plan.add_argument("scene", nargs="?", default=None,
                      help="a scene file or a built-in name (default: the built-in default)")
    plan.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    plan.add_argument("--emit-pddl", metavar="DIR", type=Path,
                      help="write domain.pddl and problem.pddl into DIR")
    plan.add_argument("--planner", choices=PLANNER_CHOICES, default="auto",
                      help="symbolic planner backend: auto picks pyperplan (in-process) or "
                           "Fast Downward by the size of each independent part (default: "
                           "auto)")
    plan.add_argument("--time-limit", type=positive_float, default=10.0, metavar="SECONDS",
                      help="wall-time limit of the planner call (default: 10)")
    plan.add_argument("--symbolic-only", action="store_true",
                      help="skip geometric refinement: print the symbolic plan only")
    plan.add_argument("--out", metavar="FILE", type=Path,
                      help="write the full timed trajectory (JSON) to FILE")
    plan.add_argument("--speed", type=fraction, default=1.0, metavar="FRACTION",
                      help="scale of the joint velocity limits, 0 < f <= 1 (acceleration by "
                           "f²; default: 1)")
    plan.add_argument("--seed", type=seed, default=0, help="seed of the motion planner")
    plan.add_argument("--show", metavar="FILE.png", type=Path,
                      help="draw the desk and the plan's numbered actions (top-down) to FILE.png")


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

        check_show_path(args.show, field="--show")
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
        return EXIT_FAILED
    return EXIT_OK if tamp is None or tamp.status.value == "solved" else EXIT_FAILED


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
