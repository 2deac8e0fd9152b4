"""Test geometry for the motion planners: a real (if coarse) obstacle check for the UR5e.

The arm is modelled as its kinematic skeleton: straight segments between the origins of
DH frames 1..6 and the TCP, each sampled at a few points and inflated by a radius. A state
is invalid when any sample point dips below the table plane or enters an axis-aligned box.
This is independent of the code under test (it uses only the robot's forward kinematics).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from desk_tamp.robot.ur5e import TCP_OFFSET_M as _TCP_OFFSET_M
from desk_tamp.robot.ur5e import dh_frames

_FRACTIONS = np.linspace(0.0, 1.0, 6)


def skeleton_points(q: np.ndarray) -> np.ndarray:
    """Sample points (M, 3), metres in the base frame, along the arm from the elbow out."""
    frames = dh_frames(q)
    origins = np.empty((7, 3))
    origins[:6] = frames[1:, :3, 3]
    origins[6] = frames[6, :3, 3] + _TCP_OFFSET_M * frames[6, :3, 2]
    a, b = origins[:-1], origins[1:]
    return (a[:, None, :] + _FRACTIONS[None, :, None] * (b - a)[:, None, :]).reshape(-1, 3)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the base frame (metres)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


@dataclass(frozen=True)
class TableWorld:
    """Table plane at ``table_z_m`` plus boxes; every skeleton point keeps ``radius_m`` off.

    Called with a joint vector (rad), returns True when the state is valid.
    """

    table_z_m: float = 0.0
    boxes: tuple[Box, ...] = ()
    radius_m: float = 0.03

    def __call__(self, q: np.ndarray) -> bool:
        pts = skeleton_points(q)
        if pts[:, 2].min() < self.table_z_m + self.radius_m:
            return False
        r = self.radius_m
        for box in self.boxes:
            inside = (
                (pts[:, 0] >= box.lo[0] - r) & (pts[:, 0] <= box.hi[0] + r)
                & (pts[:, 1] >= box.lo[1] - r) & (pts[:, 1] <= box.hi[1] + r)
                & (pts[:, 2] >= box.lo[2] - r) & (pts[:, 2] <= box.hi[2] + r)
            )
            if inside.any():
                return False
        return True


def top_down_tcp(x_m: float, y_m: float, z_m: float, yaw_rad: float = 0.0) -> np.ndarray:
    """A TCP pose (4x4, base frame) pointing straight down at (x, y, z)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x_m, y_m, z_m)
    return T


# A comfortable "elbow up, tool down" reference configuration over the desk.
Q_HOME = np.array([math.pi, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])


def dense_states(path: np.ndarray, step_rad: float) -> np.ndarray:
    """States along a waypoint path, consecutive ones at most ``step_rad`` apart (any joint).

    Written independently of the planners' own interpolation, and stricter: the bound is
    on the largest single-joint change, sampled with ``np.linspace`` per segment.
    """
    out = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / step_rad)))
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


def distance_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Euclidean distance (rad) from each joint vector in ``points`` to the polyline ``path``."""
    best = np.full(len(points), np.inf)
    for a, b in itertools.pairwise(path):
        ab = b - a
        denom = float(ab @ ab)
        w = np.zeros(len(points)) if denom == 0.0 else np.clip((points - a) @ ab / denom, 0, 1)
        best = np.minimum(best, np.linalg.norm(points - (a + w[:, None] * ab), axis=1))
    return best
