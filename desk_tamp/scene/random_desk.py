"""Seeded random desks: a realistic mix of 1 to 80 objects, placed by rejection sampling.

Roughly 60 % small items (pens, erasers, lead cases), 15 % rulers and triangles and
25 % papers and books, with at most 8 sheets (covering at most 40 % of the table) and
12 rulers so that big desks still fit. Sheets are laid on the table first, then the
rulers and small items (biggest first), each on the table or wholly on a sheet. Every
ruler on the table or on a paper keeps a sideways push path to a table edge (Algorithm
1) that is in reach, misses the pen holder and waits for at most two sheets.

On desks of up to 20 objects about one object in seven is placed on purpose within
0.04 m of a neighbour (the planner pushes them apart) and the others keep 0.045 m
where they can, so about a quarter of the objects have a near neighbour. Busier desks
get a wider table, but the UR5e's reach bounds the usable area, so their clutter grows
with N (about half the objects at 30, nearly all at 80). Nothing ever interpenetrates.

Poses are in the UR5e base frame (metres, radians, z up); the result goes through
:func:`desk_tamp.scene.io.scene_from_dict`, so it passes every check a scene file does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from desk_tamp.errors import SceneError
from desk_tamp.geometry import (
    Polygon,
    Pose2D,
    as_ccw,
    contains_point,
    convex_hull,
    foot_on_segment,
    is_convex,
    rectangle,
    regular_polygon,
    right_triangle,
    signed_area,
    wrap_angle,
)
from desk_tamp.scene.io import FORMAT, VERSION, scene_from_dict
from desk_tamp.scene.model import (
    BASE_KEEPOUT_M,
    TABLE,
    UR5E_REACH_M,
    Kind,
    Scene,
    paper_thickness_m,
)

MAX_OBJECTS = 80
"""The most objects a random desk holds."""
MAX_SHEETS = 8
"""At most this many papers and books."""
MAX_RULERS = 12
"""At most this many rulers and triangles."""
STANDARD_OUTLINE_M = ((0.20, -0.45), (0.80, -0.45), (0.80, 0.45), (0.20, 0.45))
"""The built-in scenes' desk top, 0.6 × 0.9 m (base frame, m)."""
WIDE_OUTLINE_M = ((0.20, -0.55), (0.80, -0.55), (0.80, 0.55), (0.20, 0.55))
"""A 1.1 m wide desk top, used above WIDE_TABLE_FROM objects (base frame, m)."""
LARGE_OUTLINE_M = ((0.20, -0.65), (0.80, -0.65), (0.80, 0.65), (0.20, 0.65))
"""A 1.3 m wide desk top, used above CROWDED_FROM objects; its far corners are out of reach."""
WIDE_TABLE_FROM = 15
CROWDED_FROM = 30
"""Above this many objects: the large table, and no 30 cm rulers or big triangles."""
HOLDER_RADIUS_M = 0.045
HOLDER_HEIGHT_M = 0.10
NEAR_M = 0.04
"""Objects closer than this count as near (the planner's interference distance)."""
TOUCH_GAP_M = 0.004
"""The smallest gap between two objects on the same support (m)."""
APART_GAP_M = 0.045
"""The gap kept, where there is room, between objects not placed near on purpose (m)."""
NEAR_PROBABILITY = 0.14
"""Chance that an object is aimed at a gap below NEAR_M from a random neighbour (up to
COMPACT_FROM objects; busier desks are cluttered enough by crowding)."""
ON_SHEET_PROBABILITY = 0.3
"""Chance that a small item or ruler tries the sheets before the table (up to 2.5× at 80)."""
SHEET_AREA_SHARE = 0.4
"""Sheets cover at most this share of the table; further ones become small items."""
COMPACT_FROM = 20
"""Above this many objects, sheets and rulers are laid close to the edges and each other."""
TABLE_TRIES = 400
SHEET_TRIES = 150
"""Rejection-sampling attempts per object on the table and on one sheet."""
BATCH = 25
"""Candidate poses drawn and pre-screened at once."""
MAX_SHEETS_IN_PATH = 2
"""A ruler's push path to the table edge may wait for at most this many sheets."""
RESTARTS = 8
"""Fresh layouts tried (continuing the same random stream) before giving up."""
_REACH_XY_M = UR5E_REACH_M - 0.03
_KEEPOUT_XY_M = BASE_KEEPOUT_M + 0.01
_SHEETS = (Kind.PAPER, Kind.BOOK)
_RIGID = (Kind.RULER, Kind.TRIANGLE_RULER)


