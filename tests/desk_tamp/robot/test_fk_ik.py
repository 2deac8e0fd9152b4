"""UR5e forward kinematics, analytic IK and joint limits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.robot import (
    TCP_OFFSET_M,
    IkStatus,
    JointLimits,
    fk,
    fk_tcp,
    ik_all,
    ik_all_tcp,
    ik_closest,
    ik_closest_tcp,
    link_frames,
)
from desk_tamp.robot.ur5e import DH_A_M, DH_D_M, dh_frames

TOL = 1e-6
LIMITS = JointLimits.ur5e_default()


def _well_conditioned(q: np.ndarray) -> bool:
    """Away from the wrist, elbow and shoulder singularities."""
    if abs(math.sin(q[4])) <= 0.05 or abs(math.sin(q[2])) <= 0.05:
        return False
    p05 = dh_frames(q)[5][:3, 3]
    return math.hypot(p05[0], p05[1]) > DH_D_M[3] + 0.01


def _random_configs(n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    configs: list[np.ndarray] = []
    while len(configs) < n:
        q = rng.uniform(LIMITS.position_min, LIMITS.position_max)
        if _well_conditioned(q):
            configs.append(q)
    return configs


def _top_down_tcp(x_m: float, y_m: float, z_m: float, yaw_rad: float = 0.3) -> np.ndarray:
    """A TCP pose pointing straight down at (x, y, z) in the base frame."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x_m, y_m, z_m)
    return T


def test_fk_at_zero_matches_dh_closed_form() -> None:
    T = fk(np.zeros(6))
    expected_xyz = (DH_A_M[1] + DH_A_M[2], -(DH_D_M[3] + DH_D_M[5]), DH_D_M[0] - DH_D_M[4])
    np.testing.assert_allclose(T[:3, 3], expected_xyz, atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)


def test_fk_tcp_is_tool0_shifted_along_tool_z() -> None:
    q = np.array([0.3, -1.2, 1.0, -0.9, 1.4, 0.2])
    T_tool0, T_tcp = fk(q), fk_tcp(q)
    np.testing.assert_allclose(T_tcp[:3, :3], T_tool0[:3, :3])
    np.testing.assert_allclose(T_tcp[:3, 3], T_tool0[:3, 3] + TCP_OFFSET_M * T_tool0[:3, 2])


def test_link_frames_are_read_only_and_end_at_tool0_and_tcp() -> None:
    q = np.array([0.1, -0.5, 0.7, 0.2, -1.1, 2.0])
    frames = link_frames(q)
    names = list(frames)
    assert names[0] == "base_link" and names[-2:] == ["tool0", "tcp"]
    np.testing.assert_array_equal(frames["tool0"], fk(q))
    np.testing.assert_allclose(frames["tcp"], fk_tcp(q))
    with pytest.raises(ValueError):
        frames["tool0"][0, 0] = 2.0


def test_ik_round_trip_and_every_solution_reaches_the_target() -> None:
    worst_closest, worst_fk = 0.0, 0.0
    for q in _random_configs(300, seed=7):
        T = fk(q)
        result = ik_closest(T, q)
        assert result.status is IkStatus.SOLVED, result.detail
        assert result.q is not None and not result.q.flags.writeable
        worst_closest = max(worst_closest, float(np.max(np.abs(result.q - q))))
        solutions = ik_all(T)
        assert 1 <= len(solutions) <= 8
        for sol in solutions:
            assert LIMITS.contains(sol)
            worst_fk = max(worst_fk, float(np.max(np.abs(fk(sol) - T))))
    assert worst_closest < TOL, worst_closest
    assert worst_fk < TOL, worst_fk


def test_ik_closest_shifts_by_two_pi_towards_the_current_configuration() -> None:
    q = np.array([0.4, -1.3, 1.1, -1.2, 1.5, 0.3])
    q_current = q + np.array([-2 * math.pi, 0.0, 0.0, 2 * math.pi, 0.0, -2 * math.pi])
    result = ik_closest(fk(q), q_current)
    assert result.status is IkStatus.SOLVED
    np.testing.assert_allclose(result.q, q_current, atol=TOL)


def test_generic_reachable_pose_has_eight_distinct_branches() -> None:
    T_tcp = _top_down_tcp(0.35, 0.25, 0.12)
    solutions = ik_all_tcp(T_tcp)
    assert len(solutions) == 8
    assert len({tuple(np.round(s, 6)) for s in solutions}) == 8
    for sol in solutions:
        np.testing.assert_allclose(fk_tcp(sol), T_tcp, atol=TOL)
    # Each solution is its own nearest, so ik_closest reports all eight branches.
    branches = {ik_closest_tcp(T_tcp, sol).branch for sol in solutions}
    assert len(branches) == 8


def test_tcp_variant_round_trip() -> None:
    q = np.array([-0.6, -1.9, 1.7, -1.4, -1.57, 0.8])
    result = ik_closest_tcp(fk_tcp(q), q)
    assert result.status is IkStatus.SOLVED
    np.testing.assert_allclose(result.q, q, atol=TOL)


@pytest.mark.parametrize("distance_m", [1.2, 3.0])
def test_far_target_is_out_of_reach_with_a_reason(distance_m: float) -> None:
    T = _top_down_tcp(distance_m / math.sqrt(2), distance_m / math.sqrt(2), 0.2)
    result = ik_closest_tcp(T, np.zeros(6))
    assert result.status is IkStatus.OUT_OF_REACH
    assert result.q is None and not result.reached
    assert "m" in result.detail and result.detail
    assert ik_all_tcp(T) == []


