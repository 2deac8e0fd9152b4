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

# Scenes whose separating push has no collision-free sketch. C213, C323, C343, C413, C423,
# C443 and C513 (two items 6-15 mm apart, too close for the upright pusher) now refine with
# the tilted single-fingertip push, so none is expected to fail: every built-in must solve.
TIGHT_PAIRS: set[str] = set()


@pytest.fixture(scope="module")
def refined():
    cache: dict[str, object] = {}

    def get(name: str):
        if name not in cache:
            cache[name] = plan_and_refine(builtin_scene(name))
        return cache[name]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_builtin_scene_refines_or_fails_for_the_expected_reason(name, refined):
    result = refined(name)
    if name in TIGHT_PAIRS:
        assert result.status is TampStatus.REFINEMENT_FAILED
        assert result.failures and all(f.step.action == "push-apart" for f in result.failures)
        assert "push-apart" in result.reason
        return
    assert result.status is TampStatus.SOLVED, result.reason
    assert result.actions and result.trajectory().duration_s > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["C331", "C411", "C511"])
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
