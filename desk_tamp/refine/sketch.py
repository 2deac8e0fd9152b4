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
from desk_tamp.collision.robot_geometry import ChainKinematics
from desk_tamp.collision.world import DISTANCE_ERROR_ALLOWANCE_M, CollisionWorld
from desk_tamp.motion.cartesian import plan_cartesian
from desk_tamp.motion.clearance import CertifiedChecker
from desk_tamp.motion.free_motion import DEFAULT_TIME_LIMIT_S, plan_free_motion
from desk_tamp.motion.timing import TimingResult, time_parameterize
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.base import Grip, MoveTo, MoveToJoints, Sketch
from desk_tamp.refine.motion_memo import FreeMotionMemo
from desk_tamp.refine.workspace_bound import PLANNING_MARGIN_M, bounded_checker, leaves_box
from desk_tamp.robot import JointLimits, fk_tcp, ik_all_tcp
from desk_tamp.safety.workspace import Workspace

FREE_MOTION_TIME_LIMIT_S = DEFAULT_TIME_LIMIT_S
"""Wall-clock safety net per free motion (s); OMPL's check budgets decide the result
(:mod:`desk_tamp.motion.free_motion`), also for the replans inside the workspace box."""
BOUNDED_REPLAN_SEEDS = 3
"""Seeds (the motion's seed + 0, 1, 2) on which a free motion is planned again inside the
workspace box, each with the usual check budget: the box narrows the space RRTConnect
samples (goals lie within 1-4 cm of its sides at the table edge), and its runs vary more
from seed to seed than with the budget. Measured on C311's ruler carry: the first seed
exhausted 4000 checks inside the shrunk box and inside the box (the motion left the box
by 0.1 mm and pre-flight refused it), and 16,000 checks on that seed did not connect."""


@dataclass(frozen=True)
class SketchTiming:
    """Where the time of one sketch's refinement went (s), and whether a wall-clock
    safety net cut any of its free motions (``cut_by_time_limit``: then the outcome
    depends on the machine's speed)."""

    ompl_s: tuple[float, ...] = ()
    toppra_s: tuple[float, ...] = ()
    total_s: float = 0.0
    cut_by_time_limit: bool = False


@dataclass(frozen=True)
class SketchOutcome:
    """A refined sketch (``trajectory`` set, ``q_end_rad`` where it ends) or why not.

    On failure, ``steps_refined`` leading steps (those before the failing stretch) were
    refined and ended at ``q_reached_rad`` (rad; the start when none was).
    """

    sketch: Sketch
    trajectory: Trajectory | None
    q_end_rad: NDArray[np.float64] | None
    reason: str = ""
    timing: SketchTiming = field(default_factory=SketchTiming)
    steps_refined: int = 0
    q_reached_rad: NDArray[np.float64] | None = None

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


def validity(world: CollisionWorld, allowed: AllowedContacts) -> _Validity:
    """Whether a configuration (rad) is collision-free in ``world`` but for ``allowed``;
    its ``blame()`` names what the last invalid one hit."""
    return _Validity(world, allowed)


