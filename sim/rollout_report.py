"""A rollout report (``desk-tamp run --report DIR``): one Markdown page with images.

``DIR/report.md`` shows the verdict, the first plan drawn top-down
(:mod:`desk_tamp.viz.plan_picture`), and per executed action the overhead images before
and after it, its result, its problems and whether it was tried again, then a timeline
(``timeline.png``) of the joint speeds against their limits, the gripper commands and the
phases in which the robot touches something other than itself. The overhead images come
from the desk camera (a D415 model :data:`OVERHEAD_HEIGHT_M` above the table's centre,
looking down) with the arm left out of the picture; the timeline samples the
simulation every :data:`SAMPLE_PERIOD_S`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from desk_tamp.errors import InputError
from desk_tamp.robot import JointLimits
from desk_tamp.sim.camera import Renderer, d415_intrinsics, render, top_down_pose
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.rollout_video import robot_touches
from desk_tamp.sim.world import SimWorld
from desk_tamp.viz.plan_picture import PlannedAction, draw_plan

REPORT_FIELD = "--report"
SAMPLE_PERIOD_S = 1.0 / 60.0
"""Timeline sampling period (s of simulated time)."""
OVERHEAD_HEIGHT_M = 0.93
"""The overhead camera's height above the table (m): the desk camera's default mount
(``desk_tamp.perception.camera.D415_DESK_MOUNT_HEIGHT_M``), which sees the whole desk."""
OVERHEAD_SIZE_PX = (320, 240)
GRIPPER_LEVEL = {"open": 0.0, "relax": 0.5, "close": 1.0}
"""Where each gripper command is drawn on the timeline's gripper axis."""


def check_report_dir(path: Path) -> None:
    """Raise :class:`InputError` unless ``path`` is, or can be made, a writable folder."""
    if path.exists() and not path.is_dir():
        raise InputError(REPORT_FIELD, f"{str(path)!r} exists and is not a folder")
    parent = path if path.exists() else path.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(REPORT_FIELD, f"folder {str(parent)!r} does not exist or is not "
                                       "writable")


@dataclass(frozen=True)
class Sample:
    """One timeline sample: simulated time (s), arm joint speeds (rad/s), the gripper
    command, and whether the robot touches anything but itself."""

    t_s: float
    qd_rad_s: tuple[float, ...]
    gripper: str
    contact: bool


class ReportLog:
    """Collects what the report shows while a rollout runs (images, samples, events)."""

    def __init__(self, world: SimWorld, robot: SimRobot, *, renderer: Renderer,
                 folder: Path) -> None:
        self.world, self.robot, self.folder = world, robot, folder
        self._renderer = renderer
        self.samples: list[Sample] = []
        self.images: dict[tuple[int, str], str] = {}
        self.action_spans: list[tuple[int, float, float]] = []
        self._next_sample_s = 0.0
        self._action_start_s = 0.0
        folder.mkdir(parents=True, exist_ok=True)
        world.sim.add_hook(self.sample)

    def sample(self) -> None:
        """Record a sample when a sampling period has passed (a step hook)."""
        sim = self.world.sim
        if sim.time_s + 1e-9 < self._next_sample_s:
            return
        self._next_sample_s = sim.time_s + SAMPLE_PERIOD_S
        contact = robot_touches(sim.bc, self.robot.body_id)
        self.samples.append(Sample(sim.time_s, tuple(map(float, self.robot.arm_qd_rad_s())),
                                   self.robot.gripper_command, contact))

    def overhead(self, name: str) -> str:
        """Render the overhead camera to ``name`` (.png in the folder) with the arm drawn
        invisible (its visual shapes' alpha set to 0 for the render, then restored: the
        desk under the arm shows; physics is untouched); returns the name."""
        scene = self.world.scene
        centre = np.asarray(scene.table.outline_m).mean(axis=0)
        w, h = OVERHEAD_SIZE_PX
        bc, body = self.world.sim.bc, self.robot.body_id
        shapes = bc.getVisualShapeData(body)
        for shape in shapes:
            bc.changeVisualShape(body, shape[1], rgbaColor=[1.0, 1.0, 1.0, 0.0])
        try:
            frame = render(bc, intrinsics=d415_intrinsics(width_px=w, height_px=h),
                           T_world_camera=top_down_pose(above_xy_m=(float(centre[0]),
                                                                    float(centre[1])),
                                                        table_z_m=scene.table.top_z_m,
                                                        height_m=OVERHEAD_HEIGHT_M),
                           renderer=self._renderer)
        finally:
            for shape in shapes:
                bc.changeVisualShape(body, shape[1], rgbaColor=list(shape[7]))
        Image.fromarray(frame.rgb).save(self.folder / name)
        return name

    def on_event(self, event: Any) -> None:
        """Take the before and after images of each action (a rollout progress callback)."""
        if event.stage == "action" and event.fraction == 0.0:
            self.images[(event.index, "before")] = self.overhead(f"action{event.index}-before.png")
            self._action_start_s = self.world.sim.time_s
        elif event.stage == "done":
            self.images[(event.index, "after")] = self.overhead(f"action{event.index}-after.png")
            self.action_spans.append((event.index, self._action_start_s, self.world.sim.time_s))


