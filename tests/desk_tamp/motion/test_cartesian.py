"""Cartesian segments: straight TCP lines by IK, with branch-flip, reach and collision checks."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from desk_tamp.errors import InputError
from desk_tamp.motion import CartesianStatus, interpolate_poses, plan_cartesian, time_parameterize
from desk_tamp.robot import JointLimits, fk_tcp, ik_closest_tcp

from .helpers import Q_HOME, TableWorld, top_down_tcp

LIMITS = JointLimits.ur5e_default()
TABLE = TableWorld()
T_ABOVE = top_down_tcp(0.5, 0.1, 0.25, yaw_rad=0.4)
T_DOWN = top_down_tcp(0.5, 0.1, 0.05, yaw_rad=0.4)


def _q_at(T: np.ndarray) -> np.ndarray:
    ik = ik_closest_tcp(T, Q_HOME)
    assert ik.q is not None
    return np.array(ik.q)


def _distance_to_segment_m(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    w = min(1.0, max(0.0, float((p - a) @ ab / (ab @ ab))))
    return float(np.linalg.norm(p - (a + w * ab)))


def test_straight_down_approach_stays_on_the_line() -> None:
    q0 = _q_at(T_ABOVE)
    result = plan_cartesian(T_ABOVE, T_DOWN, q_start=q0, is_valid=TABLE)
    assert result.status is CartesianStatus.SOLVED, result.detail
    path = result.path_rad
    assert not path.flags.writeable
    assert len(path) == result.n_steps + 1 == 41  # 0.2 m at 5 mm
    np.testing.assert_array_equal(path[0], q0)
    assert float(np.max(np.abs(np.diff(path, axis=0)))) <= 0.2  # no branch flip
    a, b = T_ABOVE[:3, 3], T_DOWN[:3, 3]
    for q in path:
        T = fk_tcp(q)
        assert _distance_to_segment_m(T[:3, 3], a, b) <= 1e-3
        assert Rotation.from_matrix(T[:3, :3].T @ T_ABOVE[:3, :3]).magnitude() <= 1e-6
    np.testing.assert_allclose(fk_tcp(path[-1]), T_DOWN, atol=1e-9)


def test_timed_cartesian_segment_keeps_the_tcp_on_the_line() -> None:
    q0 = _q_at(T_ABOVE)
    result = plan_cartesian(T_ABOVE, T_DOWN, q_start=q0, is_valid=TABLE)
    timing = time_parameterize(result.path_rad, limits=LIMITS, speed_fraction=0.5)
    assert timing.ok and timing.segment is not None, timing.detail
    a, b = T_ABOVE[:3, 3], T_DOWN[:3, 3]
    worst = max(_distance_to_segment_m(fk_tcp(q)[:3, 3], a, b) for q in timing.segment.q_rad)
    assert worst <= 1e-3


def test_path_through_the_wrist_singularity_is_a_branch_flip() -> None:
    # q5 goes from +0.25 to -0.25 rad; near q5 = 0 the wrist is singular and the IK
    # solution nearest the previous one has to swing q4/q6 by large steps.
    qa = np.array([math.pi, -1.6, 1.6, -1.0, 0.25, 0.3])
    qb = qa.copy()
    qb[4] = -0.25
    result = plan_cartesian(fk_tcp(qa), fk_tcp(qb), q_start=qa, is_valid=TABLE)
    assert result.status is CartesianStatus.BRANCH_FLIP, result.detail
    assert result.failed_index is not None and result.failed_fraction is not None
    assert 0.2 < result.failed_fraction < 0.8
    assert len(result.path_rad) == result.failed_index  # the valid prefix
    assert "jumps" in result.detail


def test_line_into_the_table_is_a_collision() -> None:
    q0 = _q_at(T_ABOVE)
    T_below = top_down_tcp(0.5, 0.1, -0.05, yaw_rad=0.4)
    result = plan_cartesian(T_ABOVE, T_below, q_start=q0, is_valid=TABLE)
    assert result.status is CartesianStatus.COLLISION, result.detail
    # The TCP must keep 3 cm above the table: it fails once z < 0.03 m, 22 cm into the 30.
    assert result.failed_fraction == pytest.approx(0.22 / 0.30, abs=0.02)


def test_line_out_of_reach_is_no_ik() -> None:
    q0 = _q_at(T_ABOVE)
    result = plan_cartesian(T_ABOVE, top_down_tcp(1.3, 0.1, 0.25), q_start=q0, is_valid=TABLE)
    assert result.status is CartesianStatus.NO_IK, result.detail
    assert "out_of_reach" in result.detail


def test_q_start_must_match_the_start_pose() -> None:
    q0 = _q_at(T_ABOVE)
    with pytest.raises(InputError) as info:
        plan_cartesian(T_DOWN, T_ABOVE, q_start=q0, is_valid=TABLE)
    assert info.value.field == "q_start"


def test_pose_interpolation_respects_both_step_sizes() -> None:
    turned = T_ABOVE.copy()
    turned[:3, :3] = T_ABOVE[:3, :3] @ Rotation.from_euler("z", 0.5).as_matrix()
    poses = interpolate_poses(T_ABOVE, turned, step_m=0.005, step_rad=0.02)
    assert len(poses) == 26  # 0.5 rad at 0.02 rad, no translation
    np.testing.assert_allclose(poses[0], T_ABOVE, atol=1e-12)
    np.testing.assert_allclose(poses[-1], turned, atol=1e-12)
    angles = [Rotation.from_matrix(p[:3, :3].T @ q[:3, :3]).magnitude()
              for p, q in itertools.pairwise(poses)]
    np.testing.assert_allclose(angles, 0.02, atol=1e-9)