def path_checker(world: CollisionWorld, allowed: AllowedContacts) -> CertifiedChecker:
    """Conservative-advancement path checks against ``world`` (same criterion as
    :func:`validity`)."""
    def clearance(q: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        return world.joint_clearances(q, allowed=allowed)

    return CertifiedChecker(is_valid=validity(world, allowed), clearance=clearance,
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


def _goals(head: object, q_rad: NDArray[np.float64], limits: JointLimits
           ) -> list[NDArray[np.float64] | None]:
    """The joint goals (rad) to try for a chunk's first step: every IK branch of a MoveTo,
    nearest first; a MoveToJoints' own goal; [None] for a chunk without a free motion."""
    if isinstance(head, MoveToJoints):
        return [np.asarray(head.q_goal_rad, dtype=np.float64)]
    if isinstance(head, MoveTo):
        return list(_ik_candidates(head.T_base_tcp, q_rad, limits))
    return [None]


def _chunks(steps: tuple) -> list[tuple[int, list]]:
    """Split steps at each free motion (MoveTo, MoveToJoints): (index of the chunk's first
    step, its steps)."""
    chunks: list[tuple[int, list]] = []
    for i, step in enumerate(steps):
        if isinstance(step, MoveTo | MoveToJoints) or not chunks:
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
    cut: bool = False


def refine_sketch(
    sketch: Sketch,
    *,
    world: CollisionWorld,
    q_start_rad: NDArray[np.float64],
    limits: JointLimits,
    speed_fraction: float,
    seed: int | None,
    workspace: Workspace | None = None,
    memo: FreeMotionMemo | None = None,
) -> SketchOutcome:
    """Turn ``sketch`` into a timed trajectory starting at ``q_start_rad`` (rad).

    ``world`` is the collision world of the scene before the sketch; ``speed_fraction``
    scales the joint limits (0 < f ≤ 1); ``seed`` makes OMPL repeatable. Each free
    motion's goal is tried on every IK branch, nearest first, together with the straight
    moves that follow it, until one branch carries the whole stretch (a MoveToJoints
    goal is its one configuration). With a
    ``workspace``, a free motion that leaves it is planned again inside it
    (:mod:`desk_tamp.refine.workspace_bound`). ``memo`` answers free motions planned
    before in the same refinement (:mod:`desk_tamp.refine.motion_memo`).
    """
    start = time.perf_counter()
    state = _Progress(world=world, q=np.asarray(q_start_rad, dtype=np.float64),
                      trajectory=Trajectory.empty(), previous_allowed=NO_CONTACTS,
                      ompl_s=[], toppra_s=[])

    def timing() -> SketchTiming:
        return SketchTiming(tuple(state.ompl_s), tuple(state.toppra_s),
                            time.perf_counter() - start, cut_by_time_limit=state.cut)

    for first, chunk in _chunks(sketch.steps):
        head = chunk[0]
        goals = _goals(head, state.q, limits)
        if not goals:
            return SketchOutcome(sketch=sketch, trajectory=None, q_end_rad=None, timing=timing(),
                                 reason=f"step {first + 1} ({head.label}): no IK solution",
                                 steps_refined=first, q_reached_rad=state.q)
        first_reason = ""
        for q_goal in goals:
            trial = dataclasses.replace(state)
            reason = _run_chunk(chunk, first, q_goal, trial, sketch=sketch, limits=limits,
                                speed_fraction=speed_fraction, seed=seed, workspace=workspace,
                                memo=memo)
            state.ompl_s, state.toppra_s = trial.ompl_s, trial.toppra_s
            state.cut = trial.cut
            if not reason:
                state = trial
                break
            first_reason = first_reason or reason
        else:
            return SketchOutcome(sketch=sketch, trajectory=None, q_end_rad=None,
                                 reason=first_reason + (f" (and {len(goals) - 1} other IK "
                                                        "branches)" if len(goals) > 1 else ""),
                                 timing=timing(), steps_refined=first, q_reached_rad=state.q)
    return SketchOutcome(sketch=sketch, trajectory=state.trajectory, q_end_rad=state.q,
                         timing=timing(), steps_refined=len(sketch.steps), q_reached_rad=state.q)


def _run_chunk(chunk: list, first: int, q_goal: NDArray[np.float64] | None, state: _Progress,
               *, sketch: Sketch, limits: JointLimits, speed_fraction: float,
               seed: int | None, workspace: Workspace | None,
               memo: FreeMotionMemo | None = None) -> str:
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
        allowed = (step.allowed if isinstance(step, MoveToJoints)
                   else step.allowed | state.previous_allowed)
        carry = sketch.carry_speed_fraction if state.carrying else 1.0
        if isinstance(step, MoveTo | MoveToJoints):
            assert q_goal is not None
            cuts: list[bool] = []
            moved = plan_free_motion_in(state.world, allowed, state.q, q_goal, limits=limits,
                                        speed_fraction=speed_fraction * carry, seed=seed,
                                        workspace=workspace, ompl_s=state.ompl_s,
                                        toppra_s=state.toppra_s, cuts=cuts, memo=memo)
            state.cut = state.cut or any(cuts)
            if isinstance(moved, str):
                return f"{where}: {moved}"
            path, timed = moved
            kind = "free"
        else:
            is_valid = validity(state.world, allowed)
            line = plan_cartesian(fk_tcp(state.q), step.T_base_tcp, q_start=state.q,
                                  is_valid=is_valid, limits=limits)
            if not line.solved:
                return (f"{where}: Cartesian move {line.status.value}{is_valid.blame()}: "
                        f"{line.detail}")
            path, kind = line.path_rad, "cartesian"
            timed = time_parameterize(path, limits=limits,
                                      speed_fraction=speed_fraction * carry
                                      * step.speed_fraction)
            state.toppra_s.append(timed.segment.timing_time_s if timed.segment else 0.0)
            if not timed.ok or timed.segment is None:
                return f"{where}: timing {timed.status.value}: {timed.detail}"
        state.trajectory = state.trajectory.then_segment(timed.segment, kind=kind,
                                                         label=step.label)
        state.q = np.array(path[-1])
        state.previous_allowed = step.allowed
    return ""


def plan_free_motion_in(world: CollisionWorld, allowed: AllowedContacts,
                        q_start: NDArray[np.float64], q_goal: NDArray[np.float64], *,
                        limits: JointLimits, speed_fraction: float, seed: int | None,
                        workspace: Workspace | None, ompl_s: list[float],
                        toppra_s: list[float], cuts: list[bool] | None = None,
                        memo: FreeMotionMemo | None = None,
                        ) -> tuple[NDArray[np.float64], TimingResult] | str:
    """A timed free motion ``(path, timing)`` from ``q_start`` to ``q_goal`` (rad), or why not.

    Planned against collisions; if ``workspace`` is given and the timed motion leaves
    it, planned again inside the box shrunk by the planning margin, then inside the box
    itself, until a timed motion stays in the box. When none does it says so (the
    pre-flight check would refuse the motion; the caller tries the goal's next IK
    branch). Appends the OMPL and TOPP-RA times (s) to ``ompl_s``/``toppra_s`` and, per OMPL
    call, whether its wall-clock safety net cut it to ``cuts``. With a ``memo``, a query
    planned before is answered from it (nothing appended) and a result no clock cut is
    stored in it.
    """
    if memo is None:
        return _plan_free_motion_in(world, allowed, q_start, q_goal, limits=limits,
                                    speed_fraction=speed_fraction, seed=seed,
                                    workspace=workspace, ompl_s=ompl_s, toppra_s=toppra_s,
                                    cuts=cuts)
    key = memo.key(world, allowed, q_start, q_goal, limits=limits,
                   speed_fraction=speed_fraction, seed=seed, workspace=workspace)
    found = memo.get(key)
    if found is not None:
        return found
    own_cuts: list[bool] = []
    result = _plan_free_motion_in(world, allowed, q_start, q_goal, limits=limits,
                                  speed_fraction=speed_fraction, seed=seed,
                                  workspace=workspace, ompl_s=ompl_s, toppra_s=toppra_s,
                                  cuts=own_cuts)
    if cuts is not None:
        cuts.extend(own_cuts)
    if not any(own_cuts):
        memo.put(key, result)
    return result


def _plan_free_motion_in(world: CollisionWorld, allowed: AllowedContacts,
                         q_start: NDArray[np.float64], q_goal: NDArray[np.float64], *,
                         limits: JointLimits, speed_fraction: float, seed: int | None,
                         workspace: Workspace | None, ompl_s: list[float],
                         toppra_s: list[float], cuts: list[bool] | None,
                         ) -> tuple[NDArray[np.float64], TimingResult] | str:
    """:func:`plan_free_motion_in` without the memo."""

    def plan(checker: CertifiedChecker, seed_offset: int = 0
             ) -> tuple[NDArray[np.float64], TimingResult] | str:
        motion = plan_free_motion(q_start, q_goal, is_valid=checker.is_valid, limits=limits,
                                  time_limit_s=FREE_MOTION_TIME_LIMIT_S, checker=checker,
                                  seed=None if seed is None else seed + seed_offset)
        ompl_s.append(motion.planning_time_s)
        if cuts is not None:
            cuts.append(motion.cut_by_time_limit)
        if not motion.solved:
            return f"free motion {motion.status.value}: {motion.detail}"
        timed = time_parameterize(motion.path_rad, limits=limits, speed_fraction=speed_fraction)
        toppra_s.append(timed.segment.timing_time_s if timed.segment else 0.0)
        if not timed.ok or timed.segment is None:
            return f"timing {timed.status.value}: {timed.detail}"
        return motion.path_rad, timed

    checker = path_checker(world, allowed)
    planned = plan(checker)
    if workspace is None or isinstance(planned, str):
        return planned
    chain = ChainKinematics.ur5e()
    ends = np.stack([q_start, q_goal])
    if leaves_box(ends, workspace, chain=chain):
        return planned  # an end outside the box: no motion inside exists
    assert planned[1].segment is not None
    if not leaves_box(planned[1].segment.q_rad, workspace, chain=chain):
        return planned
    # Inside the shrunk box first (room for the spline's deviation), then the box itself
    # (a narrow passage by the table edge), each on a few seeds, kept only if its timed
    # motion stays in.
    for margin_m in (PLANNING_MARGIN_M, 0.0):
        box = workspace.shrunk(margin_m)
        if leaves_box(ends, box, chain=chain):
            continue
        inside = bounded_checker(checker, box, chain=chain)
        for offset in range(BOUNDED_REPLAN_SEEDS):
            bounded = plan(inside, offset)
            if isinstance(bounded, str) or bounded[1].segment is None:
                continue
            if not leaves_box(bounded[1].segment.q_rad, workspace, chain=chain):
                return bounded
    # Pre-flight would refuse it: the caller tries the goal's next IK branch.
    return ("free motion leaves the workspace box and none planned inside it stays in "
            f"({BOUNDED_REPLAN_SEEDS} seeds, the box shrunk {PLANNING_MARGIN_M * 100:.0f} cm "
            "and not)")

