"""Sampling a timed trajectory at arbitrary times, and on the robot controller's clock.

:func:`sample_trajectory` is the reference every executor follows: inside a segment the
cubic Hermite interpolation of the samples' q and qd; before the first segment, in the
gaps a gripper dwell leaves and after the end, the last q held with zero velocity.

:func:`servo_stream` resamples a trajectory on a fixed period (the UR controller's 2 ms,
:data:`desk_tamp.robot.ur5e.CONTROLLER_PERIOD_S`): the joint targets a servo loop sends
one per period, whether a contact is planned at each, and the tick at which each gripper
event fires (the first tick at or after its time). The pre-flight check, the servo loop
and the URScript writer all read this one stream, so what is checked is what is sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.robot.ur5e import CONTROLLER_PERIOD_S, N_JOINTS, as_joint_vector

CONTACT_KIND = "cartesian"
"""Segments of this kind are where the primitives plan contacts (straight moves)."""
_TICK_EPS = 1e-9


def sample_trajectory(
    trajectory: Trajectory, times_s: NDArray[np.float64], *, q_hold_rad: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint positions (rad) and velocities (rad/s), shape (len(times_s), 6), at ``times_s``.

    Inside a segment: cubic Hermite through the samples' q and qd. Before the first
    segment, in gaps and after the last: the previous segment's last q (or the first
    segment's first q before it; ``q_hold_rad`` when there are no segments), velocity 0.
    ``times_s`` may come in any order; a NaN time gets the first segment's first q.
    """
    t = np.asarray(times_s, dtype=np.float64)
    q = np.empty((len(t), N_JOINTS))
    qd = np.zeros((len(t), N_JOINTS))
    if not trajectory.segments:
        q[:] = np.asarray(q_hold_rad, dtype=np.float64)
        return q, qd
    q[:] = trajectory.segments[0].q_rad[0]
    if np.all(t[1:] >= t[:-1]):  # sorted, no NaN: the servo clock's case
        _fill_sorted(trajectory, t, q, qd)
        return q, qd
    order = np.argsort(t, kind="stable")
    order = order[~np.isnan(t[order])]
    q_sorted, qd_sorted = q[order], qd[order]
    _fill_sorted(trajectory, t[order], q_sorted, qd_sorted)
    q[order], qd[order] = q_sorted, qd_sorted
    return q, qd


def _fill_sorted(trajectory: Trajectory, t: NDArray[np.float64], q: NDArray[np.float64],
                 qd: NDArray[np.float64]) -> None:
    """Write the samples at the non-decreasing times ``t`` (s) into ``q``, ``qd`` (N, 6).

    ``q`` already holds the first segment's first q and ``qd`` zeros. Segments are in time
    order and do not overlap (:class:`Trajectory` checks it), so segment k owns the index
    range ``[a_k, b_k)`` of the times in ``[start_s, end_s)`` and holds its last q on
    ``[b_k, a_{k+1})``: each target is computed once, from its own segment's range.
    """
    segments = trajectory.segments
    a = np.searchsorted(t, [seg.start_s for seg in segments], side="left")
    b = np.searchsorted(t, [seg.end_s for seg in segments], side="left")
    stops = [*a[1:].tolist(), len(t)]
    for seg, lo, hi, stop in zip(segments, a.tolist(), b.tolist(), stops, strict=True):
        q[hi:stop] = seg.q_rad[-1]
        if hi <= lo or len(seg.t_s) < 2:
            continue
        ts = t[lo:hi]
        i = np.clip(np.searchsorted(seg.t_s, ts, side="right") - 1, 0, len(seg.t_s) - 2)
        j = i + 1
        h = (seg.t_s[j] - seg.t_s[i])[:, None]
        s = (ts - seg.t_s[i])[:, None] / h
        q0, q1 = np.take(seg.q_rad, i, axis=0), np.take(seg.q_rad, j, axis=0)
        m0 = np.take(seg.qd_rad_s, i, axis=0) * h
        m1 = np.take(seg.qd_rad_s, j, axis=0) * h
        s2, s3 = s * s, s * s * s
        q[lo:hi] = ((2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * m0
                    + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * m1)
        qd[lo:hi] = ((6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * m0
                     + (-6 * s2 + 6 * s) * q1 + (3 * s2 - 2 * s) * m1) / h


@dataclass(frozen=True, eq=False)
class ServoStream:
    """A trajectory on the servo clock: target k is for time ``k * period_s`` (s).

    ``q_rad``/``qd_rad_s`` (N + 1, 6) read-only, rad and rad/s, k = 0 .. N where N
    periods cover the whole trajectory; ``contact`` (N + 1,) whether a contact is planned
    at target k (the segment last started is a straight move); ``gripper_ticks`` the
    ``(tick, command)`` of every gripper event, in order.
    """

    period_s: float
    q_rad: NDArray[np.float64]
    qd_rad_s: NDArray[np.float64]
    contact: NDArray[np.bool_]
    gripper_ticks: tuple[tuple[int, str], ...]

    @property
    def ticks(self) -> int:
        """Number of periods N (the last target is for ``N * period_s``)."""
        return len(self.q_rad) - 1

    @property
    def times_s(self) -> NDArray[np.float64]:
        """Time of each target (s, trajectory clock)."""
        return np.arange(len(self.q_rad)) * self.period_s


def servo_stream(trajectory: Trajectory, *, q_hold_rad: ArrayLike,
                 period_s: float = CONTROLLER_PERIOD_S) -> ServoStream:
    """Resample ``trajectory`` every ``period_s`` (s); ``q_hold_rad`` if it has no segments."""
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise InputError("period_s", f"{period_s}; valid: a positive time in s")
    hold = as_joint_vector(q_hold_rad, field="q_hold_rad")
    n = math.ceil(trajectory.duration_s / period_s - _TICK_EPS)
    t = np.arange(n + 1) * period_s
    q, qd = sample_trajectory(trajectory, t, q_hold_rad=hold)
    contact = np.zeros(n + 1, dtype=bool)
    if trajectory.segments:  # the segment last started: its start ticks are in time order
        first = np.searchsorted(t, [seg.start_s - _TICK_EPS for seg in trajectory.segments])
        first[0] = 0
        stops = [*first[1:].tolist(), n + 1]
        for seg, lo, stop in zip(trajectory.segments, first.tolist(), stops, strict=True):
            contact[lo:stop] = seg.kind == CONTACT_KIND
    ticks = tuple((min(n, math.ceil(e.time_s / period_s - _TICK_EPS)), e.command)
                  for e in trajectory.gripper_events)
    for values in (q, qd, contact):  # fresh arrays of this call: frozen without a copy
        values.setflags(write=False)
    return ServoStream(period_s=float(period_s), q_rad=q, qd_rad_s=qd, contact=contact,
                       gripper_ticks=ticks)