def _timeline(log: ReportLog, path: Path, *, limits: JointLimits) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([s.t_s for s in log.samples])
    qd = np.array([s.qd_rad_s for s in log.samples]).reshape(len(t), -1)
    fig, (ax, grip) = plt.subplots(2, 1, figsize=(11, 5), sharex=True,
                                   gridspec_kw={"height_ratios": [3, 1]})
    try:
        for j in range(qd.shape[1]):
            ax.plot(t, np.abs(qd[:, j]), lw=1, label=f"joint {j + 1}")
        vmax = float(np.max(limits.velocity_max))
        ax.axhline(vmax, color="k", ls="--", lw=1, label=f"limit {vmax:.2f} rad/s")
        contact = np.array([s.contact for s in log.samples])
        ax.fill_between(t, 0, vmax * 1.1, where=contact, color="orange", alpha=0.2,
                        step="post", label="robot touches\nsomething")
        for index, t0, t1 in log.action_spans:
            ax.axvline(t0, color="grey", lw=0.5)
            ax.text(0.5 * (t0 + t1), vmax * 1.05, str(index), ha="center", fontsize=8)
        ax.set_ylabel("|joint speed| (rad/s)")
        ax.set_ylim(0, vmax * 1.12)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        levels = np.array([GRIPPER_LEVEL.get(s.gripper, math.nan) for s in log.samples])
        grip.step(t, levels, where="post", color="purple")
        grip.set_yticks(list(GRIPPER_LEVEL.values()), list(GRIPPER_LEVEL))
        grip.set_ylabel("gripper")
        grip.set_xlabel("simulated time (s)")
        fig.tight_layout()
        fig.savefig(path, dpi=100)
    finally:
        plt.close(fig)


def write_report(result: Any, log: ReportLog, *, limits: JointLimits | None = None) -> Path:
    """Write ``report.md``, ``plan.png`` and ``timeline.png`` into the log's folder for the
    rollout ``result`` (a ``RolloutResult``); returns the Markdown file."""
    folder = log.folder
    lines = [f"# Rollout of {result.scene_name} (seed {result.seed})", "",
             f"**{result.status.value.upper()}**" + (f": {result.reason}" if result.reason
                                                     else ""), "",
             f"Observation: {result.observation}; feedback: {result.feedback.value}; "
             f"{len(result.actions)} actions executed, {result.failed_actions} failed; "
             f"simulated {result.sim_time_s:.1f} s.", ""]
    if result.plans and result.plans[0].actions:
        first = result.plans[0]
        draw_plan(first.scene, [PlannedAction(a.step, a.sketch) for a in first.actions],
                  path=folder / "plan.png", title=f"{result.scene_name}: first plan (next "
                                                  "action refined)")
        plan_text = ", ".join(f"{i}. {s.action} {' '.join(s.args)}"
                              for i, s in enumerate(result.first_plan, start=1))
        lines += ["## Plan", "", f"First symbolic plan: {plan_text}", "",
                  "![plan](plan.png)", ""]
    lines += ["## Actions", ""]
    for k, action in enumerate(result.actions):
        retried = any(str(later.step) == str(action.step) for later in result.actions[k + 1:])
        lines += [f"### {action.index}. {action.step} ({action.status.value})", "",
                  f"Variant: {action.variant}. Simulated {action.execution.duration_s:.2f} s, "
                  f"tracking error ≤ {1000 * action.execution.max_tracking_error_rad:.2f} mrad.",
                  ""]
        if action.problems:
            lines += [f"- problem: {p}" for p in action.problems]
            lines += ["- recovery: " + ("tried again after observing the desk" if retried
                                        else "none (not tried again)"), ""]
        before = log.images.get((action.index, "before"))
        after = log.images.get((action.index, "after"))
        if before and after:
            lines += ["| before | after |", "|---|---|",
                      f"| ![before]({before}) | ![after]({after}) |", ""]
    lines += ["## Objects at the end", "", "| object | where | goal met |", "|---|---|---|"]
    for o in result.verdict.objects:
        met = "yes" if o.goal_met else "no: " + ", ".join(o.missing)
        lines.append(f"| {o.id} | {o.placement.value} | {met} |")
    if log.samples:
        _timeline(log, folder / "timeline.png", limits=limits or JointLimits.ur5e_default())
        lines += ["", "## Timeline", "",
                  "Joint speeds against the velocity limit, contact phases shaded, action "
                  "numbers at the top; the gripper command below.", "",
                  "![timeline](timeline.png)"]
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
