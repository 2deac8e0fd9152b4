"""Conservative advancement: the motion bound, and certified paths against a real world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from desk_tamp.collision.allowed import NO_CONTACTS
from desk_tamp.collision.robot_geometry import (
    ChainKinematics,
    cylinder_poses,
    robot_cylinders,
    self_check_pairs,
)
from desk_tamp.collision.world import DISTANCE_ERROR_ALLOWANCE_M, CollisionWorld
from desk_tamp.motion import plan_free_motion
from desk_tamp.motion.clearance import CertifiedChecker, certified_length_rad
from desk_tamp.motion.validity import densify_path
from desk_tamp.robot import JointLimits
from desk_tamp.scene.builtin import builtin_scene

LIMITS = JointLimits.ur5e_default()
MARGIN_M = 0.005
Q_DESK = np.array([math.pi, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])


@pytest.fixture(scope="module")
def worlds() -> tuple[CollisionWorld, CollisionWorld]:
    """(planner world with the refinement's 5 mm margin, unpadded check world), C511."""
    scene = builtin_scene("C511")
    return (CollisionWorld.from_scene(scene, robot_margin_m=MARGIN_M),
            CollisionWorld.from_scene(scene))


def _surface_points(margin_m: float) -> list[np.ndarray]:
    """Per robot cylinder, homogeneous (4, M) points on its (inflated) surface, local frame."""
    out = []
    theta = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    for c in robot_cylinders():
        r, h = c.radius_m + margin_m, c.length_m / 2 + margin_m
        zs = np.linspace(-h, h, 5)
        pts = [(r * np.cos(t), r * np.sin(t), z, 1.0) for t in theta for z in zs]
        pts += [(0.0, 0.0, -h, 1.0), (0.0, 0.0, h, 1.0)]
        out.append(np.array(pts).T)
    return out


def _checker(world: CollisionWorld) -> CertifiedChecker:
    def is_valid(q: np.ndarray) -> bool:
        return not world.in_collision(q, allowed=NO_CONTACTS, stop_at_first=True).collides

    return CertifiedChecker(is_valid=is_valid,
                            clearance=lambda q: world.joint_clearances(q),
                            error_m=DISTANCE_ERROR_ALLOWANCE_M)


def _bool_valid(world: CollisionWorld, q: np.ndarray) -> bool:
    return not world.in_collision(q, stop_at_first=True).collides


def test_certified_length_closed_form() -> None:
    margin = np.array([0.01, 0.02])
    reach = np.array([[0.5, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0.0]])
    u = np.array([1.0, 0, 0, 0, 0, 0])
    # Only joint 0 moves: no growth term, s = margin / reach; row 1 never moves.
    assert certified_length_rad(margin, reach, reach, u) == pytest.approx(0.02)
    assert certified_length_rad(margin, reach, reach, np.zeros(6)) == math.inf
    # Two joints: A s + B s^2 / 2 = m with A = r0 u0 + r1 u1, B = u0 R1 u1.
    u2 = np.array([0.6, 0.8, 0, 0, 0, 0])
    r = np.array([[0.5, 0.4, 0, 0, 0, 0]])
    s = certified_length_rad(np.array([0.01]), r, r, u2)
    a, b = 0.5 * 0.6 + 0.4 * 0.8, 0.6 * 0.4 * 0.8
    assert a * s + b * s * s / 2 == pytest.approx(0.01)


def test_no_robot_point_moves_more_than_the_bound(worlds) -> None:
    """Random configs and straight joint steps: every sampled surface point (inflated by
    the margin) moves at most the row's bound, in the world frame for the environment row
    and relative to the upstream cylinder's frame for each self pair."""
    world, _ = worlds
    rng = np.random.default_rng(7)
    chain = ChainKinematics.ur5e()
    cylinders = robot_cylinders()
    frame_index = np.array([c.frame_index for c in cylinders])
    T_local = np.stack([c.T_frame_cylinder for c in cylinders])
    points = _surface_points(MARGIN_M)
    pairs = self_check_pairs(cylinders)
    worst = 0.0
    for _ in range(150):
        q0 = rng.uniform(-np.pi, np.pi, 6)
        dq = rng.normal(size=6) * rng.choice([0.05, 0.3, 1.0])
        length = float(np.linalg.norm(dq))
        u = dq / length
        _, reach, reach_max = world.joint_clearances(q0)
        for s in (0.25 * length, length):
            # Bound per row: A s + B s^2 / 2 (certified_length_rad inverts it).
            speed = np.abs(u)
            a = reach @ speed
            tail = np.cumsum((reach_max * speed)[:, ::-1], axis=1)[:, ::-1]
            b = np.sum(speed[None, :-1] * tail[:, 1:], axis=1)
            bound = a * s + b * s * s / 2
            T0 = cylinder_poses(chain, q0, frame_index=frame_index, T_frame_cylinder=T_local)
            T1 = cylinder_poses(chain, q0 + s * u, frame_index=frame_index,
                                T_frame_cylinder=T_local)
            moved = max(float(np.max(np.linalg.norm((T1[i] @ p - T0[i] @ p)[:3], axis=0)))
                        for i, p in enumerate(points))
            assert moved <= bound[0] + 1e-12
            worst = max(worst, moved / bound[0])
            for row, (i, j) in enumerate(pairs, start=1):
                down, up = (j, i) if frame_index[j] >= frame_index[i] else (i, j)
                rel0 = np.linalg.solve(T0[up], T0[down] @ points[down])
                rel1 = np.linalg.solve(T1[up], T1[down] @ points[down])
                rel = float(np.max(np.linalg.norm((rel1 - rel0)[:3], axis=0)))
                assert rel <= bound[row] + 1e-12, (row, rel, bound[row])
    assert worst > 0.2  # the bound is not vacuous


def test_joint_clearances_agree_with_min_distance(worlds) -> None:
    world, _ = worlds
    rng = np.random.default_rng(3)
    for _ in range(40):
        q = Q_DESK + rng.uniform(-0.8, 0.8, 6)
        distance, reach, reach_max = world.joint_clearances(q)
        report = world.min_distance(q)
        assert distance[0] == pytest.approx(report.environment_distance_m)
        # Self rows are lower bounds, exact for the nearest pair.
        assert float(np.min(distance[1:])) == pytest.approx(report.self_distance_m)
        assert np.all(reach <= reach_max + 1e-12)
        assert reach.shape == reach_max.shape == (len(distance), 6)


def test_certified_segments_are_densely_valid(worlds) -> None:
    """Segments the checker passes (5 mm margin) are collision-free at every 0.002-rad
    state of the unpadded world; the states it rejects do collide."""
    world, check_world = worlds
    checker = _checker(world)
    rng = np.random.default_rng(11)
    passed = rejected = 0
    for _ in range(25):
        a = Q_DESK + rng.uniform(-1.0, 1.0, 6)
        b = Q_DESK + rng.uniform(-1.0, 1.0, 6)
        path = np.stack([a, b])
        bad = checker.first_invalid_state(path, resolution_rad=0.01)
        if bad is None:
            passed += 1
            states = densify_path(path, max_step_rad=0.002)
            assert all(_bool_valid(check_world, q) for q in states)
        else:
            rejected += 1
            assert not _bool_valid(world, bad)
    assert passed >= 3 and rejected >= 3


def test_fallback_checks_at_resolution_without_clearance() -> None:
    """With no usable clearance the checker asks is_valid every resolution step."""
    calls = []

    def is_valid(q: np.ndarray) -> bool:
        calls.append(q)
        return True

    def clearance(q: np.ndarray):
        return np.array([0.0]), np.ones((1, 6)), np.ones((1, 6))

    checker = CertifiedChecker(is_valid=is_valid, clearance=clearance, error_m=1e-3)
    path = np.stack([np.zeros(6), np.full(6, 0.1)])
    assert checker.path_is_valid(path, resolution_rad=0.01)
    states = np.array(calls)
    gaps = np.linalg.norm(np.diff(states, axis=0), axis=1)
    assert np.all(gaps <= 0.01 + 1e-12)
    assert np.allclose(states[-1], path[-1])


def test_plan_free_motion_with_checker_is_densely_valid(worlds) -> None:
    world, check_world = worlds
    checker = _checker(world)
    rng = np.random.default_rng(5)
    solved = 0
    for k in range(6):
        qs = Q_DESK + rng.uniform(-0.7, 0.7, 6)
        qg = Q_DESK + rng.uniform(-0.7, 0.7, 6)
        result = plan_free_motion(qs, qg, is_valid=checker.is_valid, limits=LIMITS,
                                  time_limit_s=1.0, seed=k, checker=checker)
        if not result.solved:
            continue
        solved += 1
        states = densify_path(result.path_rad, max_step_rad=0.002)
        assert all(_bool_valid(check_world, q) for q in states)
    assert solved >= 2
