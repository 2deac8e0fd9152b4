"""Joint-space validity plumbing shared by the motion planners.

A *validity callable* is ``is_valid(q_rad) -> bool``: True when the arm at joint vector
``q_rad`` (shape (6,), rad) is collision-free (and whatever else the caller demands). The
FCL collision world plugs in here; the planners never look inside it.

A *path* is a ``(N, 6)`` array of joint-space waypoints (rad), executed as straight
joint-space segments between consecutive waypoints. Checking a path "at resolution r"
means checking states spaced at most ``r`` rad apart in the Euclidean joint-space norm
along every segment (the same metric OMPL's motion validator uses), so no joint moves
more than ``r`` between two checked states.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.robot.ur5e import N_JOINTS

ValidityFn = Callable[[NDArray[np.float64]], bool]
"""``is_valid(q_rad) -> bool``: True when joint vector ``q_rad`` (6,), rad, is valid."""


def as_path(waypoints_rad: ArrayLike, *, field: str = "waypoints_rad") -> NDArray[np.float64]:
    """Validate ``waypoints_rad`` as a finite (N >= 1, 6) joint path (rad); return a copy."""
    try:
        path = np.array(waypoints_rad, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected an (N, {N_JOINTS}) array of joint angles") from exc
    if path.ndim != 2 or path.shape[1] != N_JOINTS or path.shape[0] < 1:
        raise InputError(field, f"expected shape (N >= 1, {N_JOINTS}), got {path.shape}")
    if not np.all(np.isfinite(path)):
        raise InputError(field, "joint angles must be finite")
    return path


def check_resolution(resolution_rad: float, *, field: str = "resolution_rad") -> float:
    """Validate a positive, finite checking resolution (rad) and return it as a float."""
    value = float(resolution_rad)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(field, f"must be a positive number of radians, got {resolution_rad!r}")
    return value


def densify_path(path_rad: ArrayLike, *, max_step_rad: float) -> NDArray[np.float64]:
    """Insert states along every segment so consecutive states are <= ``max_step_rad`` apart.

    Distances are Euclidean in joint space (rad). The original waypoints are kept, in
    order; the result is a new ``(M, 6)`` array with ``M >= N``.
    """
    path = as_path(path_rad, field="path_rad")
    step = check_resolution(max_step_rad, field="max_step_rad")
    pieces = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        fractions = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
        pieces.append(a + fractions * (b - a))
    return np.concatenate(pieces, axis=0)


def _bisection_order(n: int) -> list[int]:
    """Indices 0..n-1 in coarse-to-fine (breadth-first bisection) order."""
    if n <= 0:
        return []
    order = [0, n - 1] if n > 1 else [0]
    seen = set(order)
    intervals = [(0, n - 1)]
    while intervals:
        nxt = []
        for lo, hi in intervals:
            if hi - lo < 2:
                continue
            mid = (lo + hi) // 2
            if mid not in seen:
                seen.add(mid)
                order.append(mid)
            nxt.extend(((lo, mid), (mid, hi)))
        intervals = nxt
    return order


def first_invalid_state(
    path_rad: ArrayLike, *, is_valid: ValidityFn, resolution_rad: float
) -> NDArray[np.float64] | None:
    """The first invalid state found on ``path_rad`` checked at ``resolution_rad``, or None.

    Each segment is checked at the fixed states of :func:`densify_path`, coarse to fine
    (bisection order), which finds an obstacle in the middle of a long segment after few
    checks. Returns a copy of the offending joint vector (rad), or None when every
    checked state is valid.
    """
    dense = densify_path(path_rad, max_step_rad=resolution_rad)
    for index in _bisection_order(len(dense)):
        q = dense[index].copy()
        if not is_valid(q):
            return q
    return None


def path_is_valid(path_rad: ArrayLike, *, is_valid: ValidityFn, resolution_rad: float) -> bool:
    """Whether every state of ``path_rad`` checked at ``resolution_rad`` (rad) is valid."""
    return (
        first_invalid_state(path_rad, is_valid=is_valid, resolution_rad=resolution_rad) is None
    )


def frozen(values: ArrayLike, *, shape_tail: tuple[int, ...] = ()) -> NDArray[np.float64]:
    """Copy ``values`` into a new read-only float64 array (``shape_tail`` fixes trailing dims)."""
    array = np.array(values, dtype=np.float64)
    if shape_tail and array.size == 0:
        array = array.reshape((0, *shape_tail))
    array.setflags(write=False)
    return array