@dataclass(frozen=True)
class _Item:
    """An object to place: kind, size (m) and extra scene-file fields."""

    kind: Kind
    length_m: float
    width_m: float
    height_m: float
    extra: tuple[tuple[str, float], ...] = ()

    def local(self) -> Polygon:
        """Footprint in the object's own frame (m)."""
        if self.kind is Kind.TRIANGLE_RULER:
            return right_triangle(self.length_m, self.width_m)
        return rectangle(self.length_m, self.width_m)

    @property
    def radius_m(self) -> float:
        """Radius of a circle about the pose that holds the footprint (m)."""
        return 0.5 * math.hypot(self.length_m, self.width_m)

    @property
    def area_m2(self) -> float:
        """Bounding-box area (m²)."""
        return self.length_m * self.width_m


@dataclass(frozen=True, eq=False)
class _Shape:
    """A convex CCW polygon with its edge vectors and unit inward normals (m)."""

    points: Polygon
    edges: np.ndarray
    normals: np.ndarray

    @classmethod
    def of(cls, polygon: Polygon) -> _Shape:
        """Precompute the edges and normals of ``polygon``."""
        d = np.roll(polygon, -1, axis=0) - polygon
        normals = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
        return cls(polygon, d, normals)

    def depth(self, points: np.ndarray) -> np.ndarray:
        """How deep the shallowest of each set of points lies inside (m); (..., V, 2) -> (...)."""
        rel = points[..., :, None, :] - self.points
        return np.einsum("ek,...vek->...ve", self.normals, rel).min(axis=(-2, -1))


def _gap(a: _Shape, b: _Shape) -> float:
    """Gap between two convex polygons (m); 0 when they touch or overlap."""
    normals = np.vstack([a.normals, b.normals])
    pa, pb = a.points @ normals.T, b.points @ normals.T
    if not np.any((pa.max(axis=0) < pb.min(axis=0)) | (pb.max(axis=0) < pa.min(axis=0))):
        return 0.0
    best = math.inf
    for points, poly in ((a.points, b), (b.points, a)):
        rel = points[:, None, :] - poly.points[None, :, :]
        seg = poly.edges
        t = np.clip(np.einsum("vek,ek->ve", rel, seg) / np.einsum("ek,ek->e", seg, seg), 0, 1)
        off = rel - t[..., None] * seg
        best = min(best, float(np.sqrt((off * off).sum(axis=-1)).min()))
    return best


@dataclass(frozen=True)
class _Placed:
    """A placed object: id, item, pose, footprint and support id."""

    id: str
    item: _Item
    pose: Pose2D
    shape: _Shape
    support: str


def _r4(value: float) -> float:
    return round(float(value), 4)


def _sample_item(kind: Kind, rng: np.random.Generator, *, crowded: bool) -> _Item:
    """Realistic dimensions for one object of ``kind`` (m), rounded to 0.1 mm.

    A crowded desk gets no 30 cm rulers and only small triangles.
    """
    u = rng.uniform
    if kind is Kind.PEN:
        d = _r4(u(0.009, 0.011))
        return _Item(kind, _r4(u(0.13, 0.15)), d, d)
    if kind is Kind.ERASER:
        return _Item(kind, _r4(u(0.045, 0.065)), _r4(u(0.02, 0.025)), _r4(u(0.01, 0.012)))
    if kind is Kind.LEAD_CASE:
        return _Item(kind, _r4(u(0.07, 0.09)), _r4(u(0.012, 0.02)), _r4(u(0.006, 0.009)))
    if kind is Kind.RULER:
        length = float(rng.choice([0.15, 0.15, 0.20] if crowded else [0.15, 0.15, 0.20, 0.30]))
        return _Item(kind, length, _r4(u(0.025, 0.035)), 0.002)
    if kind is Kind.TRIANGLE_RULER:
        angle = float(rng.choice([30.0, 45.0]))
        length = _r4(u(0.15, 0.17 if crowded else 0.20))
        return _Item(kind, length, length * math.tan(math.radians(angle)), 0.002,
                     (("angle_deg", angle),))
    if kind is Kind.PAPER:
        length, width = ((0.297, 0.210), (0.210, 0.148))[int(rng.integers(2))]
        gsm = float(rng.choice([60, 70, 80, 80, 90, 100, 120]))
        return _Item(kind, length, width, paper_thickness_m(gsm), (("gsm", gsm),))
    length, width = ((0.21, 0.148), (0.24, 0.17), (0.26, 0.185))[int(rng.integers(3))]
    thickness = float(rng.choice([0.0025, 0.0065, 0.009, 0.012, 0.015, 0.024]))
    return _Item(kind, length, width, thickness)


