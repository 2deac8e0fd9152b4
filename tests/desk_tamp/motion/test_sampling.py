"""The servo stream: 2 ms targets through the trajectory, gripper ticks, planned contacts."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.motion.sampling import sample_trajectory, servo_stream
from desk_tamp.motion.trajectory import Trajectory, TrajectorySegment


def line(q0, q1, *, kind: str, duration_s: float, n: int = 11) -> TrajectorySegment:
    t = np.linspace(0.0, duration_s, n)
    s = (t / duration_s)[:, None]
    dq = np.asarray(q1, float) - np.asarray(q0, float)
    q = np.asarray(q0, float) + s * dq
    qd = np.tile(dq / duration_s, (n, 1))
    return TrajectorySegment(kind, kind, t, q, qd, np.zeros_like(q))


def test_targets_gripper_ticks_and_contacts():
    a, b, c = np.zeros(6), np.full(6, 0.1), np.full(6, 0.3)
    trajectory = (Trajectory.empty()
                  .then_segment(line(a, b, kind="free", duration_s=0.1), kind="free")
                  .then_gripper("close", dwell_s=0.0101)
                  .then_segment(line(b, c, kind="cartesian", duration_s=0.05), kind="cartesian"))
    stream = servo_stream(trajectory, q_hold_rad=np.ones(6))
    assert stream.period_s == 0.002 and stream.ticks == 81  # ceil(0.1601 / 0.002)
    np.testing.assert_allclose(stream.q_rad[0], a)
    np.testing.assert_allclose(stream.q_rad[50], b)  # 0.1 s: the end of the free move
    np.testing.assert_allclose(stream.q_rad[-1], c)
    q, _ = sample_trajectory(trajectory, stream.times_s, q_hold_rad=np.ones(6))
    np.testing.assert_array_equal(stream.q_rad, q)
    assert stream.gripper_ticks == ((50, "close"),)
    # Free until the straight move starts at 0.1101 s (tick 56), contact from there on.
    assert not stream.contact[:56].any() and stream.contact[56:].all()
    assert not stream.q_rad.flags.writeable


def test_an_empty_trajectory_holds_where_the_arm_is():
    stream = servo_stream(Trajectory.empty().then_gripper("open", dwell_s=0.01),
                          q_hold_rad=np.ones(6))
    assert stream.ticks == 5 and stream.gripper_ticks == ((0, "open"),)
    np.testing.assert_array_equal(stream.q_rad, np.ones((6, 6)))
    with pytest.raises(InputError, match="period_s"):
        servo_stream(Trajectory.empty(), q_hold_rad=np.ones(6), period_s=0.0)
