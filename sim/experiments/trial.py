"""One experiment trial: a scene, a seed and a primitive variant, rolled out in pybullet.

A :class:`TrialSpec` is plain, picklable data (the scene as JSON text), so a worker
process can run it with :func:`run_trial` and the sweep can compare a stored record's
spec with the one it is asked to run.

Variants of a primitive (:class:`Overrides`, plain data in the spec) become the
primitives' parameters of the trial (:meth:`Overrides.primitive_params`: the paper's
:class:`~desk_tamp.primitives.registry.PrimitiveParams` with ``dataclasses.replace``
applied), passed to the rollout; nothing is patched, so the refined motion is exactly
what the primitive plans with that parameter. A grasp *offset* is modelled as a
perception error: the planner observes the target object displaced by the offset (in
the object's own frame), while physics keeps the true pose, so the gripper comes down
off-centre by that much.

While an action executes, the target object's height is read from pybullet (read
only) at the executor's progress callbacks (every 0.1 s of simulated time), so a
failed grasp (never lifted) can be told from a failed placement (lifted, then not
where it should be).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from desk_tamp.execution.loop import RolloutEvent
from desk_tamp.execution.report import rollout_record
from desk_tamp.geometry import Pose2D
from desk_tamp.primitives.registry import DEFAULT_PRIMITIVE_PARAMS, PrimitiveParams
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import Scene
from desk_tamp.sim.experiments.faults import FaultInjector, Faults
from desk_tamp.sim.experiments.fingerprint import platform_fingerprint
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.rollout import GROUND_TRUTH, rollout
from desk_tamp.sim.world import SimWorld

LIFT_DETECT_M = 0.05
"""A target whose centre rose this much above its start during an action was carried (m).

Above the push-grasp's 0.03 m clearance lift, so a ruler that slips out right after that
lift counts as a failed grasp, not a failed placement; every carrying lift is >= 0.15 m."""


@dataclass(frozen=True)
class Overrides:
    """Primitive parameters to use instead of the defaults (None keeps the default)."""

    grasp_depth_factor: float | None = None
    """Contact grasp depth below the object's top, in object heights."""
    paper_grasp_position_m: float | None = None
    """Paper grasp position: from the long edge inward to where the inner open fingertip
    touches down (m)."""
    pry_angle_deg: float | None = None
    """Prying angle (deg) instead of asin(thickness / 0.095 m)."""

    def primitive_params(self) -> PrimitiveParams:
        """The paper's primitive parameters with these overrides applied."""
        p = DEFAULT_PRIMITIVE_PARAMS
        if self.grasp_depth_factor is not None:
            p = dataclasses.replace(p, contact_grasp=dataclasses.replace(
                p.contact_grasp, grasp_depth_factor=float(self.grasp_depth_factor)))
        if self.paper_grasp_position_m is not None:
            p = dataclasses.replace(p, paper=dataclasses.replace(
                p.paper, grasp_position_m=float(self.paper_grasp_position_m)))
        if self.pry_angle_deg is not None:
            p = dataclasses.replace(p, pry=dataclasses.replace(
                p.pry, prying_angle_rad=math.radians(float(self.pry_angle_deg))))
        return p


