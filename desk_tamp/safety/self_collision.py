"""Self-collision of the arm and gripper along many configurations at once.

The checked link pairs and their cylinders are the collision model's
(:func:`desk_tamp.collision.robot_geometry.self_check_pairs`: non-adjacent links, the
gripper's rigid group excluded). Three stages, each exact about what it lets through:

1. bounding spheres of every cylinder, vectorised over all configurations and pairs;
2. capsules (the cylinder with hemispherical caps, which contains it) for the pairs
   whose spheres overlap: segment-to-segment distance minus both radii;
3. FCL's cylinder-cylinder test for the pairs whose capsules overlap (adjacent-but-one
   links legally come within 0.4 mm, so capsules alone would refuse legal motions).

:meth:`SelfCollisionChecker.first_collision_in` runs them on every configuration and
pair (the reference). :meth:`SelfCollisionChecker.first_collision` first sweeps the
configurations as a trajectory (:func:`desk_tamp.safety.sweep.refine_windows`): a pair's
capsule gap changes by at most ``Σ reach_j |Δq_j|`` over the joints between its two
links (the joints below both move them together), so windows of targets whose gap at the
middle target exceeds that bound are cleared without posing their links, and the three
stages run only on the (configuration, pair) it keeps. Both return the same collision.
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
from desk_tamp.safety.sweep import joint_reach_m, refine_windows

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
        self._reach = np.stack([self._pair_reach(int(i), int(j)) for i, j in pairs])
        self._fcl = [fcl.CollisionObject(fcl.Cylinder(float(c.radius_m), float(c.length_m)))
                     for c in self._cylinders]

    @property
    def chain(self) -> ChainKinematics:
        """The kinematics it poses the links with."""
        return self._chain

    def first_collision(self, q_rad: ArrayLike) -> SelfCollision | None:
        """The first configuration of ``q_rad`` (N, 6), rad, in self-collision, or None.

        Sweeps the rows as consecutive targets (module docstring); the result is
        :meth:`first_collision_in`'s on the same configurations.
        """
        q = np.asarray(q_rad, dtype=np.float64)
        self._chain.frames_many(q[:0])  # the shape check, with its message

        def gap_at(anchor: NDArray[np.intp], lo: NDArray[np.intp], hi: NDArray[np.intp],
                   window: NDArray[np.intp], pair: NDArray[np.intp]) -> NDArray[np.float64]:
            del lo, hi  # a capsule gap does not depend on the window
            centre, axis = self._centres_and_axes(self._chain.frames_many(q[anchor]))
            return self._capsule_gap(centre, axis, window, pair)

        n_idx, p_idx = refine_windows(q, self._reach, gap_at)
        if len(n_idx) == 0:
            return None
        rows, n_local = np.unique(n_idx, return_inverse=True)
        hit = self._first_hit(self._chain.frames_many(q[rows]), n_local, p_idx)
        return None if hit is None else SelfCollision(int(rows[hit.index]), hit.link_a,
                                                      hit.link_b)

    def first_collision_in(self, frames: NDArray[np.float64]) -> SelfCollision | None:
        """The first of the configurations with chain frames (N, 8, 4, 4) in self-collision,
        every pair tested at every configuration (the reference :meth:`first_collision`
        agrees with)."""
        n_idx, p_idx = np.meshgrid(np.arange(len(frames)), np.arange(len(self._i)),
                                   indexing="ij")
        return self._first_hit(frames, n_idx.ravel(), p_idx.ravel())

    def _first_hit(self, frames: NDArray[np.float64], n_idx: NDArray[np.intp],
                   p_idx: NDArray[np.intp]) -> SelfCollision | None:
        """Stages 1-3 on the (configuration, pair) ``(n_idx, p_idx)``, in (n, a, b) order."""
        centre, axis = self._centres_and_axes(frames)
        i, j = self._i[p_idx], self._j[p_idx]
        reach = self._sphere[i] + self._sphere[j]
        delta = centre[:, i, n_idx] - centre[:, j, n_idx]
        inside = np.sum(delta * delta, axis=0) < reach * reach
        n_idx, p_idx = n_idx[inside], p_idx[inside]
        if len(n_idx) == 0:
            return None
        near = self._capsule_gap(centre, axis, n_idx, p_idx) < 0.0
        i, j = self._i[p_idx], self._j[p_idx]
        for n, a, b in sorted(zip(n_idx[near], i[near], j[near], strict=True)):
            T = frames[n, self._frame]
            if self._collide(T[a] @ self._T_local[a], T[b] @ self._T_local[b], int(a), int(b)):
                return SelfCollision(int(n), self._cylinders[a].link_name,
                                     self._cylinders[b].link_name)
        return None

    def _capsule_gap(self, centre: NDArray[np.float64], axis: NDArray[np.float64],
                     n_idx: NDArray[np.intp], p_idx: NDArray[np.intp]) -> NDArray[np.float64]:
        """Capsule gap (m) of pair ``p_idx`` in configuration ``n_idx`` of the cylinders'
        ``centre``/``axis`` (:meth:`_centres_and_axes`)."""
        i, j = self._i[p_idx], self._j[p_idx]
        distance = _segment_distance(centre[:, i, n_idx], axis[:, i, n_idx], self._half[i],
                                     centre[:, j, n_idx], axis[:, j, n_idx], self._half[j])
        return distance - (self._radius[i] + self._radius[j])

    def _pair_reach(self, i: int, j: int) -> NDArray[np.float64]:
        """How far (m per rad of each joint) pair (i, j)'s capsule gap can change: the reach
        of cylinder j's axis end points from the joints between the two links' frames."""
        a, b = self._cylinders[i], self._cylinders[j]
        if a.frame_index > b.frame_index:
            a, b = b, a
        T = b.T_frame_cylinder
        ends = np.stack([T[:3, 3] + s * (b.length_m / 2) * T[:3, 2] for s in (-1.0, 1.0)])
        reach = joint_reach_m(self._chain.F_fixed, b.frame_index, ends)
        reach[: a.frame_index] = 0.0  # these joints move both links together
        return reach

    def _centres_and_axes(self, frames: NDArray[np.float64]
                          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each cylinder's centre and unit axis (3, n_cylinders, N) in the base frame
        (coordinates first: the vector maths below runs on contiguous rows)."""
        n = len(frames)
        centre = np.empty((3, len(self._cylinders), n))
        axis = np.empty_like(centre)
        for f in np.unique(self._frame):
            idx = np.nonzero(self._frame == f)[0]
            local = np.concatenate([self._T_local[idx, :, 3], self._T_local[idx, :, 2]]).T
            out = np.tensordot(frames[:, f, :3], local, axes=([2], [0]))  # (N, 3, 2m)
            centre[:, idx] = out[:, :, : len(idx)].transpose(1, 2, 0)
            axis[:, idx] = out[:, :, len(idx):].transpose(1, 2, 0)
        return centre, axis

    def _collide(self, T_a: NDArray, T_b: NDArray, a: int, b: int) -> bool:
        for obj, T in ((self._fcl[a], T_a), (self._fcl[b], T_b)):
            obj.setRotation(np.ascontiguousarray(T[:3, :3]))
            obj.setTranslation(np.ascontiguousarray(T[:3, 3]))
        return fcl.collide(self._fcl[a], self._fcl[b], fcl.CollisionRequest(),
                           fcl.CollisionResult()) > 0


def _segment_distance(c1: NDArray, u1: NDArray, h1: NDArray, c2: NDArray, u2: NDArray,
                      h2: NDArray) -> NDArray[np.float64]:
    """Distance (m) between segments ``c ± h u`` (columns (3, K); unit axes ``u``), vectorised.

    The closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9),
    parametrised by signed offsets s, t along each axis from the centres.
    """
    w = c1 - c2
    b = np.sum(u1 * u2, axis=0)
    d = np.sum(u1 * w, axis=0)
    e = np.sum(u2 * w, axis=0)
    denom = 1.0 - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > _PARALLEL_EPS, (b * e - d) / denom, 0.0)
    s = np.clip(s, -h1, h1)
    t = np.clip(b * s + e, -h2, h2)
    s = np.clip(b * t - d, -h1, h1)
    delta = w + s * u1 - t * u2
    return np.sqrt(np.sum(delta * delta, axis=0))
