"""Where a ruler on the table can be pushed to a table edge, and what lies in the way.

Follows the paper's Algorithm 1 on the table: PushDirection keeps the table edges
within 45° of the ruler's long side (the ruler is pushed sideways), the grasp point
is the foot of the perpendicular from the ruler's centre to such an edge, and the
nearest usable edge wins. The swept footprint from the ruler's pose to the overhang
pose tells which objects block the push.

Beyond the paper: when no such edge is usable (a desk larger than the arm's reach puts
the nearest parallel edge out of reach), the remaining edges are tried too, the ruler
then pushed end first (``lengthwise``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from desk_tamp.geometry import (
    Polygon,
    convex_hull,
    foot_on_segment,
    frozen_array,
    penetration_depth,
    wrap_angle,
)
from desk_tamp.scene.model import TABLE, UR5E_REACH_M, Category, Scene, SceneObject

PUSH_OVERHANG_M = 0.015
"""How far the ruler's leading side is pushed past the edge so the fingers can get under it."""
MAX_WAITS = 3
"""A push path may wait for at most this many objects to move away (the domain's slots)."""


@dataclass(frozen=True)
class PushPath:
    """One candidate push of a ruler to a table edge (base frame, metres).

    ``edge_index`` indexes the table outline's edges; ``foot_xy_m`` is the grasp
    point on that edge; ``swept_m`` is the footprint swept by the push; the blockers
    are the objects on the table the swept footprint meets, by category.
    """

    ruler_id: str
    edge_index: int
    foot_xy_m: np.ndarray
    distance_m: float
    swept_m: Polygon
    sheet_blockers: tuple[str, ...]
    small_blockers: tuple[str, ...]
    rigid_blockers: tuple[str, ...]
    holder_blocks: bool
    lengthwise: bool = False

    @property
    def reachable(self) -> bool:
        """The grasp point lies within the UR5e's reach."""
        return float(np.hypot(*self.foot_xy_m)) <= UR5E_REACH_M


def _candidate_edges(
    scene: Scene, ruler: SceneObject
) -> list[tuple[int, np.ndarray, float, bool]]:
    """Edges as (index, foot point, distance, lengthwise): PushDirection's first, nearest first."""
    outline = scene.table.outline_m
    found = []
    for k, yaw in enumerate(scene.table.edge_yaws_rad):
        # PushDirection: the yaw difference wrapped to [0, 180) degrees; keep edges within 45°.
        diff = abs(math.degrees(wrap_angle(ruler.pose.yaw_rad - yaw))) % 180.0
        lengthwise = not (diff < 45.0 or diff > 135.0)
        a, b = outline[k], outline[(k + 1) % len(outline)]
        foot = foot_on_segment(ruler.pose.xy, a, b)
        found.append((k, foot, float(np.hypot(*(foot - ruler.pose.xy))), lengthwise))
    return sorted(found, key=lambda item: (item[3], item[2]))


def _swept(ruler: SceneObject, foot: np.ndarray) -> Polygon:
    direction = foot - ruler.pose.xy
    length = float(np.hypot(*direction))
    if length < 1e-9:
        return ruler.footprint
    unit = direction / length
    lead = float(np.max((ruler.footprint - ruler.pose.xy) @ unit))
    travel = max(0.0, length - lead + PUSH_OVERHANG_M)
    end = ruler.footprint + travel * unit
    return convex_hull(np.vstack([ruler.footprint, end]))


def push_paths(scene: Scene, ruler: SceneObject) -> list[PushPath]:
    """Candidate pushes of ``ruler`` to the table edges: PushDirection's, then the rest.

    A ruler lying on a paper is assessed from its current pose with that paper
    ignored: it is slid off the paper first, in the direction of the push.
    """
    ignore = {ruler.id}
    if ruler.support != TABLE:
        ignore.add(ruler.support)
    on_table = [o for o in scene.objects if o.support == TABLE and o.id not in ignore]
    paths = []
    for k, foot, distance, lengthwise in _candidate_edges(scene, ruler):
        swept = _swept(ruler, foot)
        blockers = [o for o in on_table if penetration_depth(swept, o.footprint) > 0.0]
        paths.append(PushPath(
            ruler_id=ruler.id,
            edge_index=k,
            foot_xy_m=frozen_array(foot),
            distance_m=distance,
            swept_m=swept,
            sheet_blockers=tuple(o.id for o in blockers if o.category is Category.DEFORMABLE),
            small_blockers=tuple(o.id for o in blockers if o.category is Category.SMALL),
            rigid_blockers=tuple(o.id for o in blockers if o.category is Category.RIGID),
            holder_blocks=penetration_depth(swept, scene.holder.footprint) > 0.0,
            lengthwise=lengthwise,
        ))
    return paths


def choose_push_path(scene: Scene, ruler: SceneObject, movers: frozenset[str]) -> PushPath | None:
    """The first usable push path in ``push_paths`` order, or None.

    Usable: the grasp point is in reach, the pen holder is not in the way, and every
    paper or book in the way (at most MAX_WAITS) is one the plan will stack away
    (``movers``). Small items in the way go to the holder first, or are pushed apart
    beyond the wait slots; other rulers in the way are pushed apart (see grounding).
    """
    for path in push_paths(scene, ruler):
        if not path.reachable or path.holder_blocks:
            continue
        if len(path.sheet_blockers) > MAX_WAITS:
            continue
        if all(s in movers for s in path.sheet_blockers):
            return path
    return None
