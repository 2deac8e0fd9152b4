"""Moving the arm out of the camera's view, also from inside the holder's solid."""

from __future__ import annotations

import dataclasses

import numpy as np

from desk_tamp.collision.allowed import NO_CONTACTS
from desk_tamp.collision.world import CollisionWorld
from desk_tamp.primitives.base import MoveLinear, MoveToJoints, Rejection, Sketch
from desk_tamp.primitives.holder_place import IN_CUP_CONTACTS, holder_place_steps
from desk_tamp.refine.plan import ROBOT_MARGIN_M
from desk_tamp.refine.retreat import (
    LIFT_OUT_M,
    OBSERVE_Q_RAD,
    RETREAT_STEP,
    retreat,
    retreat_sketches,
)
from desk_tamp.refine.sketch import path_checker, refine_sketch, validity
from desk_tamp.robot import JointLimits
from desk_tamp.robot.ik import ik_all_tcp
from desk_tamp.robot.ur5e import fk_tcp
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.model import HOLDER


def test_the_arm_lifts_out_of_the_holders_solid_before_leaving():
    # pen2 was just released over the cup, planned for an empty cup; it stands on an
    # eraser nobody saw, so its possible top (underside + length) reaches the fingers.
    scene = builtin_scene("C211")
    withdraw = holder_place_steps(scene, scene.get("pen2"), yaw_rad=0.35)[-1].T_base_tcp
    standing = dataclasses.replace(scene.get("pen2"), support=HOLDER, z_m=0.063)
    after = dataclasses.replace(scene, objects=tuple(
        standing if o.id == "pen2" else o for o in scene.objects))
    checker = path_checker(CollisionWorld.from_scene(after, robot_margin_m=ROBOT_MARGIN_M),
                           NO_CONTACTS)
    q_start = next(q for q in ik_all_tcp(withdraw) if not checker.is_valid(q))
    trajectory = retreat(after, q_start_rad=q_start, seed=0).trajectory
    assert trajectory is not None
    lift, leave = trajectory.segments
    assert lift.label == "lift out of the holder" and lift.kind == "cartesian"
    lifted = fk_tcp(lift.q_rad[-1])
    np.testing.assert_allclose(lifted[:2, 3], withdraw[:2, 3], atol=1e-4)  # straight up
    assert 0.0 < lifted[2, 3] - withdraw[2, 3] <= 0.15 + 1e-9
    assert checker.is_valid(lift.q_rad[-1])
    np.testing.assert_allclose(leave.q_rad[-1], OBSERVE_Q_RAD, atol=1e-6)


def test_a_free_start_leaves_without_a_lift():
    scene = builtin_scene("C211")
    q_home = np.array([0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
    trajectory = retreat(scene, q_start_rad=q_home, seed=0).trajectory
    assert trajectory is not None
    assert [s.label for s in trajectory.segments] == ["out of the camera's view"]


def _in_the_holders_solid(scene):
    """The first test's desk after pen2's placement, its world, and a withdraw configuration
    inside the holder's solid that touches nothing else."""
    withdraw = holder_place_steps(scene, scene.get("pen2"), yaw_rad=0.35)[-1].T_base_tcp
    standing = dataclasses.replace(scene.get("pen2"), support=HOLDER, z_m=0.063)
    after = dataclasses.replace(scene, objects=tuple(
        standing if o.id == "pen2" else o for o in scene.objects))
    world = CollisionWorld.from_scene(after, robot_margin_m=ROBOT_MARGIN_M)
    q_start = next(q for q in ik_all_tcp(withdraw)
                   if not validity(world, NO_CONTACTS)(q) and validity(world, IN_CUP_CONTACTS)(q))
    return after, world, q_start


def _touching_start(scene):
    """A configuration whose arm touches something other than the holder (itself here)."""
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    T = fk_tcp(np.array([0.0, -1.9, 1.9, -1.57, -1.57, 0.0]))
    T[2, 3] = scene.table.top_z_m - 0.10
    return next(q for q in ik_all_tcp(T) if not validity(world, IN_CUP_CONTACTS)(q))


def test_a_retreat_that_cannot_start_says_what_the_arm_touches():
    scene = builtin_scene("C211")
    moved = retreat(scene, q_start_rad=_touching_start(scene), seed=0)
    assert moved.trajectory is None
    assert "something other than the holder" in moved.reason and " hits " in moved.reason


def test_the_retreat_is_a_sketch_lifts_smallest_first_then_a_joint_move():
    scene = builtin_scene("C211")
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    q_home = np.array([0.0, -1.9, 1.9, -1.57, -1.57, 0.0])
    (plain,) = retreat_sketches(world, q_start_rad=q_home)
    assert [type(s) for s in plain.steps] == [MoveToJoints]
    np.testing.assert_array_equal(plain.steps[0].q_goal_rad, OBSERVE_Q_RAD)
    after, world, q_start = _in_the_holders_solid(scene)
    lifts = retreat_sketches(world, q_start_rad=q_start)
    assert [[type(s) for s in k.steps] for k in lifts] == [[MoveLinear, MoveToJoints]] * 4
    heights = [k.steps[0].T_base_tcp[2, 3] - fk_tcp(q_start)[2, 3] for k in lifts]
    np.testing.assert_allclose(heights, LIFT_OUT_M)
    assert all(k.steps[0].allowed == IN_CUP_CONTACTS and k.steps[1].allowed == NO_CONTACTS
               for k in lifts)
    rejected = retreat_sketches(world, q_start_rad=_touching_start(after))
    assert isinstance(rejected, Rejection) and rejected.action == RETREAT_STEP


def test_a_joint_move_does_not_carry_the_previous_steps_contacts():
    # From inside the holder's solid, after a step allowed to touch the holder, the joint
    # move (allowed nothing) cannot start: it does not inherit the holder contacts.
    scene = builtin_scene("C211")
    after, world, q_start = _in_the_holders_solid(scene)
    # A zero-length straight move allowed to touch the holder, then the joint move.
    steps = (MoveLinear(fk_tcp(q_start), "stay", IN_CUP_CONTACTS),
             MoveToJoints(OBSERVE_Q_RAD, "leave"))
    outcome = refine_sketch(Sketch(RETREAT_STEP, "probe", steps, after), world=world,
                            q_start_rad=q_start, limits=JointLimits.ur5e_default(),
                            speed_fraction=1.0, seed=0)
    assert not outcome.ok and outcome.steps_refined == 1
    assert "step 2 (leave): free motion start_invalid" in outcome.reason
