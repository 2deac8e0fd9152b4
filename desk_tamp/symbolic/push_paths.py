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
from desk_tamp.scene.model import TABLE, UR5E_REACH_M, Category, Kind, Scene, SceneObject

PUSH_OVERHANG_M = 0.015
"""How far the ruler's leading side is pushed past the edge so the fingers can get under it."""
MAX_WAITS = 3
"""A push path may wait for at most this many objects to move away (the domain's slots)."""


@dataclass(frozen=True)
class PushPath:
    """One candidate push of a ruler to an edge of its ``surface`` (base frame, metres).

    ``surface`` is the table, or the book the ruler lies on; ``edge_index`` indexes the
    edges of its outline; ``foot_xy_m`` is the grasp point on that edge; ``swept_m`` is
    the footprint swept by the push; the blockers are the objects on that surface the
    swept footprint meets, by category.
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
    surface: str = TABLE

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

    A ruler lying on a paper is assessed from its current pose with that paper (and
    whatever the paper lies on) ignored: it is slid off onto the table first, in the
    direction of the push.
    """
    ignore = {ruler.id, *scene.supports_chain(ruler.id)}
    on_table = _Candidates([o for o in scene.objects if o.support == TABLE and o.id not in ignore])
    paths = []
    for k, foot, distance, lengthwise in _candidate_edges(scene, ruler):
        swept = _swept(ruler, foot)
        paths.append(PushPath(
            ruler_id=ruler.id,
            edge_index=k,
            foot_xy_m=frozen_array(foot),
            distance_m=distance,
            swept_m=swept,
            **_blockers(swept, on_table),
            holder_blocks=penetration_depth(swept, scene.holder.footprint) > 0.0,
            lengthwise=lengthwise,
        ))
    return paths


class _Candidates:
    """Objects a push may meet, with their footprints as arrays for vectorized tests."""

    def __init__(self, objects: list[SceneObject]) -> None:
        self.objects = objects
        # Every footprint as 4 vertices (a triangle repeats its first; that edge has no
        # normal and never separates).
        self.vertices = np.array([np.vstack([o.footprint, o.footprint[:1]])[:4]
                                  for o in objects]).reshape(-1, 4, 2)
        edge = np.roll(self.vertices, -1, axis=1) - self.vertices
        self.normals = np.stack([-edge[..., 1], edge[..., 0]], axis=-1)  # (N, 4, 2)
        self.real = np.hypot(edge[..., 0], edge[..., 1]) > 1e-12


def _blockers(swept: Polygon, candidates: _Candidates) -> dict[str, tuple[str, ...]]:
    """The candidates the swept footprint meets, by category (PushPath's blocker fields).

    The separating-axis test of ``penetration_depth`` (> 0: they overlap), on every
    candidate at once: separated along an edge normal of either polygon means missed.
    """
    edge = np.concatenate((swept[1:], swept[:1])) - swept
    normals = np.column_stack([-edge[:, 1], edge[:, 0]])
    own = swept @ normals.T  # (S, E)
    theirs = candidates.vertices @ normals.T  # (N, 4, E)
    apart = np.any((theirs.min(axis=1) >= own.max(axis=0))
                   | (theirs.max(axis=1) <= own.min(axis=0)), axis=1)
    mine = np.einsum("nkd,sd->nks", candidates.normals, swept)  # (N, 4, S)
    cand = np.einsum("nkd,njd->nkj", candidates.normals, candidates.vertices)  # (N, 4, 4)
    gap_axis = (mine.min(axis=2) >= cand.max(axis=2)) | (mine.max(axis=2) <= cand.min(axis=2))
    apart |= np.any(gap_axis & candidates.real, axis=1)
    hit = [candidates.objects[int(k)] for k in np.flatnonzero(~apart)]
    return {"sheet_blockers": tuple(o.id for o in hit if o.category is Category.DEFORMABLE),
            "small_blockers": tuple(o.id for o in hit if o.category is Category.SMALL),
            "rigid_blockers": tuple(o.id for o in hit if o.category is Category.RIGID)}


@dataclass(frozen=True)
class NoBookPath:
    """Why a ruler on a book has no push path to a book edge (:func:`book_push_path`):
    no edge of the kind PushDirection allows (``long_edges``) has the foot of the
    perpendicular from the ruler's centre on it. (A validated scene has the centre over
    the book, so a rectangular book always has the foot on its edges.)"""

    ruler_id: str
    book_id: str
    long_edges: bool

    @property
    def reason(self) -> str:
        """The cause in words."""
        kind = "long" if self.long_edges else "short"
        return (f"{self.ruler_id}: the foot of the perpendicular from its centre lies on "
                f"no {kind} edge of {self.book_id}")