@dataclass(frozen=True)
class TrialSpec:
    """What one trial runs.

    ``key`` is unique within a sweep and safe as a file name; ``study`` names the table
    it belongs to; ``labels`` are its factors (name, value) for the tables;
    ``scene_json`` is the (already perturbed) scene file text; ``seed`` seeds the
    rollout; ``target`` is the object the study is about (tracked, and offset by
    ``grasp_offset_m`` = (along its length, along its width) in m, in its own frame);
    ``perturbation`` records how the scene was perturbed; ``max_attempts`` bounds the
    tries per ground action (1, as the paper's tables count: a failed step fails the
    trial; more lets the rollout recover).
    """

    study: str
    key: str
    scene_json: str
    seed: int
    labels: tuple[tuple[str, Any], ...] = ()
    overrides: Overrides = field(default_factory=Overrides)
    target: str | None = None
    grasp_offset_m: tuple[float, float] = (0.0, 0.0)
    perturbation: str = "{}"
    max_attempts: int = 1
    faults: Faults | None = None
    """Faults to inject (:mod:`.faults`); None: a plain trial, no hooks, no cross-check."""

    def record(self) -> dict[str, Any]:
        """The spec as JSON-ready data (what a stored record is compared against)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))


TRIAL_MODULES = ("faults.py", "crosscheck.py", "perturb.py", "trial.py")
"""Modules of ``desk_tamp.sim.experiments`` that change what a trial does or records."""


def code_fingerprint() -> str:
    """A short hash of every ``.py`` file of ``desk_tamp`` and ``desk_tamp.sim``.

    Stored in each record, so a report can say when its records come from different
    versions of the code (a sweep resumed after the physics changed). This experiment
    harness itself (``desk_tamp.sim.experiments``) is left out, reporting changes no
    trial, except the modules that act on a trial (:data:`TRIAL_MODULES`).
    """
    import desk_tamp
    import desk_tamp.sim

    digest = hashlib.sha256()
    roots = {Path(desk_tamp.__file__).parent, Path(desk_tamp.sim.__file__).parent}
    for root in sorted(roots):
        for path in sorted(root.rglob("*.py")):
            parts = path.relative_to(root).parts
            if parts[0] == "experiments" and parts[-1] not in TRIAL_MODULES:
                continue
            digest.update(str(path.relative_to(root)).encode("utf-8"))
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def offset_object(scene: Scene, object_id: str, offset_m: tuple[float, float]) -> Scene:
    """``scene`` with ``object_id`` moved by ``offset_m`` in its own frame (m), unvalidated.

    Used as what the planner *observes* (a perception error); physics is untouched.
    """
    obj = scene.get(object_id)
    c, s = math.cos(obj.pose.yaw_rad), math.sin(obj.pose.yaw_rad)
    dx, dy = offset_m
    pose = Pose2D(obj.pose.x_m + c * dx - s * dy, obj.pose.y_m + s * dx + c * dy,
                  obj.pose.yaw_rad)
    moved = dataclasses.replace(obj, pose=pose)
    return dataclasses.replace(scene, objects=tuple(moved if o.id == object_id else o
                                                    for o in scene.objects))


class _Tracker:
    """Observer and event hook of one trial: offsets the target, records its height."""

    def __init__(self, target: str | None, offset_m: tuple[float, float]) -> None:
        self.target, self.offset_m = target, offset_m
        self.world: SimWorld | None = None
        self.start_z_m: float | None = None
        self.max_rise_m: dict[int, float] = {}
        self._planned: dict[int, tuple[str, Pose2D]] = {}
        #: Per place-paper action index: (centre error m, yaw error rad) after it.
        self.placement_errors: dict[int, tuple[float, float]] = {}

    def observe(self, world: SimWorld) -> Scene:
        self.world = world
        if self.target is not None and self.start_z_m is None:
            self.start_z_m = self._z_m()
        scene = read_state(world).scene
        if self.target is not None and any(self.offset_m) and self.target in scene:
            scene = offset_object(scene, self.target, self.offset_m)
        return scene

    def _z_m(self) -> float | None:
        if self.world is None or self.target not in self.world.objects:
            return None
        obj = self.world.objects[self.target]
        bc = self.world.sim.bc
        zs = [bc.getBasePositionAndOrientation(obj.body_id)[0][2] if link < 0
              else bc.getLinkState(obj.body_id, link)[0][2] for link in obj.link_indices]
        return float(np.mean(zs))

    def on_event(self, event: RolloutEvent) -> None:
        self._track_paper_place(event)
        if event.stage != "action" or self.start_z_m is None:
            return
        z = self._z_m()
        if z is not None:
            rise = z - self.start_z_m
            self.max_rise_m[event.index] = max(self.max_rise_m.get(event.index, -math.inf), rise)


    def _track_paper_place(self, event: RolloutEvent) -> None:
        """For every place-paper: the sheet's read-back pose after the action against the
        planned one (centred on the target with its yaw, as read back before it)."""
        if self.world is None or not event.text.startswith("place-paper "):
            return
        args = event.text.split()[1:]
        if event.stage == "action" and event.index not in self._planned:
            state = read_state(self.world)
            self._planned[event.index] = (args[0], state.get(args[2]).pose)
        elif event.stage == "done" and event.index in self._planned:
            sheet, planned = self._planned[event.index]
            pose = read_state(self.world).get(sheet).pose
            turn = (pose.yaw_rad - planned.yaw_rad + math.pi / 2) % math.pi - math.pi / 2
            self.placement_errors[event.index] = (
                math.hypot(pose.x_m - planned.x_m, pose.y_m - planned.y_m), abs(turn))


def classify(record: dict[str, Any], *, target: str | None) -> str:
    """How a trial ended for its target: "success", "grasp", "placement", "planning", "other".

    success: every action on the target succeeded and its goal atoms hold;
    planning: no plan or refinement was found for an action on it;
    grasp: the action on the target failed without lifting it ``LIFT_DETECT_M``;
    placement: it was lifted, then did not end where the action should have put it;
    other: something else failed first (another object's action).
    """
    objects = {o["id"]: o for o in record["objects"]}
    if target is None:
        return "success" if record["tidy"] else "other"
    on_target = [a for a in record["actions"] if target.lower() in a["objects"]]
    failed = [a for a in on_target if a["status"] == "failed"]
    if failed:
        rise = failed[0].get("target_max_rise_m")
        return "placement" if rise is not None and rise >= LIFT_DETECT_M else "grasp"
    if objects.get(target, {}).get("goal_met"):
        return "success"
    if record["status"] == "no plan":
        return "planning"
    return "other"


def run_trial(spec: TrialSpec, *, report_dir: Path | None = None) -> dict[str, Any]:
    """Roll out ``spec`` (pybullet DIRECT) and return its JSON-ready record; with
    ``report_dir`` also write the rollout report there (:mod:`desk_tamp.sim.rollout_report`).

    The record is :func:`desk_tamp.execution.report.rollout_record` plus ``spec``, ``study``,
    ``key``, ``labels``, each action's ``target_max_rise_m`` (m), each place-paper's
    ``placement_error_m`` and ``placement_error_deg`` (the sheet's read-back centre and
    yaw after it against the planned pose: centred on its target, square with it), the
    ``outcome``
    (:func:`classify`), the OCRTOC-style ``scene_score`` (fraction of objects whose goal
    atoms hold), ``placements`` (objects whose goal atoms hold at the end) and ``code``
    (:func:`code_fingerprint`).
    """
    start = time.perf_counter()
    code = code_fingerprint()
    scene = scene_from_dict(json.loads(spec.scene_json))
    tracker = _Tracker(spec.target, spec.grasp_offset_m)
    observation = GROUND_TRUTH
    if any(spec.grasp_offset_m):
        observation += (f", {spec.target} observed offset by ({spec.grasp_offset_m[0]:+.4f}, "
                        f"{spec.grasp_offset_m[1]:+.4f}) m in its own frame")
    injector: FaultInjector | None = None
    observe = tracker.observe
    if spec.faults is not None:
        injector = FaultInjector(spec.faults, scene_name=scene.name, seed=spec.seed)
        observe = injector.observer(tracker.observe)
        if spec.faults.noise:
            observation += ", poses observed with Gaussian noise (3 mm, 2°)"
    result = rollout(scene, seed=spec.seed, observe=observe,
                     observation=observation, max_attempts=spec.max_attempts,
                     on_event=tracker.on_event, params=spec.overrides.primitive_params(),
                     hooks=injector, report_dir=report_dir)
    record = rollout_record(result)
    if injector is not None:
        record["injected"] = injector.record()
    for action in record["actions"]:
        rise = tracker.max_rise_m.get(action["index"])
        action["target_max_rise_m"] = rise if rise is None or math.isfinite(rise) else None
        if action["index"] in tracker.placement_errors:
            error_m, error_rad = tracker.placement_errors[action["index"]]
            action["placement_error_m"] = error_m
            action["placement_error_deg"] = math.degrees(error_rad)
    met = [o["goal_met"] for o in record["objects"]]
    record.update(
        study=spec.study, key=spec.key, labels=dict(spec.labels), spec=spec.record(),
        outcome=classify(record, target=spec.target),
        scene_score=sum(met) / len(met) if met else 1.0, placements=sum(met), code=code,
        platform=platform_fingerprint(), trial_wall_s=time.perf_counter() - start)
    return record
