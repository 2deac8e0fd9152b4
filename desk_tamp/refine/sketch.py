"""Refine one sketch: IK, FCL-checked OMPL free motions and Cartesian lines, TOPP-RA timing.

While an object is carried (from the "close" of a sketch whose ``carried`` is set to
the next "open") it is taken out of the collision world: it moves with the gripper, and
every motion is timed at the sketch's ``carry_speed_fraction`` of the speed.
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
from desk_tamp.collision.world import DISTANCE_ERROR_ALLOWANCE_M, CollisionWorld
from desk_tamp.motion.cartesian import plan_cartesian
from desk_tamp.motion.clearance import CertifiedChecker
from desk_tamp.motion.free_motion import FreeMotionStatus, plan_free_motion
from desk_tamp.motion.timing import time_parameterize
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.base import Grip, MoveTo, Sketch
from desk_tamp.robot import JointLimits, fk_tcp, ik_all_tcp

FREE_MOTION_TIME_LIMIT_S = 0.5
"""OMPL budget per free motion (s)."""
FREE_MOTION_RETRY_TIME_LIMIT_S = 2.0
"""A free motion that ran out of its budget is planned once more with this budget (s)."""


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


class _Validity:
    """The validity callable of one motion: collision-free in ``world`` but for
    ``allowed``; it keeps the last invalid configuration, to say what it hit."""

    def __init__(self, world: CollisionWorld, allowed: AllowedContacts) -> None:
        self.world, self.allowed = world, allowed
        self.last_invalid: NDArray[np.float64] | None = None

    def __call__(self, q: NDArray[np.float64]) -> bool:
        if self.world.in_collision(q, allowed=self.allowed, stop_at_first=True).collides:
            self.last_invalid = np.array(q, dtype=np.float64)
            return False
        return True

    def blame(self) -> str:
        """`` (robot link hits object, ...)`` for the last invalid configuration, or ""."""
        if self.last_invalid is None:
            return ""
        report = self.world.in_collision(self.last_invalid, allowed=self.allowed)
        hits = [f"{a} hits {b}" for a, b in report.pairs[:3]]
        return f" ({', '.join(hits)})" if hits else ""


def _validity(world: CollisionWorld, allowed: AllowedContacts) -> _Validity:
    return _Validity(world, allowed)


def path_checker(world: CollisionWorld, allowed: AllowedContacts) -> CertifiedChecker:
    """Conservative-advancement path checks against ``world`` (same criterion as _validity)."""
    def clearance(q: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        return world.joint_clearances(q, allowed=allowed)

    return CertifiedChecker(is_valid=_validity(world, allowed), clearance=clearance,
                            error_m=DISTANCE_ERROR_ALLOWANCE_M)


def _ik_candidates(T_base_tcp: NDArray[np.float64], q_rad: NDArray[np.float64],
                   limits: JointLimits) -> list[NDArray[np.float64]]:
    """Every IK branch for the pose, each as the 2π-representative nearest ``q_rad``, nearest
    first."""
    out = []
    for sol in ik_all_tcp(T_base_tcp, limits=limits):
        rep = np.array(sol, dtype=np.float64)
        for j in range(6):
            for shift in (-2 * np.pi, 2 * np.pi):
                alt = rep[j] + shift
                if (limits.position_min[j] <= alt <= limits.position_max[j]
                        and abs(alt - q_rad[j]) < abs(rep[j] - q_rad[j])):
                    rep[j] = alt
        out.append(rep)
    return sorted(out, key=lambda c: float(np.linalg.norm(c - q_rad)))


def _chunks(steps: tuple) -> list[tuple[int, list]]:
    """Split steps at each MoveTo: (index of the chunk's first step, its steps)."""
    chunks: list[tuple[int, list]] = []
    for i, step in enumerate(steps):
        if isinstance(step, MoveTo) or not chunks:
            chunks.append((i, [step]))
        else:
            chunks[-1][1].append(step)
    return chunks


@dataclass
class _Progress:
    """Mutable state while one sketch is refined (local to one call)."""

    world: CollisionWorld
    q: NDArray[np.float64]
    trajectory: Trajectory
    previous_allowed: AllowedContacts
    ompl_s: list[float]
    toppra_s: list[float]
    carrying: bool = False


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
    scales the joint limits (0 < f ≤ 1); ``seed`` makes OMPL repeatable. Each free
    motion's goal is tried on every IK branch, nearest first, together with the straight
    moves that follow it, until one branch carries the whole stretch.
    """
    start = time.perf_counter()
    state = _Progress(world=world, q=np.asarray(q_start_rad, dtype=np.float64),
                      trajectory=Trajectory.empty(), previous_allowed=NO_CONTACTS,
                      ompl_s=[], toppra_s=[])

    def timing() -> SketchTiming:
        return SketchTiming(tuple(state.ompl_s), tuple(state.toppra_s),
                            time.perf_counter() - start)

    for first, chunk in _chunks(sketch.steps):
        head = chunk[0]
        goals = ([None] if not isinstance(head, MoveTo)
                 else _ik_candidates(head.T_base_tcp, state.q, limits))
        if not goals:
            return SketchOutcome(sketch=sketch, trajectory=None, q_end_rad=None, timing=timing(),
                                 reason=f"step {first + 1} ({head.label}): no IK solution")
        first_reason = ""
        for q_goal in goals:
            trial = dataclasses.replace(state)
            reason = _run_chunk(chunk, first, q_goal, trial, sketch=sketch, limits=limits,
                                speed_fraction=speed_fraction, seed=seed)
            state.ompl_s, state.toppra_s = trial.ompl_s, trial.toppra_s
            if not reason:
                state = trial
                break
            first_reason = first_reason or reason
        else:
            return SketchOutcome(sketch=sketch, trajectory=None, q_end_rad=None,
                                 reason=first_reason + (f" (and {len(goals) - 1} other IK "
                                                        "branches)" if len(goals) > 1 else ""),
                                 timing=timing())
    return SketchOutcome(sketch=sketch, trajectory=state.trajectory, q_end_rad=state.q,
                         timing=timing())


def _run_chunk(chunk: list, first: int, q_goal: NDArray[np.float64] | None, state: _Progress,
               *, sketch: Sketch, limits: JointLimits, speed_fraction: float,
               seed: int | None) -> str:
    """Refine one stretch of steps into ``state``; returns "" or why it failed."""
    state.ompl_s = list(state.ompl_s)
    state.toppra_s = list(state.toppra_s)
    for offset, step in enumerate(chunk):
        where = f"step {first + offset + 1} ({step.label})"
        if isinstance(step, Grip):
            state.trajectory = state.trajectory.then_gripper(step.command, dwell_s=step.dwell_s)
            if step.command == "close" and sketch.carried:
                state.carrying = True
            if step.command == "open":
                state.carrying = False
            if step.command == "close" and sketch.carried and sketch.carried in state.world.scene:
                state.world = _without(state.world, sketch.carried)
            continue
        allowed = step.allowed | state.previous_allowed
        if isinstance(step, MoveTo):
            assert q_goal is not None
            checker = path_checker(state.world, allowed)
            motion = plan_free_motion(state.q, q_goal, is_valid=checker.is_valid,
                                      limits=limits, time_limit_s=FREE_MOTION_TIME_LIMIT_S,
                                      seed=seed, checker=checker)
            state.ompl_s.append(motion.planning_time_s)
            if motion.status is FreeMotionStatus.TIMEOUT:
                motion = plan_free_motion(state.q, q_goal, is_valid=checker.is_valid,
                                          limits=limits,
                                          time_limit_s=FREE_MOTION_RETRY_TIME_LIMIT_S,
                                          seed=seed, checker=checker)
                state.ompl_s.append(motion.planning_time_s)
            if not motion.solved:
                blame = ""
                if motion.status is FreeMotionStatus.GOAL_INVALID:
                    goal_check = _validity(state.world, allowed)
                    goal_check(np.asarray(q_goal))
                    blame = goal_check.blame()
                return f"{where}: free motion {motion.status.value}{blame}: {motion.detail}"
            path, kind = motion.path_rad, "free"
        else:
            validity = _validity(state.world, allowed)
            line = plan_cartesian(fk_tcp(state.q), step.T_base_tcp, q_start=state.q,
                                  is_valid=validity, limits=limits)
            if not line.solved:
                return (f"{where}: Cartesian move {line.status.value}{validity.blame()}: "
                        f"{line.detail}")
            path, kind = line.path_rad, "cartesian"
        carry = sketch.carry_speed_fraction if state.carrying else 1.0
        timed = time_parameterize(path, limits=limits, speed_fraction=speed_fraction * carry)
        state.toppra_s.append(timed.segment.timing_time_s if timed.segment else 0.0)
        if not timed.ok or timed.segment is None:
            return f"{where}: timing {timed.status.value}: {timed.detail}"
        state.trajectory = state.trajectory.then_segment(timed.segment, kind=kind,
                                                         label=step.label)
        state.q = np.array(path[-1])
        state.previous_allowed = step.allowed
    return ""
