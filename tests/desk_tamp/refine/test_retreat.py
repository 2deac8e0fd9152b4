"""Moving the arm out of the camera's view, also from inside the holder's solid."""

from __future__ import annotations

import dataclasses

import numpy as np

from desk_tamp.collision.allowed import NO_CONTACTS
from desk_tamp.collision.world import CollisionWorld
from desk_tamp.primitives.holder_place import holder_place_steps
from desk_tamp.refine.plan import ROBOT_MARGIN_M
from desk_tamp.refine.retreat import OBSERVE_Q_RAD, retreat
from desk_tamp.refine.sketch import path_checker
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
