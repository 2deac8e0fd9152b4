"""The servo stream: 2 ms targets through the trajectory, gripper ticks, planned contacts."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.motion.sampling import sample_trajectory, servo_stream
from desk_tamp.motion.trajectory import GripperEvent, Trajectory, TrajectorySegment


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


# The straightforward sampling that masks every time once per segment (the code before
# the index-range version, kept verbatim): the fast one must match it bit for bit.
def _reference_sample(trajectory, times_s, *, q_hold_rad):
    t = np.asarray(times_s, dtype=np.float64)
    q = np.tile(np.asarray(q_hold_rad, dtype=np.float64), (len(t), 1))
    qd = np.zeros_like(q)
    if trajectory.segments:
        q[:] = trajectory.segments[0].q_rad[0]
    for seg in trajectory.segments:
        q[t >= seg.end_s] = seg.q_rad[-1]
        inside = (t >= seg.start_s) & (t < seg.end_s)
        if not np.any(inside) or len(seg.t_s) < 2:
            continue
        ts = t[inside]
        i = np.clip(np.searchsorted(seg.t_s, ts, side="right") - 1, 0, len(seg.t_s) - 2)
        h = (seg.t_s[i + 1] - seg.t_s[i])[:, None]
        s = (ts - seg.t_s[i])[:, None] / h
        q0, q1 = seg.q_rad[i], seg.q_rad[i + 1]
        m0, m1 = seg.qd_rad_s[i] * h, seg.qd_rad_s[i + 1] * h
        s2, s3 = s * s, s * s * s
        q[inside] = ((2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * m0
                     + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * m1)
        qd[inside] = ((6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * m0
                      + (-6 * s2 + 6 * s) * q1 + (3 * s2 - 2 * s) * m1) / h
    return q, qd


def _reference_contact(trajectory, t):
    contact = np.zeros(len(t), dtype=bool)
    if trajectory.segments:
        contact[:] = trajectory.segments[0].kind == "cartesian"
    for seg in trajectory.segments:
        contact[t >= seg.start_s - 1e-9] = seg.kind == "cartesian"
    return contact


def _random_trajectory(rng: np.random.Generator, period_s: float) -> Trajectory:
    """0-6 joined segments of 1-40 knots (some on the period's ticks), random kinds, with
    gripper dwells between them of 0, whole periods or any length."""
    segments, events, q0, now = [], [], rng.uniform(-2.0, 2.0, 6), 0.0
    for _ in range(rng.integers(0, 7)):
        if rng.random() < 0.5:
            dwell = [0.0, period_s * rng.integers(1, 20), rng.uniform(0.0, 0.05)][rng.integers(3)]
            events.append(GripperEvent(now, ["open", "close", "relax"][rng.integers(3)]))
            now += float(dwell)
        n = int(rng.choice([1, 2, 3, int(rng.integers(4, 41))]))
        if rng.random() < 0.4:  # knots on ticks: times exactly at segment boundaries
            steps = np.cumsum(rng.integers(1, 30, n - 1)) * period_s
            t = now + np.concatenate([[0.0], steps])
        else:
            t = now + np.concatenate([[0.0], np.cumsum(rng.uniform(1e-4, 0.08, n - 1))])
        if n > 1 and np.any(np.diff(t) <= 0.0):
            continue
        q = q0 + np.concatenate([np.zeros((1, 6)), np.cumsum(rng.normal(0, 0.05, (n - 1, 6)), 0)])
        qd = rng.normal(0.0, 0.5, (n, 6))
        kind = "cartesian" if rng.random() < 0.5 else "free"
        segments.append(TrajectorySegment(kind, "random", t, q, qd, np.zeros((n, 6))))
        q0, now = q[-1], float(t[-1])
    if rng.random() < 0.3:
        events.append(GripperEvent(now, "open"))
        now += float(rng.uniform(0.0, 0.03))
    return Trajectory(tuple(segments), tuple(events), now)


def test_the_stream_matches_masking_every_time_per_segment_bit_for_bit():
    rng = np.random.default_rng(18)
    hold = np.linspace(-1.0, 1.0, 6)
    for _ in range(300):
        period_s = float(rng.choice([0.002, 0.008, rng.uniform(5e-4, 0.02)]))
        trajectory = _random_trajectory(rng, period_s)
        stream = servo_stream(trajectory, q_hold_rad=hold, period_s=period_s)
        q, qd = _reference_sample(trajectory, stream.times_s, q_hold_rad=hold)
        np.testing.assert_array_equal(stream.q_rad, q, strict=True)
        np.testing.assert_array_equal(stream.qd_rad_s, qd, strict=True)
        np.testing.assert_array_equal(stream.contact,
                                      _reference_contact(trajectory, stream.times_s), strict=True)
        assert not (stream.q_rad.flags.writeable or stream.qd_rad_s.flags.writeable
                    or stream.contact.flags.writeable)


def test_sampling_at_times_in_any_order_matches_the_reference_bit_for_bit():
    rng = np.random.default_rng(5)
    hold = np.linspace(-1.0, 1.0, 6)
    for _ in range(200):
        trajectory = _random_trajectory(rng, 0.002)
        knots = np.concatenate([seg.t_s for seg in trajectory.segments] + [[0.0]])
        end = trajectory.duration_s
        times = np.concatenate([rng.uniform(-0.05, end + 0.05, 30), rng.choice(knots, 10),
                                [np.nan, np.inf, -np.inf, end, end]])
        if rng.random() < 0.5:
            rng.shuffle(times)
        else:
            times = np.sort(times)  # NaN last, so not all in order
        for t in (times, np.sort(times[np.isfinite(times)])):
            q, qd = sample_trajectory(trajectory, t, q_hold_rad=hold)
            q_ref, qd_ref = _reference_sample(trajectory, t, q_hold_rad=hold)
            np.testing.assert_array_equal(q, q_ref, strict=True)
            np.testing.assert_array_equal(qd, qd_ref, strict=True)
