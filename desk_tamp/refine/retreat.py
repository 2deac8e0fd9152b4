"""Move the arm out of the desk camera's view before the desk is observed.

An overhead camera cannot see the desk through the arm: at the home pose the UR5e's
upper arm and wrist hide a quarter of the image, the pen holder included. Before each
observation the arm therefore takes ``OBSERVE_Q_RAD``, the home pose turned half a turn
about the base axis so the arm stands behind the base, outside the camera's view.

After a placement the fingers may start inside the pen holder's conservative solid (it
rises to the highest top its contents could reach, and an object can land higher than
planned on something the camera could not see below the rim). Then the hand first lifts
straight up, touching at most the holder, by the least of ``LIFT_OUT_M`` that frees it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import NO_CONTACTS
from desk_tamp.collision.world import CollisionWorld
from desk_tamp.geometry import frozen_array
from desk_tamp.motion.cartesian import plan_cartesian
from desk_tamp.motion.clearance import CertifiedChecker
from desk_tamp.motion.timing import TimedSegment, time_parameterize
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.holder_place import IN_CUP_CONTACTS
from desk_tamp.refine.plan import ROBOT_MARGIN_M
from desk_tamp.refine.sketch import path_checker, plan_free_motion_in
from desk_tamp.robot import JointLimits
from desk_tamp.robot.ur5e import fk_tcp
from desk_tamp.safety.workspace import Workspace
from desk_tamp.scene.model import Scene

OBSERVE_Q_RAD = frozen_array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
"""The observation pose (rad): home turned by pi about the base, the arm behind the base."""
AT_POSE_TOL_RAD = 1e-3
"""Closer than this (every joint) to the goal needs no motion."""
LIFT_OUT_M = (0.03, 0.06, 0.1, 0.15)
"""Straight lifts (m) tried, smallest first, when the arm starts inside the holder's solid."""


@dataclass(frozen=True)
class Retreat:
    """A retreat's timed trajectory (None when no motion was found) and whether the free
    motion's wall-clock safety net cut it (then the outcome depends on the machine)."""

    trajectory: Trajectory | None
    cut_by_time_limit: bool = False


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
    trajectory is empty when the arm is already there, None when no motion is found
    within the free motion's budget; the record also says whether a safety net cut it.
    """
    limits = limits or JointLimits.ur5e_default()
    q0 = np.asarray(q_start_rad, dtype=np.float64)
    q1 = np.asarray(q_goal_rad, dtype=np.float64)
    if np.max(np.abs(q1 - q0)) < AT_POSE_TOL_RAD:
        return Retreat(Trajectory.empty())
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    checker = path_checker(world, NO_CONTACTS)
    trajectory = Trajectory.empty()
    if not checker.is_valid(q0):
        lift = _lift_out(world, checker, q0, limits=limits, speed_fraction=speed_fraction)
        if lift is None:
            return Retreat(None)
        trajectory = trajectory.then_segment(lift[1], kind="cartesian",
                                             label="lift out of the holder")
        q0 = lift[0]
    cuts: list[bool] = []
    moved = plan_free_motion_in(world, NO_CONTACTS, q0, q1, limits=limits,
                                speed_fraction=speed_fraction, seed=seed, workspace=workspace,
                                ompl_s=[], toppra_s=[], cuts=cuts)
    if isinstance(moved, str) or moved[1].segment is None:
        return Retreat(None, any(cuts))
    return Retreat(trajectory.then_segment(moved[1].segment, kind="free",
                                           label="out of the camera's view"), any(cuts))


def _lift_out(world: CollisionWorld, checker: CertifiedChecker, q0: NDArray[np.float64], *,
              limits: JointLimits, speed_fraction: float
              ) -> tuple[NDArray[np.float64], TimedSegment] | None:
    """The end configuration and timed segment of the least straight lift that frees ``q0``."""
    near_holder = path_checker(world, IN_CUP_CONTACTS)
    if not near_holder.is_valid(q0):
        return None  # stuck on something other than the holder
    T0 = fk_tcp(q0)
    for lift_m in LIFT_OUT_M:
        T1 = T0.copy()
        T1[2, 3] += lift_m
        line = plan_cartesian(T0, T1, q_start=q0, is_valid=near_holder.is_valid, limits=limits)
        if not line.solved or not checker.is_valid(line.path_rad[-1]):
            continue
        timed = time_parameterize(line.path_rad, limits=limits, speed_fraction=speed_fraction)
        if timed.ok and timed.segment is not None:
            return np.array(line.path_rad[-1]), timed.segment
    return None
