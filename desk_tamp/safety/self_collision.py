"""Self-collision of the arm and gripper along many configurations at once.

The checked link pairs and their cylinders are the collision model's
(:func:`desk_tamp.collision.robot_geometry.self_check_pairs`: non-adjacent links, the
gripper's rigid group excluded). Three stages, each exact about what it lets through:

1. bounding spheres of every cylinder, vectorised over all configurations and pairs;
2. capsules (the cylinder with hemispherical caps, which contains it) for the pairs
   whose spheres overlap: segment-to-segment distance minus both radii;
3. FCL's cylinder-cylinder test for the pairs whose capsules overlap (adjacent-but-one
   links legally come within 0.4 mm, so capsules alone would refuse legal motions).
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.collision.robot_geometry import (
    ChainKinematics,
    RobotCylinder,
    robot_cylinders,
    self_check_pairs,
)

_PARALLEL_EPS = 1e-12


@dataclass(frozen=True)
class SelfCollision:
    """The first self-colliding configuration: its index and the two links."""

    index: int
    link_a: str
    link_b: str


class SelfCollisionChecker:
    """Checks configurations (N, 6) for self-collision (see the module docstring)."""

    def __init__(self) -> None:
        self._cylinders: tuple[RobotCylinder, ...] = robot_cylinders()
        pairs = self_check_pairs(self._cylinders)
        self._i = np.array([i for i, _ in pairs], dtype=np.intp)
        self._j = np.array([j for _, j in pairs], dtype=np.intp)
        self._chain = ChainKinematics.ur5e()
        self._frame = np.array([c.frame_index for c in self._cylinders], dtype=np.intp)
        self._T_local = np.stack([c.T_frame_cylinder for c in self._cylinders])
        self._radius = np.array([c.radius_m for c in self._cylinders])
        self._half = np.array([c.length_m / 2 for c in self._cylinders])
        self._sphere = np.hypot(self._radius, self._half)
        self._fcl = [fcl.CollisionObject(fcl.Cylinder(float(c.radius_m), float(c.length_m)))
                     for c in self._cylinders]

    @property
    def chain(self) -> ChainKinematics:
        """The kinematics it poses the links with."""
        return self._chain

    def first_collision(self, q_rad: ArrayLike) -> SelfCollision | None:
        """The first configuration of ``q_rad`` (N, 6), rad, in self-collision, or None."""
        return self.first_collision_in(self._chain.frames_many(q_rad))

    def first_collision_in(self, frames: NDArray[np.float64]) -> SelfCollision | None:
        """:meth:`first_collision` given the chain frames (N, 8, 4, 4) of the configurations."""
        centre, axis = self._centres_and_axes(frames)  # (n_cylinders, N, 3)
        reach = self._sphere[self._i] + self._sphere[self._j]
        delta = centre[self._i] - centre[self._j]
        p_idx, n_idx = np.nonzero(np.einsum("pnk,pnk->pn", delta, delta)
                                  < (reach * reach)[:, None])
        if len(n_idx) == 0:
            return None
        i, j = self._i[p_idx], self._j[p_idx]
        distance = _segment_distance(centre[i, n_idx], axis[i, n_idx], self._half[i],
                                     centre[j, n_idx], axis[j, n_idx], self._half[j])
        near = distance < self._radius[i] + self._radius[j]
        for n, a, b in sorted(zip(n_idx[near], i[near], j[near], strict=True)):
            T = frames[n, self._frame]
            if self._collide(T[a] @ self._T_local[a], T[b] @ self._T_local[b], int(a), int(b)):
                return SelfCollision(int(n), self._cylinders[a].link_name,
                                     self._cylinders[b].link_name)
        return None

    def _centres_and_axes(self, frames: NDArray[np.float64]
                          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each cylinder's centre and unit axis (n_cylinders, N, 3) in the base frame."""
        n = len(frames)
        centre = np.empty((len(self._cylinders), n, 3))
        axis = np.empty_like(centre)
        for f in np.unique(self._frame):
            idx = np.nonzero(self._frame == f)[0]
            local = np.concatenate([self._T_local[idx, :, 3], self._T_local[idx, :, 2]]).T
            out = np.tensordot(local, frames[:, f, :3], axes=([0], [2]))  # (2m, N, 3)
            centre[idx] = out[: len(idx)]
            axis[idx] = out[len(idx):]
        return centre, axis

    def _collide(self, T_a: NDArray, T_b: NDArray, a: int, b: int) -> bool:
        for obj, T in ((self._fcl[a], T_a), (self._fcl[b], T_b)):
            obj.setRotation(np.ascontiguousarray(T[:3, :3]))
            obj.setTranslation(np.ascontiguousarray(T[:3, 3]))
        return fcl.collide(self._fcl[a], self._fcl[b], fcl.CollisionRequest(),
                           fcl.CollisionResult()) > 0


def _segment_distance(c1: NDArray, u1: NDArray, h1: NDArray, c2: NDArray, u2: NDArray,
                      h2: NDArray) -> NDArray[np.float64]:
    """Distance (m) between segments ``c ± h u`` (rows; unit axes ``u``), vectorised.

    The closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9),
    parametrised by signed offsets s, t along each axis from the centres.
    """
    w = c1 - c2
    b = np.sum(u1 * u2, axis=-1)
    d = np.sum(u1 * w, axis=-1)
    e = np.sum(u2 * w, axis=-1)
    denom = 1.0 - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > _PARALLEL_EPS, (b * e - d) / denom, 0.0)
    s = np.clip(s, -h1, h1)
    t = np.clip(b * s + e, -h2, h2)
    s = np.clip(b * t - d, -h1, h1)
    delta = w + s[:, None] * u1 - t[:, None] * u2
    return np.linalg.norm(delta, axis=-1)