def book_push_path(scene: Scene, ruler: SceneObject) -> PushPath | NoBookPath:
    """The push of a ruler lying on a book to the book's nearest edge PushDirection allows
    (its long edges when the ruler is within 45° of the book's yaw, else its short ones),
    and what else on the book lies in the way; :class:`NoBookPath` when no such edge has
    the foot of the perpendicular from the ruler's centre on it. ``edge_index`` indexes
    the book's footprint edges."""
    book = scene.get(ruler.support)
    diff = abs(math.degrees(wrap_angle(ruler.pose.yaw_rad - book.pose.yaw_rad))) % 180.0
    want_long = diff < 45.0 or diff > 135.0
    outline = book.footprint
    best: tuple[float, int, np.ndarray] | None = None
    for k in range(len(outline)):
        a, b = outline[k], outline[(k + 1) % len(outline)]
        e = b - a
        is_long = abs(math.sin(math.atan2(e[1], e[0]) - book.pose.yaw_rad)) < 0.5
        t = float((ruler.pose.xy - a) @ e) / float(e @ e)
        if is_long != want_long or not 0.0 <= t <= 1.0:
            continue
        foot = a + t * e
        distance = float(np.hypot(*(foot - ruler.pose.xy)))
        if best is None or distance < best[0]:
            best = (distance, k, foot)
    if best is None:
        return NoBookPath(ruler_id=ruler.id, book_id=book.id, long_edges=want_long)
    distance, k, foot = best
    swept = _swept(ruler, foot)
    others = _Candidates([o for o in scene.resting_on(book.id) if o.id != ruler.id])
    return PushPath(ruler_id=ruler.id, edge_index=k, foot_xy_m=frozen_array(foot),
                    distance_m=distance, swept_m=swept, **_blockers(swept, others),
                    holder_blocks=False, surface=book.id)


@dataclass(frozen=True)
class PathChoice:
    """A usable push path and what it needs: ``waits`` (moved away first: sheets that go
    onto the stack, and small items, at most MAX_WAITS) and ``pushed_aside`` (separated by
    a push first: rulers, books that stay, small items beyond the wait slots)."""

    path: PushPath
    waits: tuple[str, ...]
    pushed_aside: tuple[str, ...]


@dataclass(frozen=True)
class NoPathChoice:
    """Why no push path of a ruler is usable (:func:`choose_push_path`): each candidate's
    edge index and :func:`path_problem`, in edge order."""

    problems: tuple[tuple[int, str], ...]

    @property
    def reason(self) -> str:
        """Why each table edge fails, in one line."""
        return "; ".join(f"edge {k}: {problem}" for k, problem in self.problems)


def path_problem(scene: Scene, path: PushPath, movers: frozenset[str]) -> str:
    """Why ``path`` cannot be used when only ``movers`` go onto the stack ("" if it can)."""
    if not path.reachable:
        return "out of reach"
    if path.holder_blocks:
        return "behind the pen holder"
    staying = [s for s in path.sheet_blockers
               if s not in movers and scene.get(s).kind is Kind.PAPER]
    if staying:
        return f"across {staying[0]}, a paper that stays"
    moving = [s for s in path.sheet_blockers if s in movers]
    if len(moving) > MAX_WAITS:
        return f"across {len(moving)} sheets (at most {MAX_WAITS} can be waited for)"
    return ""


def choose_push_path(scene: Scene, paths: list[PushPath],
                     movers: frozenset[str]) -> PathChoice | NoPathChoice:
    """The best usable path of ``paths``; :class:`NoPathChoice` (each path's problem) if
    none is usable.

    Best: a sideways push (PushDirection's edges, which the push-grasp primitive can
    carry out) before a lengthwise one, then one that pushes no book aside, then the
    ``push_paths`` order (nearest first).

    Usable (:func:`path_problem`): the grasp point in reach, the pen holder not in the
    way, no paper that stays in the way, and at most MAX_WAITS sheets to wait for. Books
    that stay (the stack's base, a lone book) are pushed aside; so are rulers.
    """
    problems = [(p.edge_index, path_problem(scene, p, movers)) for p in paths]
    usable = [p for p, (_, problem) in zip(paths, problems, strict=True) if not problem]
    if not usable:
        return NoPathChoice(problems=tuple(sorted(problems, key=lambda item: item[0])))
    path = min(usable, key=lambda p: (p.lengthwise, not all(s in movers for s in p.sheet_blockers),
                                      usable.index(p)))
    sheets = [s for s in path.sheet_blockers if s in movers]
    blockers = [*sheets, *path.small_blockers]
    staying_books = [s for s in path.sheet_blockers if s not in movers]
    return PathChoice(path=path, waits=tuple(blockers[:MAX_WAITS]),
                      pushed_aside=(*blockers[MAX_WAITS:], *path.rigid_blockers,
                                    *staying_books))
