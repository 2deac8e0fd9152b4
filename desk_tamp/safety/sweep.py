"""Conservative sweeps over many servo targets: look closely only where a bound says near.

A geometric gap g (a capsule gap between two links, a point's clearance to the
workspace box; negative is a violation) changes between two configurations by at most
``Σ_j reach_j · |Δq_j|`` (m): turning joint j by Δq moves a point at distance r from its
axis by the chord ``2 r sin(Δq/2) <= r |Δq|``, and ``reach_j`` bounds r over every
configuration (:func:`joint_reach_m`). :func:`refine_windows` therefore evaluates g only
at the anchor (middle target) of a window of targets, clears the window when
``g(anchor) - Σ_j reach_j · max_window |q_j - q_j(anchor)|`` is positive (by more than
:data:`BOUND_MARGIN_M`), and splits the rest into smaller windows, down to single targets
where the exact gap decides. Nothing it clears can be a violation, and every target it
keeps was tested exactly, so it returns the same violations as testing every target.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import InputError
from desk_tamp.robot.ur5e import N_JOINTS

WINDOW_SIZES = (256, 32, 4, 1)
"""Window lengths (servo targets) of the successive refinements; the last must be 1."""
BOUND_MARGIN_M = 1e-9
"""A window is cleared only when its lower bound exceeds this (m): float rounding only."""

GapAt = Callable[[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], NDArray[np.intp],
                  NDArray[np.intp]], NDArray[np.float64]]
"""``gap_at(anchor, lo, hi, window, item)``: the gap (m) of each ``item`` (K,) at the anchor
target of window ``window`` (K,), an index into the windows' ``anchor``, ``lo``, ``hi``
(U,); it must hold as a bound for every target of ``[lo, hi)`` (e.g. take the highest
floor in the window), and be exact when the window is one target."""


def joint_reach_m(F_fixed: NDArray[np.float64], frame_index: int,
                  points_local_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per joint (6,), an upper bound (m) on the distance from that joint's axis of any of
    ``points_local_m`` (n, 3), fixed in chain frame ``frame_index`` (0 base … 7 tool0), over
    every configuration; 0 for the joints that do not move the frame.

    Chain frame f (1-6) is ``frame f-1 · F[f-2] · Rz(q[f-1])`` (frame 1 is ``Rz(q[0])``) and
    tool0 is ``frame 6 · F[5]``; joint j turns about z of frame j + 1. Each point is carried
    into frame j + 1 as a ball (centre, radius): a fixed transform moves the ball, an
    unknown turn ``Rz`` about z sweeps it into the ball centred on the z axis with radius
    ``radius + |centre_xy|``; the bound is ``|centre_xy| + radius`` in frame j + 1.
    """
    reach = np.zeros(N_JOINTS)
    for j in range(min(frame_index, N_JOINTS)):
        worst = 0.0
        for p in np.asarray(points_local_m, dtype=np.float64):
            centre, radius = p.copy(), 0.0
            if frame_index == N_JOINTS + 1:
                centre = F_fixed[N_JOINTS - 1, :3, :3] @ centre + F_fixed[N_JOINTS - 1, :3, 3]
            for k in range(min(frame_index, N_JOINTS) - 1, j, -1):
                radius += float(np.hypot(centre[0], centre[1]))
                centre = np.array([0.0, 0.0, centre[2]])
                centre = F_fixed[k - 1, :3, :3] @ centre + F_fixed[k - 1, :3, 3]
            worst = max(worst, float(np.hypot(centre[0], centre[1])) + radius)
        reach[j] = worst
    return reach


def refine_windows(q_rad: NDArray[np.float64], reach_m: NDArray[np.float64], gap_at: GapAt,
                   *, window_sizes: tuple[int, ...] = WINDOW_SIZES
                   ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The (target, item) pairs whose exact gap is negative, sorted by target then item.

    ``q_rad`` (N, 6) the targets (rad), ``reach_m`` (items, 6) each item's
    :func:`joint_reach_m`-style bound (m per rad of each joint), ``gap_at`` the gap (see
    :data:`GapAt`). Windows of ``window_sizes[0]`` targets are cleared or split (module).
    """
    if window_sizes[-1] != 1 or any(a % b for a, b in itertools.pairwise(window_sizes)):
        raise InputError("window_sizes", f"{window_sizes}; each must divide the one before, "
                                         "down to 1")
    q = np.asarray(q_rad, dtype=np.float64)
    n, items = len(q), len(reach_m)
    lo = np.repeat(np.arange(0, n, window_sizes[0]), items)  # kept sorted by (lo, item)
    item = np.tile(np.arange(items), len(lo) // max(items, 1))
    previous = window_sizes[0]
    for size in window_sizes:
        if size != previous:  # split every kept window into its children
            children = np.arange(0, previous, size)
            lo = (lo[:, None] + children[None, :]).ravel()
            item = np.repeat(item, len(children))
            inside = lo < n
            order = np.lexsort((item[inside], lo[inside]))
            lo, item = lo[inside][order], item[inside][order]
            previous = size
        if len(lo) == 0:
            break
        starts = np.flatnonzero(np.concatenate([[True], lo[1:] != lo[:-1]]))
        window = np.cumsum(np.concatenate([[0], (lo[1:] != lo[:-1]).astype(np.intp)]))
        w_lo = lo[starts]
        w_hi = np.minimum(w_lo + size, n)
        anchor = w_lo + (w_hi - 1 - w_lo) // 2
        gap = gap_at(anchor, w_lo, w_hi, window, item)
        if size == 1:
            keep = gap < 0.0
        else:
            rows = np.minimum(w_lo[:, None] + np.arange(size)[None, :], n - 1)
            excursion = np.abs(q[rows] - q[anchor][:, None, :]).max(axis=1)  # (U, 6) rad
            bound = (excursion @ reach_m.T).ravel()[window * items + item]
            keep = gap - bound <= BOUND_MARGIN_M
        lo, item = lo[keep], item[keep]
    return lo, item
