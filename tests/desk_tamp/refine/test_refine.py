"""Geometric refinement of whole plans: every built-in scene, limits, collisions, backtracking."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from desk_tamp.collision.world import CollisionWorld
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.refine.tamp import TampStatus, plan_and_refine
from desk_tamp.robot import JointLimits
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_every_builtin_scene_refines(name, refined):
    result = refined(name)
    assert result.status is TampStatus.SOLVED, result.reason
    assert result.actions and result.trajectory().duration_s > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_trajectories_respect_joint_limits_when_sampled_densely(name, refined):
    limits = JointLimits.ur5e_default()
    for segment in refined(name).trajectory().segments:
        q, t = np.asarray(segment.q_rad), np.asarray(segment.t_s)
        assert np.all(q >= limits.position_min - 1e-9) and np.all(q <= limits.position_max + 1e-9)
        assert np.all(np.abs(segment.qd_rad_s) <= limits.velocity_max * (1 + 1e-6))
        assert np.all(np.abs(segment.qdd_rad_s2) <= limits.acceleration_max * (1 + 1e-6))
        if len(t) > 2:
            # The stored velocities are those of the stored positions (2 ms samples).
            qd_fd = np.diff(q, axis=0) / np.diff(t)[:, None]
            assert np.all(np.abs(qd_fd) <= limits.velocity_max * 1.01)


@pytest.mark.slow
def test_first_free_motion_is_collision_free_at_fine_resolution(refined):
    scene = builtin_scene("C331")
    trajectory = refined("C331").actions[0].trajectory
    free = trajectory.segments[0]
    assert free.kind == "free"
    world = CollisionWorld.from_scene(scene)  # no margin: the true geometry
    q = np.asarray(free.q_rad)
    assert np.allclose(q[0], HOME_Q_RAD)
    for a, b in itertools.pairwise(q):
        steps = max(1, int(np.ceil(np.max(np.abs(b - a)) / 0.002)))
        for s in np.linspace(0.0, 1.0, steps + 1):
            assert not world.in_collision(a + s * (b - a)).collides


@pytest.mark.slow
def test_backtracking_over_alternatives_and_replanning(refined):
    # C333: the planner's first push-apart has no collision-free push, so the loop
    # replans without it; the book-edge push-grasp then needs several alternatives.
    result = refined("C333")
    assert result.status is TampStatus.SOLVED
    assert [f.step.action for f in result.failures] == ["push-apart"]
    assert len(result.symbolic) == 2
    assert max(a.sketches_tried for a in result.actions) > 1


@pytest.mark.slow
def test_speed_fraction_slows_the_motion():
    fast = plan_and_refine(builtin_scene("C221"))
    slow = plan_and_refine(builtin_scene("C221"), speed_fraction=0.5)
    assert slow.status is TampStatus.SOLVED
    # Velocity scales by f and acceleration by f², so every motion takes 1/f as long; the
    # gripper dwells do not scale.
    assert slow.trajectory().duration_s > 1.5 * fast.trajectory().duration_s


@pytest.mark.slow
def test_an_unrefinable_desk_reports_which_action_failed_and_why():
    from desk_tamp.scene import scene_from_dict

    wall = {"length_m": 0.30, "width_m": 0.05, "height_m": 0.30}
    data = {
        "format": "desk-tamp-scene", "version": 1, "name": "walled-in pen",
        "table": {"top_z_m": 0.0,
                  "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]},
        "pen_holder": {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1},
        "objects": [
            {"id": "pen1", "kind": "pen", "pose": {"x_m": 0.5, "y_m": 0.0, "yaw_rad": 0.0},
             "size": {"length_m": 0.14, "width_m": 0.01, "height_m": 0.01}},
            # Two 30 cm tall "books" 2.5 cm either side: no finger fits, nothing can push.
            {"id": "book1", "kind": "book", "size": wall,
             "pose": {"x_m": 0.5, "y_m": 0.045, "yaw_rad": 0.0}},
            {"id": "book2", "kind": "book", "size": wall,
             "pose": {"x_m": 0.5, "y_m": -0.045, "yaw_rad": 0.0}},
        ],
        "goal": [["in-holder", "pen1"]],
    }
    result = plan_and_refine(scene_from_dict(data))
    assert result.status is TampStatus.REFINEMENT_FAILED
    assert result.failures and all("pen1" in f.objects for f in result.failures)
    # Replanned after each failure (and once more with the unpushable pairs waived).
    assert len(result.symbolic) >= len(result.failures) + 1
    assert any(f.step.action.startswith("push-apart") for f in result.failures)
    assert "no other plan" in result.reason


def test_a_primitive_that_offers_nothing_is_named_in_the_failure(monkeypatch):
    import desk_tamp.refine.plan as refine_plan_module
    from desk_tamp.errors import InputError
    from desk_tamp.refine.plan import RefinementFailure, refine_plan
    from desk_tamp.symbolic.solve import plan_scene

    scene = builtin_scene("C221")
    step = plan_scene(scene).result.plan[0]
    monkeypatch.setattr(refine_plan_module, "sketches_for", lambda *a, **k: iter(()))
    failure = refine_plan(scene, (step,)).failure
    assert failure is not None and len(failure.reasons) == 1
    assert f"the {step.action} primitive offered neither a sketch nor a Rejection" in (
        failure.summary())
    with pytest.raises(InputError, match="reasons"):
        RefinementFailure(0, step, (), ())
