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
from desk_tamp.motion.validity import frozen
from desk_tamp.robot.ur5e import CONTROLLER_PERIOD_S, as_joint_vector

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
    """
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
    if trajectory.segments:
        contact[:] = trajectory.segments[0].kind == CONTACT_KIND
    for seg in trajectory.segments:
        contact[t >= seg.start_s - _TICK_EPS] = seg.kind == CONTACT_KIND
    ticks = tuple((min(n, math.ceil(e.time_s / period_s - _TICK_EPS)), e.command)
                  for e in trajectory.gripper_events)
    return ServoStream(period_s=float(period_s), q_rad=frozen(q), qd_rad_s=frozen(qd),
                       contact=_frozen_bool(contact), gripper_ticks=ticks)


def _frozen_bool(values: NDArray[np.bool_]) -> NDArray[np.bool_]:
    out = np.array(values, dtype=bool)
    out.setflags(write=False)
    return out
