"""Conservative advancement: certify straight joint-space segments from clearances.

A *clearance callable* ``clearance(q_rad) -> (distance_m, reach_m, reach_max_m)`` reports,
at joint vector ``q_rad`` (6,), rad, k signed distances (m, shape (k,)) and for each one
and each joint (k, 6) an upper bound (m) on how far the points whose separation it measures
lie from that joint's axis (only counting the joints that move them relative to each
other; 0 elsewhere): ``reach_m`` at ``q_rad``, ``reach_max_m`` in any configuration. Its
contract (:data:`ClearanceFn`): when every ``distance_m - error_m`` is positive, ``q_rad``
is valid, and it stays valid while no row's points move relative to each other by that
row's margin. :meth:`desk_tamp.collision.world.CollisionWorld.joint_clearances` is one
(row 0 the robot-environment distance, the others the self pairs).

The bound. Turning joint ``j`` at rate ``|u_j|`` moves a point at distance ``r_j`` from its
axis at speed ``r_j |u_j|``; ``r_j`` itself changes only through the joints after ``j``, at
most at speed ``sum_{k>j} R_k |u_k|`` (``R`` = ``reach_max_m``). So along a straight
segment ``q + s u`` (``|u| = 1``, s in rad) a row's points move relative to each other by
at most ``A s + B s^2 / 2`` with ``A = sum_j r_j |u_j|`` and
``B = sum_j |u_j| sum_{k>j} R_k |u_k|``: the whole piece up to the ``s`` where that reaches
the row's margin, minimised over rows, is valid with no sampling.

:meth:`CertifiedChecker.first_invalid_state` walks each segment that way, jumping to the
end of the certified piece; where the certificate is shorter than ``resolution_rad`` (or
there is none: a margin <= 0) it steps ``resolution_rad`` and asks ``is_valid`` instead.
So every state of the path is either certified or within ``resolution_rad`` of a state
that passed ``is_valid``: at least the guarantee of
:func:`~desk_tamp.motion.validity.first_invalid_state` at the same resolution.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.motion.validity import ValidityFn, as_path, check_resolution
from desk_tamp.robot.ur5e import N_JOINTS

ClearanceFn = Callable[
    [NDArray[np.float64]],
    tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
]
"""``clearance(q_rad) -> (distance_m (k,), reach_m (k, 6), reach_max_m (k, 6))``; see module."""


def certified_length_rad(
    margin_m: NDArray[np.float64],
    reach_m: NDArray[np.float64],
    reach_max_m: NDArray[np.float64],
    direction: NDArray[np.float64],
) -> float:
    """How far (rad) along unit joint direction ``direction`` every row's margin holds.

    ``margin_m`` (k,) must be positive; ``reach_m``/``reach_max_m`` (k, 6) as a
    :data:`ClearanceFn` returns them. Solves ``A s + B s^2 / 2 = margin`` per row (see
    the module docstring) and returns the smallest ``s`` (``inf`` when nothing moves).
    """
    speed = np.abs(np.asarray(direction, dtype=np.float64))
    a = reach_m @ speed
    # sum_{k>j} R_k |u_k| for each j: a reversed cumulative sum, shifted by one joint.
    tail = np.cumsum((reach_max_m * speed)[:, ::-1], axis=1)[:, ::-1]
    b = np.sum(speed[None, :-1] * tail[:, 1:], axis=1)
    denominator = a + np.sqrt(a * a + 2.0 * b * margin_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denominator > 0.0, 2.0 * margin_m / denominator, math.inf)
    return float(np.min(s)) if len(s) else math.inf


@dataclass(frozen=True)
class CertifiedChecker:
    """Path checks by conservative advancement (see the module docstring).

    ``clearance`` follows :data:`ClearanceFn` for the criterion of ``is_valid``;
    ``error_m`` (m) is subtracted from every distance before it is trusted (the distance
    query's worst over-estimate).
    """

    is_valid: ValidityFn
    clearance: ClearanceFn
    error_m: float

    def _certified_rad(self, q: NDArray[np.float64], direction: NDArray) -> float | None:
        """How far (rad) the segment from ``q`` along unit ``direction`` is certified; 0.0
        if only ``q`` is (checked by ``is_valid``); None when ``q`` is invalid."""
        distance_m, reach_m, reach_max_m = self.clearance(q.copy())
        margin_m = np.asarray(distance_m, dtype=np.float64) - self.error_m
        if not np.all(margin_m > 0.0):
            return 0.0 if self.is_valid(q.copy()) else None
        return certified_length_rad(
            margin_m, np.asarray(reach_m), np.asarray(reach_max_m), direction
        )

    def first_invalid_state(
        self, path_rad: ArrayLike, *, resolution_rad: float
    ) -> NDArray[np.float64] | None:
        """The first invalid state met walking ``path_rad`` (rad), or None (see module).

        Every state of the path is certified or within ``resolution_rad`` (Euclidean, rad)
        of a state that passed ``is_valid``. Returns a copy of the offending joint vector.
        """
        path = as_path(path_rad, field="path_rad")
        step = check_resolution(resolution_rad)
        if len(path) == 1:
            still = np.zeros(N_JOINTS)
            return None if self._certified_rad(path[0], still) is not None else path[0].copy()
        for a, b in itertools.pairwise(path):
            length = float(np.linalg.norm(b - a))
            direction = (b - a) / length if length > 0.0 else np.zeros(N_JOINTS)
            s = 0.0
            while True:
                q = b.copy() if s >= length else a + (s / length) * (b - a)
                certified = self._certified_rad(q, direction)
                if certified is None:
                    return q
                if s >= length or s + certified >= length:
                    break
                s = min(length, s + max(certified, step))
        return None

    def path_is_valid(self, path_rad: ArrayLike, *, resolution_rad: float) -> bool:
        """Whether :meth:`first_invalid_state` finds nothing on ``path_rad``."""
        return self.first_invalid_state(path_rad, resolution_rad=resolution_rad) is None
