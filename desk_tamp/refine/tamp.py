"""The TAMP loop: plan symbolically, refine geometrically, replan around what fails.

When an action cannot be refined (every alternative failed), the loop keeps the
refined prefix, takes the scene that prefix leaves, and replans from there. If the
failed alternatives hit another object lying close (the refiner names what the robot
touched, and a primitive names what blocked its pushes), that object is marked in the
way of the action's own (``push-apart-from``): the new plan pushes it away first, or
moves it elsewhere first, and tries the action again. A push-apart that cannot be
refined is excluded first (another order, another push); only when no plan avoids it
is its pair waived (the grasps are then tried with the neighbour where it is; their
own collision checks decide). Otherwise the failed ground action is excluded, so
the symbolic layer finds another way (another order, another support) — or reports
why there is none.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from desk_tamp.geometry import polygon_distance
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.registry import DEFAULT_PRIMITIVE_PARAMS, PrimitiveParams
from desk_tamp.refine.motion_memo import FreeMotionMemo
from desk_tamp.refine.plan import (
    HOME_Q_RAD,
    ActionRefinement,
    RefinementFailure,
    RefineStatus,
    refine_plan,
)
from desk_tamp.robot import JointLimits
from desk_tamp.safety.workspace import Workspace
from desk_tamp.scene.model import Scene
from desk_tamp.symbolic.planner import ActionKey, PlanResult
from desk_tamp.symbolic.solve import plan_scene

MAX_REPLANS = 8
"""Refinement failures replanned around before giving up (replans that refine nothing,
a waiver or a make-room that left the plan as it was, do not count)."""
_HITS = re.compile(r"\b[\w*]+ hits ([A-Za-z][\w-]*)")


class TampStatus(StrEnum):
    """Outcome of the TAMP loop."""

    SOLVED = "solved"
    NO_SYMBOLIC_PLAN = "no_symbolic_plan"
    REFINEMENT_FAILED = "refinement_failed"


@dataclass(frozen=True)
class TampResult:
    """Refined actions in execution order, the failures replanned around, and the verdict."""

    status: TampStatus
    actions: tuple[ActionRefinement, ...]
    failures: tuple[RefinementFailure, ...]
    symbolic: tuple[PlanResult, ...]
    scene: Scene
    reason: str
    time_s: float
    cut_by_time_limit: bool = False
    """True when a wall-clock safety net (the planner's limit, a free motion's) cut any
    call of this loop: the result then depends on the machine's speed and load."""

    def trajectory(self) -> Trajectory:
        """All actions' trajectories joined on one clock."""
        joined = Trajectory.empty()
        for action in self.actions:
            joined = joined.then(action.trajectory)
        return joined


