"""What rests on what, from footprints and measured top heights (no simulator state)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from desk_tamp.geometry import contains_point

STACK_MIN_STEP_M = 0.0008
"""An object rests on another only if its top is at least this much higher (m)."""
CONTAIN_TOL_M = 0.002
"""How far outside a supporter's footprint an object's centre may be (m)."""


@dataclass(frozen=True)
class Footprint:
    """A detection's centre (base xy, m), top height above the table (m), hull (N, 2),
    whether it may hold other objects, and the items it is seen lying over (indices into
    the same sequence: their visible parts surround it, see ``perception.layers``)."""

    centre_xy_m: tuple[float, float]
    top_m: float
    hull_xy_m: tuple[tuple[float, float], ...]
    can_support: bool
    over: tuple[int, ...] = ()


def infer_supports(items: Sequence[Footprint]) -> list[int | None]:
    """For each item, the index of the item it rests on (None: the table).

    The support is the highest supporting item whose footprint holds the centre and
    whose top lies below this item's top by at least STACK_MIN_STEP_M, or that this item
    is seen lying over (a sheet on a book: 0.5 mm, less than depth resolves).
    """
    out: list[int | None] = []
    for i, a in enumerate(items):
        best: int | None = None
        for j, b in enumerate(items):
            if j == i or not b.can_support:
                continue
            if j not in a.over and b.top_m > a.top_m - STACK_MIN_STEP_M:
                continue
            hull = np.asarray(b.hull_xy_m)
            if len(hull) < 3 or not contains_point(hull, a.centre_xy_m, tol_m=CONTAIN_TOL_M):
                continue
            if best is None or b.top_m > items[best].top_m:
                best = j
        out.append(best)
    return out


def support_top_m(items: Sequence[Footprint], supports: Sequence[int | None], i: int) -> float:
    """Top height (m above the table) of what item ``i`` rests on (0 for the table)."""
    j = supports[i]
    return 0.0 if j is None else max(0.0, items[j].top_m)
