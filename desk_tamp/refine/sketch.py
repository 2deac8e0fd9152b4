"""Refine one sketch: IK, FCL-checked OMPL free motions and Cartesian lines, TOPP-RA timing.

While an object is carried (from the "close" of a sketch whose ``carried`` is set to
the next "open") it is taken out of the collision world: it moves with the gripper.
The carried object's own clearance is not checked during transport (a known gap; the
rollout's physics is the judge of what it hits).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import NO_CONTACTS, AllowedContacts
from desk_tamp.collision.world import CollisionWorld
from desk_tamp.motion.cartesian import plan_cartesian
from desk_tamp.motion.free_motion import plan_free_motion
from desk_tamp.motion.timing import time_parameterize
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, Sketch
from desk_tamp.robot import IkStatus, JointLimits, fk_tcp, ik_closest_tcp

FREE_MOTION_TIME_LIMIT_S = 0.5
"""OMPL budget per free motion (s)."""


@dataclass(frozen=True)
class SketchTiming:
    """Where the time of one sketch's refinement went (s)."""

    ompl_s: tuple[float, ...] = ()
    toppra_s: tuple[float, ...] = ()
    total_s: float = 0.0


@dataclass(frozen=True)
class SketchOutcome:
    """A refined sketch (``trajectory`` set, ``q_end_rad`` where it ends) or why not."""

    sketch: Sketch
    trajectory: Trajectory | None
    q_end_rad: NDArray[np.float64] | None
    reason: str = ""
    timing: SketchTiming = field(default_factory=SketchTiming)

    @property
    def ok(self) -> bool:
        """True when the sketch was refined into a trajectory."""
        return self.trajectory is not None


def _without(world: CollisionWorld, object_id: str) -> CollisionWorld:
    scene = world.scene
    kept = tuple(o for o in scene.objects if o.id != object_id)
    return world.with_scene(dataclasses.replace(scene, objects=kept))


def _validity(world: CollisionWorld, allowed: AllowedContacts):
    def is_valid(q: NDArray[np.float64]) -> bool:
        return not world.in_collision(q, allowed=allowed, stop_at_first=True).collides

    return is_valid


def refine_sketch(
    sketch: Sketch,
    *,
    world: CollisionWorld,
    q_start_rad: NDArray[np.float64],
    limits: JointLimits,
    speed_fraction: float,
    seed: int | None,
) -> SketchOutcome:
    """Turn ``sketch`` into a timed trajectory starting at ``q_start_rad`` (rad).

    ``world`` is the collision world of the scene before the sketch; ``speed_fraction``
    scales the joint limits (0 < f ≤ 1); ``seed`` makes OMPL repeatable.
    """
    start = time.perf_counter()
    q = np.asarray(q_start_rad, dtype=np.float64)
    trajectory = Trajectory.empty()
    previous_allowed: AllowedContacts = NO_CONTACTS
    ompl_s: list[float] = []
    toppra_s: list[float] = []

    def fail(index: int, why: str) -> SketchOutcome:
        step = sketch.steps[index]
        return SketchOutcome(sketch=sketch, trajectory=None, q_end_rad=None,
                             reason=f"step {index + 1} ({step.label}): {why}",
                             timing=SketchTiming(tuple(ompl_s), tuple(toppra_s),
                                                 time.perf_counter() - start))

    for index, step in enumerate(sketch.steps):
        if isinstance(step, Grip):
            trajectory = trajectory.then_gripper(step.command, dwell_s=step.dwell_s)
            if step.command == "close" and sketch.carried and sketch.carried in world.scene:
                world = _without(world, sketch.carried)
            continue
        if isinstance(step, MoveTo):
            ik = ik_closest_tcp(step.T_base_tcp, q, limits=limits)
            if ik.status is not IkStatus.SOLVED or ik.q is None:
                return fail(index, f"no IK ({ik.status.value}: {ik.detail})")
            allowed = step.allowed | previous_allowed
            motion = plan_free_motion(q, ik.q, is_valid=_validity(world, allowed), limits=limits,
                                      time_limit_s=FREE_MOTION_TIME_LIMIT_S, seed=seed)
            ompl_s.append(motion.planning_time_s)
            if not motion.solved:
                return fail(index, f"free motion {motion.status.value}: {motion.detail}")
            path, kind = motion.path_rad, "free"
        elif isinstance(step, MoveLinear):
            allowed = step.allowed | previous_allowed
            line = plan_cartesian(fk_tcp(q), step.T_base_tcp, q_start=q,
                                  is_valid=_validity(world, allowed), limits=limits)
            if not line.solved:
                return fail(index, f"Cartesian move {line.status.value}: {line.detail}")
            path, kind = line.path_rad, "cartesian"
        else:  # pragma: no cover - the Step union is closed
            raise TypeError(f"unknown sketch step {step!r}")
        timed = time_parameterize(path, limits=limits, speed_fraction=speed_fraction)
        toppra_s.append(timed.segment.timing_time_s if timed.segment else 0.0)
        if not timed.ok or timed.segment is None:
            return fail(index, f"timing {timed.status.value}: {timed.detail}")
        trajectory = trajectory.then_segment(timed.segment, kind=kind, label=step.label)
        q = np.array(path[-1])
        previous_allowed = step.allowed
    return SketchOutcome(sketch=sketch, trajectory=trajectory, q_end_rad=q,
                         timing=SketchTiming(tuple(ompl_s), tuple(toppra_s),
                                             time.perf_counter() - start))
