"""Refine a symbolic plan action by action, trying each action's alternatives in turn.

For every ground action, the primitive's sketches are tried best first (grasp yaw,
edge choice, approach); the first that refines wins and its intended scene becomes the
scene the next action is planned in. If none refines, the failure is returned as data —
which action, which objects, why each alternative failed — for the symbolic layer to
replan around (``desk_tamp.refine.tamp``).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.world import CollisionWorld
from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.geometry import frozen_array
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.base import Rejection, Sketch
from desk_tamp.primitives.registry import (
    DEFAULT_PRIMITIVE_PARAMS,
    PrimitiveParams,
    sketches_for,
)
from desk_tamp.refine.motion_memo import FreeMotionMemo
from desk_tamp.refine.sketch import SketchTiming, refine_sketch
from desk_tamp.robot import JointLimits
from desk_tamp.safety.workspace import Workspace
from desk_tamp.scene.model import Scene
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.names import scene_id
from desk_tamp.symbolic.planner import PlanStep

HOME_Q_RAD = frozen_array([math.pi, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
"""Start configuration: TCP 0.27 m above the table at (0.49, 0.13) m, pointing down."""
ROBOT_MARGIN_M = 0.005
"""Robot inflation for collision checks (m): covers OMPL's 0.01 rad checking step."""
MAX_SKETCHES_TRIED = 12
"""At most this many alternatives (sketches) are tried per action, whatever the primitive
offers (a primitive caps its own, e.g. ``push_grasp.MAX_SKETCHES``)."""


class RefineStatus(StrEnum):
    """Outcome of refining a plan."""

    REFINED = "refined"
    FAILED = "failed"


@dataclass(frozen=True)
class ActionRefinement:
    """One refined ground action: the alternative used, its timed trajectory and the
    sketch it came from (TCP poses, gripper commands, the intended scene after it)."""

    index: int
    step: PlanStep
    variant: str
    trajectory: Trajectory
    sketches_tried: int
    timing: SketchTiming
    sketch: Sketch | None = None

    @property
    def segments(self) -> int:
        """Number of timed motion segments."""
        return len(self.trajectory.segments)


@dataclass(frozen=True)
class RefinementFailure:
    """Why an action could not be refined: one reason per alternative tried (at least
    one), and the (object moved, object in its way) pairs its primitive named."""

    index: int
    step: PlanStep
    objects: tuple[str, ...]
    reasons: tuple[str, ...]
    in_the_way: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if not self.reasons:
            raise InputError("reasons", f"a refinement failure of {self.step} names at least "
                             "one reason")

    def summary(self) -> str:
        """A one-line description."""
        return (f"action {self.index + 1} ({self.step}) failed on {', '.join(self.objects)}: "
                f"{self.reasons[0]}" + (f" (+{len(self.reasons) - 1} more alternatives)"
                                        if len(self.reasons) > 1 else ""))


@dataclass(frozen=True)
class PlanRefinement:
    """The refined prefix of a plan, the scene and configuration after it, and any failure."""

    status: RefineStatus
    actions: tuple[ActionRefinement, ...]
    failure: RefinementFailure | None
    scene: Scene
    q_end_rad: NDArray[np.float64]
    time_s: float
    cut_by_time_limit: bool = False
    """True when a wall-clock safety net cut a free motion of any alternative tried."""


def step_objects(step: PlanStep) -> tuple[str, ...]:
    """The object arguments of a ground action (counters and the `table` filler dropped)."""
    return tuple(a for a in step.args if not re.fullmatch(r"l\d+|d\d+|many|table", a))


def refine_plan(
    scene: Scene,
    plan: tuple[PlanStep, ...],
    *,
    limits: JointLimits | None = None,
    speed_fraction: float = 1.0,
    seed: int | None = 0,
    q_start_rad: NDArray[np.float64] = HOME_Q_RAD,
    params: PrimitiveParams = DEFAULT_PRIMITIVE_PARAMS,
    workspace: Workspace | None = None,
    memo: FreeMotionMemo | None = None,
) -> PlanRefinement:
    """Refine ``plan`` from ``scene`` with the arm at ``q_start_rad`` (rad); every
    primitive gets its parameters from ``params``.

    Free motions keep the hand inside ``workspace`` (default: the scene's default box,
    :meth:`~desk_tamp.safety.workspace.Workspace.around`). Free motions planned before
    (by an earlier alternative, or an earlier call given the same ``memo``) are reused
    (:mod:`desk_tamp.refine.motion_memo`).
    """
    start = time.perf_counter()
    memo = FreeMotionMemo() if memo is None else memo
    limits = limits or JointLimits.ur5e_default()
    workspace = workspace or Workspace.around(scene)
    current = scene
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    q = np.asarray(q_start_rad, dtype=np.float64)
    done: list[ActionRefinement] = []
    cut = False

    def finish(status: RefineStatus, failure: RefinementFailure | None) -> PlanRefinement:
        return PlanRefinement(status=status, actions=tuple(done), failure=failure,
                              scene=current, q_end_rad=frozen_array(q),
                              time_s=time.perf_counter() - start, cut_by_time_limit=cut)

    for index, step in enumerate(plan):
        objects = tuple(scene_id(current, a) for a in step_objects(step))
        reasons: list[str] = []
        in_the_way: list[tuple[str, str]] = []
        refined = None
        try:
            tried = 0
            for item in sketches_for(step, current, ground(current), params=params):
                if isinstance(item, Rejection):
                    reasons.append(item.reason)
                    in_the_way.extend(item.in_the_way)
                    continue
                sketch = item
                tried += 1
                outcome = refine_sketch(sketch, world=world, q_start_rad=q, limits=limits,
                                        speed_fraction=speed_fraction, seed=seed,
                                        workspace=workspace, memo=memo)
                cut = cut or outcome.timing.cut_by_time_limit
                if outcome.ok:
                    assert outcome.trajectory is not None and outcome.q_end_rad is not None
                    refined = ActionRefinement(index=index, step=step, variant=sketch.variant,
                                               trajectory=outcome.trajectory,
                                               sketches_tried=tried, timing=outcome.timing,
                                               sketch=sketch)
                    current = sketch.result_scene
                    world = world.with_scene(current)
                    q = outcome.q_end_rad
                    break
                reasons.append(f"{sketch.variant}: {outcome.reason}")
                if tried >= MAX_SKETCHES_TRIED:
                    break
        except DeskTampError as err:
            reasons.append(f"primitive error: {err}")
        if refined is None and not reasons:
            reasons.append(f"the {step.action} primitive offered neither a sketch nor a "
                           f"Rejection for {step} in this scene")
        if refined is None:
            return finish(RefineStatus.FAILED,
                          RefinementFailure(index, step, objects, tuple(reasons),
                                            tuple(in_the_way)))
        done.append(refined)
    return finish(RefineStatus.REFINED, None)
