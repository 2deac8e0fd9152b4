"""TOPP-RA timing: limits hold on dense samples, speed fraction scales, degenerate paths."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desk_tamp.errors import InputError
from desk_tamp.motion import TimingStatus, time_parameterize
from desk_tamp.robot import JointLimits

from .helpers import distance_to_polyline

LIMITS = JointLimits.ur5e_default()
TOL = 1e-9
CHECK_HZ = 5000.0


def _random_path(seed: int, n_waypoints: int, step_rad: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = LIMITS.position_min + 0.05, LIMITS.position_max - 0.05
    q = rng.uniform(lo / 2, hi / 2)
    path = [q]
    for _ in range(n_waypoints - 1):
        q = np.clip(q + rng.uniform(-step_rad, step_rad, size=6), lo, hi)
        path.append(q)
    return np.array(path)


def _assert_within_limits(waypoints: np.ndarray, speed_fraction: float) -> None:
    result = time_parameterize(waypoints, limits=LIMITS, speed_fraction=speed_fraction)
    assert result.ok, result.detail
    seg, profile = result.segment, result.profile
    assert seg is not None and profile is not None
    vmax = speed_fraction * LIMITS.velocity_max
    amax = speed_fraction**2 * LIMITS.acceleration_max

    # 1. The continuous result, sampled at 5 kHz (10x finer than the stored 2 ms samples).
    t = np.linspace(0.0, seg.duration_s, int(seg.duration_s * CHECK_HZ) + 2)
    q, qd, qdd = profile.evaluate(t)
    assert np.all(q >= LIMITS.position_min - TOL) and np.all(q <= LIMITS.position_max + TOL)
    assert np.max(np.abs(qd) / vmax) <= 1.0 + TOL
    assert np.max(np.abs(qdd) / amax) <= 1.0 + TOL

    # 2. The stored samples, by finite differences (mean velocity / acceleration per step).
    dt = np.diff(seg.t_s)
    np.testing.assert_allclose(dt, seg.dt_s, rtol=1e-9)
    assert seg.dt_s <= 0.002 + 1e-12
    v_fd = np.diff(seg.q_rad, axis=0) / dt[:, None]
    a_fd = np.diff(seg.qd_rad_s, axis=0) / dt[:, None]
    assert np.max(np.abs(v_fd) / vmax) <= 1.0 + 1e-6
    assert np.max(np.abs(a_fd) / amax) <= 1.0 + 1e-6
    assert np.max(np.abs(seg.qd_rad_s) / vmax) <= 1.0 + TOL
    assert np.max(np.abs(seg.qdd_rad_s2) / amax) <= 1.0 + TOL

    # Rest to rest, from the first waypoint to the last, close to the polyline.
    np.testing.assert_allclose(seg.q_rad[0], waypoints[0], atol=1e-9)
    np.testing.assert_allclose(seg.q_rad[-1], waypoints[-1], atol=1e-9)
    np.testing.assert_allclose(seg.qd_rad_s[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(seg.qd_rad_s[-1], 0.0, atol=1e-9)
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-6)
    assert np.max(distance_to_polyline(q, waypoints)) <= 0.005 + 1e-9
    for array in (seg.t_s, seg.q_rad, seg.qd_rad_s, seg.qdd_rad_s2):
        assert not array.flags.writeable


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_waypoints=st.integers(2, 8),
    step_rad=st.floats(0.05, 2.5),
    speed_fraction=st.sampled_from([1.0, 0.7, 0.3]),
)
def test_random_paths_respect_limits_when_sampled_densely(
    seed: int, n_waypoints: int, step_rad: float, speed_fraction: float
) -> None:
    _assert_within_limits(_random_path(seed, n_waypoints, step_rad), speed_fraction)


@pytest.mark.parametrize("seed", range(6))
def test_seeded_long_paths_respect_limits(seed: int) -> None:
    _assert_within_limits(_random_path(seed, 6, 2.0), 1.0)


def test_speed_fraction_scales_duration_and_limits() -> None:
    path = _random_path(11, 5, 1.0)
    fast = time_parameterize(path, limits=LIMITS, speed_fraction=1.0)
    slow = time_parameterize(path, limits=LIMITS, speed_fraction=0.5)
    assert fast.segment is not None and slow.segment is not None
    # Velocity limits x f and acceleration limits x f^2 time-scale the motion by 1/f.
    assert slow.segment.duration_s == pytest.approx(2.0 * fast.segment.duration_s, rel=0.05)
    assert np.max(np.abs(slow.segment.qd_rad_s)) <= 0.5 * np.pi + TOL
    assert np.max(np.abs(slow.segment.qdd_rad_s2)) <= 0.25 * 5.0 + TOL
    # The fast one actually uses most of what it is allowed (it is time-optimal).
    assert fast.segment.peak_velocity_ratio > 0.8 or fast.segment.peak_acceleration_ratio > 0.8


def test_tighter_joint_limits_are_obeyed() -> None:
    limits = JointLimits.ur5e_default(velocity_max=[1.0, 1.0, 1.0, 2.0, 2.0, 2.0],
                                      acceleration_max=2.0)
    result = time_parameterize(_random_path(3, 4, 1.5), limits=limits)
    assert result.segment is not None
    assert np.all(np.max(np.abs(result.segment.qd_rad_s), axis=0) <= limits.velocity_max + TOL)
    assert np.max(np.abs(result.segment.qdd_rad_s2)) <= 2.0 + TOL


def test_single_waypoint_and_zero_length_paths_take_no_time() -> None:
    q = np.array([0.1, -1.0, 1.0, -1.5, -1.5, 0.0])
    for waypoints in (q[None, :], np.stack([q, q, q])):
        result = time_parameterize(waypoints, limits=LIMITS)
        assert result.status is TimingStatus.OK
        seg = result.segment
        assert seg is not None and seg.duration_s == 0.0 and seg.t_s.tolist() == [0.0]
        np.testing.assert_array_equal(seg.q_rad, q[None, :])
        np.testing.assert_array_equal(seg.qd_rad_s, 0.0)


def test_repeated_waypoints_inside_a_path_are_fine() -> None:
    path = _random_path(5, 4, 1.0)
    doubled = np.repeat(path, 2, axis=0)
    result = time_parameterize(doubled, limits=LIMITS)
    assert result.ok, result.detail


def test_unreachable_tolerance_is_a_typed_failure() -> None:
    result = time_parameterize(_random_path(1, 4, 1.5), limits=LIMITS,
                               path_tolerance_rad=1e-9, max_attempts=2)
    assert result.status is TimingStatus.PATH_DEVIATION
    assert result.segment is None and "off the polyline" in result.detail


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"speed_fraction": 0.0}, "speed_fraction"),
        ({"speed_fraction": 1.5}, "speed_fraction"),
        ({"speed_fraction": float("nan")}, "speed_fraction"),
        ({"dt_s": -1.0}, "dt_s"),
        ({"margin": 1.2}, "margin"),
        ({"max_attempts": 0}, "max_attempts"),
    ],
)
def test_bad_arguments_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(InputError) as info:
        time_parameterize(_random_path(0, 3, 0.5), limits=LIMITS, **kwargs)
    assert info.value.field == field


def test_waypoints_outside_limits_or_malformed_are_input_errors() -> None:
    path = _random_path(0, 3, 0.5)
    path[1, 2] = 4.0  # elbow limit is pi
    with pytest.raises(InputError, match="outside the joint position limits"):
        time_parameterize(path, limits=LIMITS)
    with pytest.raises(InputError) as info:
        time_parameterize(np.zeros((3, 5)), limits=LIMITS)
    assert info.value.field == "waypoints_rad"
