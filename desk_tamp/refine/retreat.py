"""Move the arm out of the desk camera's view before the desk is observed.

An overhead camera cannot see the desk through the arm: at the home pose the UR5e's
upper arm and wrist hide a quarter of the image, the pen holder included. Before each
observation the arm therefore takes ``OBSERVE_Q_RAD``, the home pose turned half a turn
about the base axis so the arm stands behind the base, outside the camera's view.

After a placement the fingers may start inside the pen holder's conservative solid (it
rises to the highest top its contents could reach, and an object can land higher than
planned on something the camera could not see below the rim). Then the hand first lifts
straight up, touching at most the holder, by the least of ``LIFT_OUT_M`` that frees it.

The retreat is a :class:`~desk_tamp.primitives.base.Sketch` (a straight lift, then a
:class:`~desk_tamp.primitives.base.MoveToJoints`), refined by
:func:`desk_tamp.refine.sketch.refine_sketch` like any primitive's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import NO_CONTACTS
from desk_tamp.collision.world import CollisionWorld
from desk_tamp.geometry import frozen_array
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.base import MoveLinear, MoveToJoints, Rejection, Sketch
from desk_tamp.primitives.holder_place import IN_CUP_CONTACTS
from desk_tamp.refine.plan import ROBOT_MARGIN_M
from desk_tamp.refine.sketch import refine_sketch, validity
from desk_tamp.robot import JointLimits
from desk_tamp.robot.ur5e import fk_tcp
from desk_tamp.safety.workspace import Workspace
from desk_tamp.scene.model import Scene
from desk_tamp.symbolic.planner import PlanStep

OBSERVE_Q_RAD = frozen_array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
"""The observation pose (rad): home turned by pi about the base, the arm behind the base."""
AT_POSE_TOL_RAD = 1e-3
"""Closer than this (every joint) to the goal needs no motion."""
LIFT_OUT_M = (0.03, 0.06, 0.1, 0.15)
"""Straight lifts (m) tried, smallest first, when the arm starts inside the holder's solid."""
RETREAT_STEP = PlanStep("retreat", ())
"""The step a retreat's sketches name (not a PDDL action: the loop's own move)."""
LIFT_LABEL = "lift out of the holder"
"""The label of the lift's trajectory segment."""
LEAVE_LABEL = "out of the camera's view"
"""The label of the free motion's trajectory segment."""


@dataclass(frozen=True)
class Retreat:
    """A retreat's timed trajectory (None when no motion was found, ``reason`` says why)
    and whether the free motion's wall-clock safety net cut it (then the outcome depends
    on the machine)."""

    trajectory: Trajectory | None
    cut_by_time_limit: bool = False
    reason: str = ""


def retreat_sketches(world: CollisionWorld, *, q_start_rad: NDArray[np.float64],
                     q_goal_rad: NDArray[np.float64] = OBSERVE_Q_RAD
                     ) -> tuple[Sketch, ...] | Rejection:
    """The retreat's sketches from ``q_start_rad`` to ``q_goal_rad`` (rad), to try in order.

    One free motion when the arm starts free of ``world`` (the scene's, with the robot
    inflated as in refinement); else a straight lift by each of :data:`LIFT_OUT_M`
    (touching at most the holder), smallest first, then the free motion; a Rejection
    when the arm starts touching something other than the holder.
    """
    q0 = np.asarray(q_start_rad, dtype=np.float64)
    leave = MoveToJoints(q_goal_rad, LEAVE_LABEL, NO_CONTACTS)
    scene = world.scene
    if validity(world, NO_CONTACTS)(q0):
        return (Sketch(RETREAT_STEP, "free start", (leave,), scene),)
    near_holder = validity(world, IN_CUP_CONTACTS)
    if not near_holder(q0):
        return Rejection(RETREAT_STEP, "the arm starts touching something other than the "
                         f"holder{near_holder.blame()}")
    T0 = fk_tcp(q0)
    sketches = []
    for lift_m in LIFT_OUT_M:
        T1 = T0.copy()
        T1[2, 3] += lift_m
        sketches.append(Sketch(RETREAT_STEP, f"lift {lift_m * 100:.0f} cm",
                               (MoveLinear(T1, LIFT_LABEL, IN_CUP_CONTACTS), leave), scene))
    return tuple(sketches)


def retreat(
    scene: Scene,
    *,
    q_start_rad: NDArray[np.float64],
    q_goal_rad: NDArray[np.float64] = OBSERVE_Q_RAD,
    limits: JointLimits | None = None,
    seed: int | None = 0,
    speed_fraction: float = 1.0,
    workspace: Workspace | None = None,
) -> Retreat:
    """A collision-free timed free motion from ``q_start_rad`` to ``q_goal_rad`` (rad).

    Checked against ``scene``'s collision world (robot inflated as in refinement), timed
    at ``speed_fraction`` of the joint limits, kept inside ``workspace`` if given (it
    must reach behind the base: :meth:`Workspace.around` with ``behind_base``). Its
    trajectory is empty when the arm is already there, None (with the reason) when no
    motion is found within the free motion's budget; the record also says whether a
    safety net cut it. From inside the holder's solid the least lift that frees the hand
    is used (a larger lift is tried only when the smaller one does not free it).
    """
    limits = limits or JointLimits.ur5e_default()
    q0 = np.asarray(q_start_rad, dtype=np.float64)
    q1 = np.asarray(q_goal_rad, dtype=np.float64)
    if np.max(np.abs(q1 - q0)) < AT_POSE_TOL_RAD:
        return Retreat(Trajectory.empty())
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    sketches = retreat_sketches(world, q_start_rad=q0, q_goal_rad=q1)
    if isinstance(sketches, Rejection):
        return Retreat(None, reason=sketches.reason)
    free = validity(world, NO_CONTACTS)
    cut = False
    reasons = []
    for sketch in sketches:
        outcome = refine_sketch(sketch, world=world, q_start_rad=q0, limits=limits,
                                speed_fraction=speed_fraction, seed=seed, workspace=workspace)
        cut = cut or outcome.timing.cut_by_time_limit
        if outcome.ok:
            return Retreat(outcome.trajectory, cut)
        reasons.append(f"{sketch.variant}: {outcome.reason}")
        lifted = len(sketch.steps) > 1 and outcome.steps_refined == len(sketch.steps) - 1
        if lifted and outcome.q_reached_rad is not None and free(outcome.q_reached_rad):
            break  # the lift freed the hand; the free motion from there failed
    return Retreat(None, cut, reason="; ".join(reasons))
