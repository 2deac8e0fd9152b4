"""Reporting a run: the JSON record, the printed summary, a progress display."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from desk_tamp.execution.loop import ActionResult, RolloutEvent, RolloutResult


def _objects(step: Any) -> list[str]:
    args = list(step.key[1:])
    if step.action == "push-grasp-table-edge":
        args = [args[0], *(a for a in args[1:] if a != "table")]
    return args


def _action_record(a: ActionResult) -> dict[str, Any]:
    e = a.execution
    return {
        "index": a.index,
        "action": a.step.action,
        "objects": _objects(a.step),
        "variant": a.variant,
        "status": a.status.value,
        "problems": list(a.problems),
        "sim_time_s": e.duration_s,
        "wall_s": a.wall_s,
        "max_tracking_error_rad": e.max_tracking_error_rad,
        "rms_tracking_error_rad": e.rms_tracking_error_rad,
    }


def rollout_record(result: RolloutResult) -> dict[str, Any]:
    """A JSON-ready record of a rollout (every figure in SI units)."""
    return {
        "scene": result.scene_name,
        "seed": result.seed,
        "status": result.status.value,
        "tidy": result.tidy,
        "reason": result.reason,
        "feedback": result.feedback.value,
        "observation": result.observation,
        "planning": {"calls": len(result.plans), "time_s": result.planning_s,
                     "first_plan": [{"action": s.action, "objects": _objects(s)}
                                    for s in result.first_plan],
                     "last_status": result.plans[-1].status.value if result.plans else None},
        "actions": [_action_record(a) for a in result.actions],
        "failed_actions": result.failed_actions,
        "objects": [{"id": o.id, "placement": o.placement.value, "support": o.support,
                     "goal_met": o.goal_met, "missing": list(o.missing)}
                    for o in result.verdict.objects],
        "missing_goal": list(result.verdict.missing_goal),
        "off_table": list(result.off_table),
        "sim_time_s": result.sim_time_s,
        "execution_wall_s": result.execution_wall_s,
        "real_time_factor": result.real_time_factor,
        "max_tracking_error_rad": result.max_tracking_error_rad,
        "cut_by_time_limit": result.cut_by_time_limit,
        "preflight_s": list(result.preflight_s),
        "wall_s": result.wall_s,
    }


def print_rollout(result: RolloutResult, *, stream: TextIO | None = None,
                  clock: str = "simulated") -> None:
    """Print each action's result, every object's end state and the verdict (stdout);
    ``clock`` names the executor's time ("simulated", or "executed" on the robot)."""
    stream = stream or sys.stdout
    short = "sim" if clock == "simulated" else "run"
    print(f"scene {result.scene_name} (seed {result.seed}, feedback {result.feedback.value}): "
          f"first plan {len(result.first_plan)} actions; {len(result.plans)} planning "
          f"call(s), {result.planning_s:.2f} s planning and refining", file=stream)
    for a in result.actions:
        e = a.execution
        print(f"{a.index:3d}. {a.step.action:<22} {' '.join(_objects(a.step)):<18} "
              f"{a.status.value:<9} {e.duration_s:6.2f} s {short}  tracking max "
              f"{e.max_tracking_error_rad * 1000:5.1f} mrad", file=stream)
        for problem in a.problems:
            print(f"       {problem}", file=stream)
    for o in result.verdict.objects:
        where = o.placement.value + (f" ({o.support})" if o.support not in (None, "holder",
                                                                              "table") else "")
        mark = "ok " if o.goal_met else "NOT"
        print(f"  {mark} {o.id:<12} {where}", file=stream)
    print(f"{clock} {result.sim_time_s:.1f} s in {result.execution_wall_s:.1f} s "
          f"({result.real_time_factor:.1f}x real time); whole run {result.wall_s:.1f} s",
          file=stream)
    if result.tidy and result.failed_actions:
        print(f"recovered from {result.failed_actions} failed action(s): observed again "
              "and replanned", file=stream)
    verdict = "TIDY" if result.tidy else result.status.value.upper()
    print(f"verdict: {verdict}" + (f": {result.reason}" if result.reason else ""), file=stream)


class ProgressDisplay:
    """Rollout progress on a stream (stderr): a live line on a terminal, else a line per action."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.live = stream.isatty()
        self._last = 0.0

    def __call__(self, event: RolloutEvent) -> None:
        """Show one rollout event."""
        if event.stage in ("planning", "building", "recovering"):
            self._line(event.text, final=not self.live)
        elif event.stage == "action" and self.live:
            now = time.monotonic()
            if now - self._last >= 0.1:
                self._last = now
                bar = "#" * round(20 * event.fraction)
                self._line(f"[{event.index}/{event.total}] {event.text:<40} [{bar:<20}]")
        elif event.stage == "done" and event.result is not None:
            r = event.result
            self._line(f"[{event.index}/{event.total}] {event.text:<40} {r.status.value}",
                       final=True)

    def _line(self, text: str, *, final: bool = False) -> None:
        if self.live:
            self.stream.write("\r\x1b[2K" + text + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
