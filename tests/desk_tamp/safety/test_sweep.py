"""The swept pre-flight geometry (:mod:`desk_tamp.safety.sweep`) against testing every
target: the reach bounds hold, and random trajectories are refused at the same target
for the same reason as by the straightforward computation."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.collision.robot_geometry import ChainKinematics
from desk_tamp.errors import InputError
from desk_tamp.motion.sampling import servo_stream
from desk_tamp.motion.trajectory import Trajectory, TrajectorySegment
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.robot import JointLimits
from desk_tamp.safety.preflight import Check, Preflight
from desk_tamp.safety.self_collision import SelfCollisionChecker
from desk_tamp.safety.sweep import joint_reach_m, refine_windows
from desk_tamp.safety.workspace import TOOL_POINTS, Workspace, tool_points_m
from desk_tamp.scene.builtin import builtin_scene

SCENE = builtin_scene("C211")
WIDE = JointLimits(np.full(6, -4 * np.pi), np.full(6, 4 * np.pi), np.full(6, 100.0),
                   np.full(6, 1e4))
"""Limits no random trajectory here reaches: the geometric checks decide."""
CHAIN = ChainKinematics.ur5e()


def test_reach_bounds_every_points_distance_from_every_joint_axis():
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (300, 6))
    frames = CHAIN.frames_many(q)
    tightest = 0.0
    for f in range(1, 8):
        points = rng.uniform(-0.2, 0.2, (4, 3))
        reach = joint_reach_m(CHAIN.F_fixed, f, points)
        assert np.all(reach[f:] == 0.0)
        base = np.einsum("nij,pj->npi", frames[:, f, :3, :3], points) + frames[:, f, None, :3, 3]
        for j in range(min(f, 6)):
            origin, axis = frames[:, j + 1, :3, 3], frames[:, j + 1, :3, 2]
            radial = base - origin[:, None]
            radial -= np.einsum("npi,ni->np", radial, axis)[..., None] * axis[:, None]
            distance = np.linalg.norm(radial, axis=-1)
            assert distance.max() <= reach[j] + 1e-12, (f, j)
            tightest = max(tightest, distance.max() / reach[j])
    assert tightest > 0.9  # the bound is not vacuous


def test_window_sizes_must_divide_down_to_one():
    with pytest.raises(InputError):
        refine_windows(np.zeros((10, 6)), np.zeros((1, 6)), lambda *a: np.ones(1),
                       window_sizes=(8, 3, 1))


def _random_trajectory(rng: np.random.Generator) -> Trajectory:
    """Three to five quintic moves of random joints, some of them straight (contact) moves."""
    segments, q0, start = [], np.array(HOME_Q_RAD), 0.0
    for _ in range(rng.integers(3, 6)):
        q1 = q0 + rng.uniform(-1.5, 1.5, 6) * (rng.random(6) < 0.5)
        duration = float(rng.uniform(0.3, 2.5))
        s = np.linspace(0.0, 1.0, 200)[:, None]
        dq = q1 - q0
        segments.append(TrajectorySegment(
            "cartesian" if rng.random() < 0.3 else "free", "random move",
            start + s[:, 0] * duration, q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * dq,
            (30 * s**2 - 60 * s**3 + 30 * s**4) / duration * dq,
            (60 * s - 180 * s**2 + 120 * s**3) / duration**2 * dq))
        q0, start = q1, start + duration
    return Trajectory(tuple(segments), (), start)


def _reference(preflight: Preflight, trajectory: Trajectory) -> tuple[Check, int, str] | None:
    """Every target: all tool points against the box, then every pair of links."""
    stream = servo_stream(trajectory, q_hold_rad=HOME_Q_RAD)
    frames = CHAIN.frames_many(stream.q_rad)
    clearance = preflight.workspace.clearance_m(tool_points_m(frames),
                                                contact=stream.contact[:, None])
    if np.any(clearance < 0.0):
        k, p = np.unravel_index(int(np.argmax(clearance < 0.0)), clearance.shape)
        return Check.WORKSPACE, int(k), TOOL_POINTS[p][0]
    hit = SelfCollisionChecker().first_collision_in(frames)
    if hit is None:
        return None
    return Check.SELF_COLLISION, hit.index, f"{hit.link_a} and {hit.link_b}"


def test_random_trajectories_are_refused_where_testing_every_target_refuses_them():
    rng = np.random.default_rng(11)
    table = Workspace.around(SCENE)
    anywhere = Workspace((-1.5, -1.5, -0.5), (1.5, 1.5, 1.5), contact_floor_z_m=-0.5)
    outcomes: dict[object, int] = {}
    for trial in range(60):
        trajectory = _random_trajectory(rng)
        workspace = (anywhere, table.shrunk(-0.3), Workspace(
            (-0.9, -0.9, 0.0), (0.9, 0.9, 0.9), contact_floor_z_m=-0.05))[trial % 3]
        preflight = Preflight(WIDE, 1.0, workspace)
        report = preflight.check(trajectory, q_actual_rad=HOME_Q_RAD)
        expected = _reference(preflight, trajectory)
        got = None if report.passed else report.violation
        assert (got is None) == (expected is None), (trial, report.message(), expected)
        if got is not None:
            assert (got.check, got.sample) == expected[:2], (trial, report.message(), expected)
            assert got.subject.startswith(expected[2]), (trial, got.subject, expected)
        outcomes[None if got is None else got.check] = outcomes.get(
            None if got is None else got.check, 0) + 1
    assert min(outcomes.get(key, 0) for key in (None, Check.WORKSPACE,
                                                Check.SELF_COLLISION)) >= 8, outcomes


def test_first_collision_agrees_with_every_pair_at_every_target_on_random_paths():
    rng = np.random.default_rng(5)
    checker = SelfCollisionChecker()
    hits = 0
    for _ in range(40):
        q = servo_stream(_random_trajectory(rng), q_hold_rad=HOME_Q_RAD).q_rad
        swept, reference = checker.first_collision(q), checker.first_collision_in(
            CHAIN.frames_many(q))
        assert swept == reference
        hits += reference is not None
    assert 8 <= hits <= 32