def plan_and_refine(
    scene: Scene,
    *,
    planner: str = "auto",
    time_limit_s: float = 10.0,
    limits: JointLimits | None = None,
    speed_fraction: float = 1.0,
    seed: int | None = 0,
    q_start_rad: NDArray[np.float64] = HOME_Q_RAD,
    horizon: int | None = None,
    params: PrimitiveParams = DEFAULT_PRIMITIVE_PARAMS,
    workspace: Workspace | None = None,
) -> TampResult:
    """Plan ``scene`` and refine the plan into timed trajectories, replanning on failure.

    The arm starts at ``q_start_rad`` (rad). With ``horizon`` = k only the first k
    actions of the symbolic plan are refined (a closed-loop executor replans after each
    action anyway); SOLVED then means those k refined, and ``symbolic[-1].plan`` holds
    the whole plan. ``params`` are the primitives' parameters (the paper's by default).
    Free motions keep the hand inside ``workspace`` (default: the scene's default box).
    """
    start = time.perf_counter()
    current = scene
    q = np.array(q_start_rad, dtype=np.float64)
    excluded: set[ActionKey] = set()
    make_room: set[tuple[str, str]] = set()
    waived: set[frozenset[str]] = set()
    untried_waivers: set[frozenset[str]] = set()
    room_gap_m = params.separating_push.push_apart_gap_m
    actions: list[ActionRefinement] = []
    failures: list[RefinementFailure] = []
    symbolic: list[PlanResult] = []
    cut = False
    memo = FreeMotionMemo()

    def result(status: TampStatus, reason: str = "") -> TampResult:
        return TampResult(status=status, actions=tuple(actions), failures=tuple(failures),
                          symbolic=tuple(symbolic), scene=current, reason=reason,
                          time_s=time.perf_counter() - start,
                          cut_by_time_limit=cut or any(r.cut_by_time_limit for r in symbolic))

    def give_up_on(failure: RefinementFailure) -> None:
        if failure.step.action.startswith("push-apart") and len(failure.objects) >= 2:
            # No push separates them: plan another way without this push first; when there
            # is none, grasp each with the other where it is (``untried_waivers``).
            excluded.add(failure.step.key)
            untried_waivers.add(frozenset(failure.objects[:2]))
        else:
            excluded.add(failure.step.key)

    made_room_for: RefinementFailure | None = None
    while len(failures) <= MAX_REPLANS:
        room = frozenset(p for p in make_room if _closer_than(current, p, room_gap_m)
                         and frozenset(p) not in waived)
        sp = plan_scene(current, planner=planner, time_limit_s=time_limit_s,
                        excluded=frozenset(excluded), make_room=room,
                        waived=frozenset(waived))
        symbolic.append(sp.result)
        if not sp.result.solved:
            pending = untried_waivers - waived
            if pending:
                # No plan without the push-aparts that failed: grasp those pairs as they
                # lie instead (the grasps' own collision checks decide).
                waived |= pending
                continue
            if failures:
                return result(TampStatus.REFINEMENT_FAILED,
                              f"{failures[-1].summary()}; no other plan avoids the failed "
                              f"actions ({sp.result.reason})")
            return result(TampStatus.NO_SYMBOLIC_PLAN, sp.result.reason)
        todo = sp.result.plan
        if made_room_for is not None and todo and todo[0].key == made_room_for.step.key:
            # Making room changed nothing before the failed action: it stays unrefinable.
            give_up_on(made_room_for)
            made_room_for = None
            continue
        made_room_for = None
        if horizon is not None:
            todo = todo[:max(0, horizon - len(actions))]
        refined = refine_plan(current, todo, limits=limits, speed_fraction=speed_fraction,
                              seed=seed, q_start_rad=q, params=params,
                              workspace=workspace or Workspace.around(scene), memo=memo)
        cut = cut or refined.cut_by_time_limit
        offset = len(actions)
        actions.extend(
            ActionRefinement(index=offset + a.index, step=a.step, variant=a.variant,
                             trajectory=a.trajectory, sketches_tried=a.sketches_tried,
                             timing=a.timing, sketch=a.sketch)
            for a in refined.actions)
        current, q = refined.scene, np.array(refined.q_end_rad)
        if refined.status is RefineStatus.REFINED:
            return result(TampStatus.SOLVED)
        assert refined.failure is not None
        failures.append(refined.failure)
        failure = refined.failure
        room_for = {p for p in _in_the_way(current, failure, gap_m=room_gap_m) - make_room
                    if frozenset(p) not in waived}
        if room_for:
            # Make room: push what was in the way aside first, then try the action again.
            make_room |= room_for
            made_room_for = failure
        else:
            give_up_on(failure)
    return result(TampStatus.REFINEMENT_FAILED, failures[-1].summary() if failures else "")


def _in_the_way(scene: Scene, failure: RefinementFailure, *,
                gap_m: float) -> set[tuple[str, str]]:
    """Pairs (the action's first object, an object its alternatives hit) for objects
    other than the action's own and what they rest on, and the primitive's own (object
    it moves, object in that one's way), closer than ``gap_m`` (the gap a push-apart
    leaves). What rests on the objects it moves (a ruler on a pushed book) is not in
    their way."""
    if not failure.objects or failure.objects[0] not in scene:
        return set()
    own = set(failure.objects)
    for oid in failure.objects:
        if oid in scene:
            own.update(scene.supports_chain(oid))
    # What rests on the objects the action moves (a push-apart's pair, else its first)
    # rides with them: no push sets it apart from them.
    pushed = failure.step.action.startswith("push-apart")
    carried = set(failure.objects[:2] if pushed else failure.objects[:1])
    own.update(o.id for o in scene.objects if carried & set(scene.supports_chain(o.id)))
    hit = {m for reason in failure.reasons for m in _HITS.findall(reason)}
    pairs = {(failure.objects[0], h) for h in hit if h in scene and h not in own}
    # What the primitive itself found in the way of the objects it moves.
    pairs |= {(moved, blocker) for moved, blocker in failure.in_the_way
              if moved in scene and blocker in scene and blocker not in own}
    return {p for p in pairs if _closer_than(scene, p, gap_m)}


def _closer_than(scene: Scene, pair: tuple[str, str] | frozenset[str], gap_m: float) -> bool:
    a, b = sorted(pair)
    if a not in scene or b not in scene:
        return False
    return polygon_distance(scene.get(a).footprint, scene.get(b).footprint) < gap_m