def _kinds(n: int, rng: np.random.Generator) -> list[Kind]:
    """The kinds on a desk of ``n`` objects: sheets, rulers, then small items."""
    n_sheets = min(MAX_SHEETS, int(0.25 * n + 0.5))
    n_rulers = min(MAX_RULERS, int(0.15 * n + 0.5))
    sheets = [Kind.PAPER if rng.random() < 0.5 else Kind.BOOK for _ in range(n_sheets)]
    rulers = [Kind.RULER if rng.random() < 0.6 else Kind.TRIANGLE_RULER for _ in range(n_rulers)]
    small_kinds = (Kind.PEN, Kind.PEN, Kind.ERASER, Kind.LEAD_CASE)
    small = [small_kinds[int(rng.integers(4))] for _ in range(n - n_sheets - n_rulers)]
    return sheets + rulers + small


class _Desk:
    """The table, the holder and what has been placed so far (mutable while sampling)."""

    def __init__(self, outline: Polygon, holder_xy: tuple[float, float], *,
                 p_near: float) -> None:
        self.outline = outline
        self.p_near = p_near
        self.table = _Shape.of(outline)
        self.lo, self.hi = outline.min(axis=0), outline.max(axis=0)
        self.area_m2 = abs(signed_area(outline))
        self.holder_xy = np.array(holder_xy)
        self.holder = _Shape.of(regular_polygon(HOLDER_RADIUS_M, holder_xy))
        self.placed: list[_Placed] = []
        self.by_support: dict[str, list[_Placed]] = {}
        self._centres: dict[str, np.ndarray] = {}
        self._radii: dict[str, np.ndarray] = {}
        self._full: dict[str, float] = {}  # support -> radius of the smallest item refused

    def get(self, oid: str) -> _Placed:
        return next(p for p in self.placed if p.id == oid)

    def add(self, placed: _Placed) -> None:
        key = placed.support
        self.placed.append(placed)
        self.by_support.setdefault(key, []).append(placed)
        self._centres[key] = np.vstack([self._centres.get(key, np.empty((0, 2))),
                                        placed.pose.xy])
        self._radii[key] = np.append(self._radii.get(key, np.empty(0)), placed.item.radius_m)

    def try_place(self, oid: str, item: _Item, *, support: str, tries: int,
                  rng: np.random.Generator, compact: int = 1) -> bool:
        """Rejection-sample a pose for ``item`` on ``support``; False if none fits.

        With probability ``self.p_near`` the first quarter of the tries aims near a
        random neighbour; the first half keeps APART_GAP_M from everything else and
        the rest only TOUCH_GAP_M. With ``compact`` > 1 the first that many fitting
        poses are compared and the one closest to the edge or a neighbour wins, which
        keeps big desks from fragmenting.
        """
        if item.radius_m >= self._full.get(support, math.inf):
            return False  # an item this big already found no room here
        others = self.by_support.get(support, [])
        near_to = int(rng.integers(len(others))) if (
            others and rng.random() < self.p_near) else None
        outer = self.table if support == TABLE else self.get(support).shape
        margin = 0.0 if support == TABLE else 0.003
        local = item.local()
        found: list[tuple[float, Pose2D, _Shape]] = []
        batches = max(1, math.ceil(tries / BATCH))
        for b in range(batches):
            near = near_to if b < batches // 4 else None
            gap_m = APART_GAP_M if b < batches // 2 else TOUCH_GAP_M
            poses = self._sample_poses(item, support=support,
                                       near=None if near is None else others[near], rng=rng)
            c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
            rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (k, 2, 2)
            corners = np.einsum("kij,vj->kvi", rot, local) + poses[:, None, :2]
            r = np.hypot(poses[:, 0], poses[:, 1])
            ok = (r >= _KEEPOUT_XY_M) & (r <= _REACH_XY_M) & (outer.depth(corners) >= margin)
            if support == TABLE:
                to_holder = np.hypot(*(poses[:, :2] - self.holder_xy).T)
                ok &= to_holder - HOLDER_RADIUS_M - item.radius_m >= 0.01
            if others:
                delta = poses[:, None, :2] - self._centres[support]  # (k, m, 2)
                bounds = (np.hypot(delta[..., 0], delta[..., 1]) - self._radii[support]
                          - item.radius_m)
            for k in np.flatnonzero(ok):
                shape = _Shape.of(corners[k])
                if others and not self._gaps_ok(shape, bounds[k], others, gap_m=gap_m, near=near):
                    continue
                pose = Pose2D(*(float(v) for v in poses[k]))
                if item.kind in _RIGID and not self._push_corridor(shape, pose, support):
                    continue
                score = self._clearance(shape, outer, others) if compact > 1 else 0.0
                found.append((score, pose, shape))
                if len(found) >= compact:
                    break
            if len(found) >= compact:
                break
        if not found:
            self._full[support] = min(self._full.get(support, math.inf), item.radius_m)
            return False
        _, pose, shape = min(found, key=lambda f: f[0])
        self.add(_Placed(oid, item, pose, shape, support))
        return True

    def _push_corridor(self, shape: _Shape, pose: Pose2D, support: str) -> bool:
        """Whether a ruler here keeps a sideways push path to a table edge (Algorithm 1).

        Some table edge within 45° of its long side must have the foot of the
        perpendicular in reach, and the swept footprint must miss the pen holder and
        cross at most MAX_SHEETS_IN_PATH sheets, none of the biggest (which stays put
        as the stack's base). A ruler on a book is pushed against the book instead;
        one on a paper slides off it first, so that paper does not count.
        """
        if support != TABLE and self.get(support).item.kind is Kind.BOOK:
            return True
        sheets = [p for p in self.by_support.get(TABLE, ())
                  if p.item.kind in _SHEETS and p.id != support]
        biggest = max((p.item.area_m2 for p in sheets), default=0.0)
        outline = self.outline
        for k in range(len(outline)):
            a, b = outline[k], outline[(k + 1) % len(outline)]
            diff = abs(math.degrees(wrap_angle(pose.yaw_rad - math.atan2(*(b - a)[::-1]))))
            if 45.0 <= diff % 180.0 <= 135.0:
                continue
            foot = foot_on_segment(pose.xy, a, b)
            if float(np.hypot(*foot)) > UR5E_REACH_M:
                continue
            swept = _Shape.of(convex_hull(np.vstack([shape.points,
                                                     shape.points + (foot - pose.xy)])))
            if _gap(swept, self.holder) <= 0.0:
                continue
            crossed = [p for p in sheets if _gap(swept, p.shape) <= 0.0]
            if len(crossed) <= MAX_SHEETS_IN_PATH and all(
                    p.item.area_m2 < biggest for p in crossed):
                return True
        return False

    @staticmethod
    def _gaps_ok(shape: _Shape, bounds: np.ndarray, others: list[_Placed], *, gap_m: float,
                 near: int | None) -> bool:
        """Clear of ``others`` by ``gap_m``; ``near``-th one at TOUCH_GAP_M up to NEAR_M.

        ``bounds`` are lower bounds of the gaps from bounding circles.
        """
        if near is not None and bounds[near] >= NEAR_M:
            return False
        for k in np.flatnonzero(bounds < max(gap_m, NEAR_M)):
            gap = _gap(shape, others[k].shape)
            if k == near:
                if not TOUCH_GAP_M <= gap < NEAR_M:
                    return False
            elif gap < gap_m:
                return False
        return True

    @staticmethod
    def _clearance(shape: _Shape, outer: _Shape, others: list[_Placed]) -> float:
        """Distance from a footprint to its support's edge or nearest neighbour (m)."""
        gaps = [_gap(shape, o.shape) for o in others]
        return min([float(outer.depth(shape.points)), *gaps])

    def _sample_poses(self, item: _Item, *, support: str, near: _Placed | None,
                      rng: np.random.Generator) -> np.ndarray:
        """BATCH candidate poses (x_m, y_m, yaw_rad), rounded to 0.1 mm and 0.1 mrad.

        Uniform on the support, or in a disc around ``near``.
        """
        k = BATCH
        if item.kind is Kind.TRIANGLE_RULER:
            yaw = rng.uniform(-math.pi, math.pi, k)
        elif item.kind in _SHEETS:
            yaw = rng.uniform(-0.7, 0.7, k) + (math.pi / 2) * (rng.random(k) < 0.3)
        else:
            yaw = rng.uniform(-math.pi / 2, math.pi / 2, k)
        if near is not None:
            reach = near.item.radius_m + item.radius_m + NEAR_M
            angle = rng.uniform(-math.pi, math.pi, k)
            dist = reach * np.sqrt(rng.random(k))
            xy = near.pose.xy + dist[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
        elif support == TABLE:
            # Keep each rotated bounding box on the table's bounding box.
            c, s = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
            half = 0.5 * np.column_stack([c * item.length_m + s * item.width_m,
                                          s * item.length_m + c * item.width_m])
            lo, hi = self.lo + half, self.hi - half
            xy = lo + rng.random((k, 2)) * np.maximum(hi - lo, 0.0)
        else:
            below = self.get(support)
            local = rng.uniform(-0.5, 0.5, (k, 2)) * [below.item.length_m, below.item.width_m]
            xy = below.pose.to_world(local)
        return np.round(np.column_stack([xy, yaw]), 4)


def _holder_xy(outline: Polygon) -> tuple[float, float]:
    """A pen-holder spot near the robot at the left of the desk, else elsewhere (m)."""
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    for x in (lo[0] + 0.10, lo[0] + 0.15, lo[0] + 0.25):
        for y in (hi[1] - 0.09, lo[1] + 0.09, hi[1] - 0.15, lo[1] + 0.15):
            inside = contains_point(outline, (x, y), tol_m=-(HOLDER_RADIUS_M + 0.005))
            if inside and _KEEPOUT_XY_M + HOLDER_RADIUS_M <= math.hypot(x, y) <= _REACH_XY_M:
                return _r4(x), _r4(y)
    raise SceneError("table_outline_m", "no room for the pen holder within the UR5e's reach; "
                                        "valid: a convex table top of at least 0.3 × 0.3 m "
                                        "within 0.85 m of the robot base")


def _outline(table_outline_m: Sequence[Sequence[float]] | None, n: int) -> Polygon:
    """The table outline (CCW, base frame, m): given, or by desk size."""
    if table_outline_m is None:
        if n > CROWDED_FROM:
            return as_ccw(LARGE_OUTLINE_M)
        return as_ccw(WIDE_OUTLINE_M if n > WIDE_TABLE_FROM else STANDARD_OUTLINE_M)
    try:
        outline = as_ccw(np.asarray(table_outline_m, dtype=np.float64))
        valid = outline.ndim == 2 and outline.shape[1] == 2 and is_convex(outline) \
            and bool(np.all(np.isfinite(outline)))
    except (TypeError, ValueError, IndexError):
        valid = False
    if not valid:
        raise SceneError("table_outline_m", "must be a convex polygon with non-zero area, "
                                            "given as [[x_m, y_m], ...] in the base frame")
    return outline


def random_desk(n_objects: int, *, seed: int,
                table_outline_m: Sequence[Sequence[float]] | None = None) -> Scene:
    """A random but realistic desk of exactly ``n_objects`` objects (1 to 80).

    Deterministic for a given ``seed`` (``numpy.random.default_rng(seed)``). The table
    is the built-in 0.6 × 0.9 m top, 1.1 m wide above WIDE_TABLE_FROM objects and
    1.3 m wide above CROWDED_FROM; ``table_outline_m`` gives another convex outline
    in the base frame (m). A sheet that finds no room becomes a small item. Raises
    SceneError for a bad argument, or when the objects cannot all be placed in
    RESTARTS fresh layouts.
    """
    if isinstance(n_objects, bool) or not isinstance(n_objects, int | np.integer) \
            or not 1 <= n_objects <= MAX_OBJECTS:
        raise SceneError("n_objects", f"{n_objects!r} is not valid; valid: 1 to {MAX_OBJECTS}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SceneError("seed", f"{seed!r} is not valid; valid: a non-negative integer")
    n = int(n_objects)
    rng = np.random.default_rng(int(seed))
    outline = _outline(table_outline_m, n)
    holder_xy = _holder_xy(outline)
    # Busy desks are cluttered enough without aiming objects at each other.
    p_near = NEAR_PROBABILITY if n <= COMPACT_FROM else 0.0
    for _ in range(RESTARTS):
        desk = _layout(n, _Desk(outline, holder_xy, p_near=p_near), rng)
        if desk is not None:
            return scene_from_dict(_scene_dict(desk, n=n, seed=int(seed)),
                                   source=f"random desk (n={n}, seed={seed})")
    raise SceneError("n_objects", f"{n} objects do not fit on this table ({RESTARTS} layouts "
                                  "tried); valid: fewer objects or a larger table_outline_m")


def _layout(n: int, desk: _Desk, rng: np.random.Generator) -> _Desk | None:
    """Place ``n`` objects on an empty desk; None when one finds no room."""
    counts: dict[str, int] = {}
    compact = 1 if n <= COMPACT_FROM else 1 + (n - COMPACT_FROM) // 2

    def next_id(kind: Kind) -> str:
        stem = "triangle" if kind is Kind.TRIANGLE_RULER else kind.value
        counts[stem] = counts.get(stem, 0) + 1
        return f"{stem}{counts[stem]}"

    items = [_sample_item(kind, rng, crowded=n > CROWDED_FROM) for kind in _kinds(n, rng)]
    # Sheets in drawn order, then rulers, then small items, each group biggest first.
    rank = {Kind.PAPER: 0, Kind.BOOK: 0, Kind.RULER: 1, Kind.TRIANGLE_RULER: 1}
    items.sort(key=lambda it: (rank.get(it.kind, 2), 0.0 if it.kind in _SHEETS else -it.area_m2))
    sheet_area_m2 = 0.0
    for item in items:
        if item.kind in _SHEETS:
            sheet_area_m2 += item.area_m2
            if sheet_area_m2 <= SHEET_AREA_SHARE * desk.area_m2:
                oid = next_id(item.kind)
                if desk.try_place(oid, item, support=TABLE, tries=TABLE_TRIES, rng=rng,
                                  compact=compact):
                    continue
                counts[item.kind.value] -= 1
            small = Kind.ERASER if rng.random() < 0.5 else Kind.LEAD_CASE
            item = _sample_item(small, rng, crowded=True)
        if not _place_item(desk, next_id(item.kind), item, rng=rng, n=n,
                           compact=compact if item.kind in _RIGID else 1):
            return None
    return desk


def _place_item(desk: _Desk, oid: str, item: _Item, *, rng: np.random.Generator,
                n: int, compact: int) -> bool:
    """Place a small item or ruler on a sheet or the table; False if it finds no room.

    Only sheets it fits on are tried, emptiest first. Crowded desks try the sheets
    first more often: from ON_SHEET_PROBABILITY at 20 objects to 2.5 times that at 80.
    """
    sheets = [p for p in desk.placed if p.item.kind in _SHEETS
              and item.length_m <= p.item.length_m - 0.01 and item.width_m <= p.item.width_m]
    cover = {p.id: sum(q.item.area_m2 for q in desk.by_support.get(p.id, ())) / p.item.area_m2
             for p in sheets}
    shuffled = [sheets[int(k)] for k in rng.permutation(len(sheets))]
    order = [p.id for p in sorted(shuffled, key=lambda p: cover[p.id])]
    p_sheet = ON_SHEET_PROBABILITY * (1.0 + 1.5 * min(1.0, max(0.0, (n - 20) / 60)))
    table_first = not order or rng.random() >= p_sheet
    for support in [TABLE, *order] if table_first else [*order, TABLE]:
        on_table = support == TABLE
        if desk.try_place(oid, item, support=support, rng=rng,
                          tries=TABLE_TRIES if on_table else SHEET_TRIES,
                          compact=compact if on_table else 1):
            return True
    return False


def _scene_dict(desk: _Desk, *, n: int, seed: int) -> dict[str, object]:
    """The scene-file form of the placed objects (base frame, m, rad)."""
    objects = []
    for p in desk.placed:
        size = {"length_m": p.item.length_m, "width_m": p.item.width_m,
                "height_m": p.item.height_m}
        if p.item.kind is Kind.TRIANGLE_RULER:
            del size["width_m"]  # derived from the angle
        if p.item.kind is Kind.PAPER:
            del size["height_m"]  # derived from the grammage
        objects.append({"id": p.id, "kind": p.item.kind.value,
                        "pose": {"x_m": p.pose.x_m, "y_m": p.pose.y_m,
                                 "yaw_rad": p.pose.yaw_rad},
                        "size": size, "on": p.support, **dict(p.item.extra)})
    hx, hy = desk.holder_xy
    return {
        "format": FORMAT,
        "version": VERSION,
        "name": f"random-n{n}-seed{seed}",
        "description": f"random desk: {n} objects, seed {seed}",
        "table": {"top_z_m": 0.0, "outline_m": [[float(x), float(y)] for x, y in desk.outline]},
        "pen_holder": {"x_m": float(hx), "y_m": float(hy), "radius_m": HOLDER_RADIUS_M,
                       "height_m": HOLDER_HEIGHT_M},
        "objects": objects,
    }