def test_target_on_the_base_axis_is_out_of_reach() -> None:
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.0, 0.5)
    result = ik_closest(T, np.zeros(6))
    assert result.status is IkStatus.OUT_OF_REACH
    assert "joint 1's axis" in result.detail


def test_narrow_limits_give_out_of_limits() -> None:
    narrow = JointLimits.ur5e_default(position_min=-0.1, position_max=0.1)
    T = fk(np.array([2.0, -1.5, 1.5, -1.0, 1.2, 0.5]))
    result = ik_closest(T, np.zeros(6), limits=narrow)
    assert result.status is IkStatus.OUT_OF_LIMITS
    assert ik_all(T, limits=narrow) == []
    assert "limits" in result.detail


def test_wrist_singularity_is_reported_and_holds_q6() -> None:
    q = np.array([0.5, -1.2, 1.3, -0.4, 0.0, 0.7])
    q_current = q + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.25])
    result = ik_closest(fk(q), q_current)
    assert result.status is IkStatus.SINGULAR and result.reached
    assert result.q is not None
    np.testing.assert_allclose(fk(result.q), fk(q), atol=TOL)
    assert result.q[5] == pytest.approx(q_current[5])


@pytest.mark.parametrize("q5_rad", [1e-7, -1e-9, math.pi - 1e-8, math.pi])
def test_near_singular_wrist_is_reported_and_still_exact(q5_rad: float) -> None:
    q = np.array([-0.8, -1.7, -1.4, 0.9, q5_rad, -2.1])
    result = ik_closest(fk(q), q)
    assert result.status is IkStatus.SINGULAR, result.detail
    assert result.q is not None
    np.testing.assert_allclose(fk(result.q), fk(q), atol=1e-9)
    for sol in ik_all(fk(q)):
        np.testing.assert_allclose(fk(sol), fk(q), atol=1e-9)


def test_weights_change_the_preferred_branch_and_are_validated() -> None:
    T_tcp = _top_down_tcp(0.35, 0.25, 0.12)
    solutions = ik_all_tcp(T_tcp)
    a, b = solutions[0], solutions[4]  # opposite shoulder branches
    q_current = a + 0.4 * (b - a)  # nearer a overall ...
    q_current[0] = a[0] + 0.6 * (b[0] - a[0])  # ... but nearer b in joint 1
    np.testing.assert_allclose(ik_closest_tcp(T_tcp, q_current).q, a)
    weighted = ik_closest_tcp(T_tcp, q_current, weights=[100.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(weighted.q, b)
    with pytest.raises(InputError, match="weights"):
        ik_closest_tcp(T_tcp, q_current, weights=[1.0, 2.0])


@pytest.mark.parametrize(
    "bad",
    [np.eye(3), np.full((4, 4), np.nan), np.diag([1.0, 1.0, -1.0, 1.0]), 2.0 * np.eye(4)],
)
def test_malformed_targets_raise_input_errors(bad: np.ndarray) -> None:
    with pytest.raises(InputError, match="T_base_tool0"):
        ik_closest(bad, np.zeros(6))


def test_bad_joint_vector_raises_input_error() -> None:
    with pytest.raises(InputError, match="q_current_rad"):
        ik_closest(np.eye(4), np.zeros(5))
    with pytest.raises(DeskTampError):
        fk([0.0, 0.0, math.inf, 0.0, 0.0, 0.0])


def test_joint_limit_defaults() -> None:
    lim = JointLimits.ur5e_default()
    two_pi = 2 * math.pi
    np.testing.assert_allclose(lim.position_max, [two_pi, two_pi, math.pi, two_pi, two_pi, two_pi])
    np.testing.assert_allclose(lim.position_min, -lim.position_max)
    np.testing.assert_allclose(lim.velocity_max, math.pi)
    np.testing.assert_allclose(lim.acceleration_max, 5.0)


def test_joint_limit_overrides_and_read_only_arrays() -> None:
    accel = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    lim = JointLimits.ur5e_default(acceleration_max=accel, velocity_max=1.5)
    np.testing.assert_allclose(lim.acceleration_max, accel)
    np.testing.assert_allclose(lim.velocity_max, 1.5)
    np.testing.assert_allclose(lim.position_max[2], math.pi)
    accel[0] = 99.0  # the limits hold a copy
    assert lim.acceleration_max[0] == 1.0
    for name in ("position_min", "position_max", "velocity_max", "acceleration_max"):
        array = getattr(lim, name)
        assert array.shape == (6,) and not array.flags.writeable
        with pytest.raises(ValueError):
            array[0] = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        lim.velocity_max = np.ones(6)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"velocity_max": 0.0}, "velocity_max"),
        ({"acceleration_max": [1.0, 2.0]}, "acceleration_max"),
        ({"position_min": 1.0, "position_max": 0.5}, "position_min"),
    ],
)
def test_invalid_joint_limits_name_the_field(overrides: dict, field: str) -> None:
    with pytest.raises(InputError, match=field):
        JointLimits.ur5e_default(**overrides)


_angle = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.tuples(_angle, _angle, st.floats(-math.pi, math.pi), _angle, _angle, _angle))
def test_property_ik_inverts_fk(q_tuple: tuple[float, ...]) -> None:
    q = np.array(q_tuple)
    assume(_well_conditioned(q))
    result = ik_closest(fk(q), q)
    assert result.status is IkStatus.SOLVED
    np.testing.assert_allclose(result.q, q, atol=TOL)
