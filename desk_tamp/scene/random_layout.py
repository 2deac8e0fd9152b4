"""Placing random desk objects by rejection sampling: the sampler behind ``random_desk``.

``Desk`` holds the table, the pen holder and what has been placed; ``try_place`` draws
candidate poses on a support (the table or a sheet) and keeps one that is on the
support, in the UR5e's reach, clear of its neighbours and, for a ruler, with a push
path to a table edge. ``Features`` switch on what the coverage desks add (items aimed
at the holder or a table edge, sheets stacked on sheets); with the defaults the draws
are those of the original generator, so its seeds give the same desks.

Poses are in the UR5e base frame (metres, radians, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from desk_tamp.geometry import (
    Polygon,
    Pose2D,
    convex_hull,
    foot_on_segment,
    rectangle,
    regular_polygon,
    right_triangle,
    signed_area,
    wrap_angle,
)
from desk_tamp.scene.model import (
    BASE_KEEPOUT_M,
    HOLDER,
    TABLE,
    UR5E_REACH_M,
    Kind,
    paper_thickness_m,
)

MAX_SHEETS = 8
"""At most this many papers and books (up to 80 objects)."""
MAX_RULERS = 12
"""At most this many rulers and triangles (up to 80 objects)."""
DENSE_MAX_SHEETS = 16
DENSE_MAX_RULERS = 24
"""The caps on the dense desks of more than 80 objects (the round table around the arm)."""
HOLDER_RADIUS_M = 0.045
HOLDER_HEIGHT_M = 0.10
NEAR_M = 0.04
"""Objects closer than this count as near (the planner's interference distance)."""
TOUCH_GAP_M = 0.004
"""The smallest gap between two objects on the same support (m)."""
APART_GAP_M = 0.045
"""The gap kept, where there is room, between objects not placed near on purpose (m)."""
BATCH = 25
"""Candidate poses drawn and pre-screened at once."""
MAX_SHEETS_IN_PATH = 2
"""A ruler's push path to the table edge may wait for at most this many sheets."""
FIXTURE_GAP_M = (0.004, 0.02)
"""An item aimed at the holder or a table edge ends this far from it (m, uniform)."""
STACK_OFFSET_SHARE = 0.2
"""A sheet stacked on another is offset by up to this share of the lower sheet's sides."""
STACK_YAW_SPREAD_RAD = 0.25
"""... and turned from it by up to this much (rad, uniform either way)."""
A3_M = (0.42, 0.297)
"""An A3 sheet (ISO 216, m): larger than every book, one size step above a letter sheet."""
REACH_XY_M = UR5E_REACH_M - 0.03
KEEPOUT_XY_M = BASE_KEEPOUT_M + 0.01
SHEETS = (Kind.PAPER, Kind.BOOK)
RIGID = (Kind.RULER, Kind.TRIANGLE_RULER)


@dataclass(frozen=True)
class Features:
    """What the sampler adds beyond the original desks (shares are probabilities).

    ``fixture_share``: an item on the table aims at the pen holder or a table edge;
    ``stack_share``: a sheet tries to go onto another sheet, stacks up to
    ``max_sheet_levels`` sheets, items on sheets of up to ``max_item_level``;
    ``a3_share``: a paper is an A3 sheet.
    """

    fixture_share: float = 0.0
    stack_share: float = 0.0
    max_sheet_levels: int = 1
    max_item_level: int = 1
    a3_share: float = 0.0


ORIGINAL = Features()
"""The original generator: sheets on the table, items on them or the table."""


@dataclass(frozen=True)
class Item:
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
class Shape:
    """A convex CCW polygon with its edge vectors and unit inward normals (m)."""

    points: Polygon
    edges: np.ndarray
    normals: np.ndarray

    @classmethod
    def of(cls, polygon: Polygon) -> Shape:
        """Precompute the edges and normals of ``polygon``."""
        d = np.roll(polygon, -1, axis=0) - polygon
        normals = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
        return cls(polygon, d, normals)

    def depth(self, points: np.ndarray) -> np.ndarray:
        """How deep the shallowest of each set of points lies inside (m); (..., V, 2) -> (...)."""
        rel = points[..., :, None, :] - self.points
        return np.einsum("ek,...vek->...ve", self.normals, rel).min(axis=(-2, -1))


def gap(a: Shape, b: Shape) -> float:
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
class Placed:
    """A placed object: id, item, pose, footprint, support id, the height of its
    underside above the table (m) and its level (1 on the table, 2 on a sheet, ...)."""

    id: str
    item: Item
    pose: Pose2D
    shape: Shape
    support: str
    z_m: float = 0.0
    level: int = 1

    @property
    def top_m(self) -> float:
        """Height of its top above the table (m)."""
        return self.z_m + self.item.height_m


def round4(value: float) -> float:
    """``value`` rounded to 0.1 mm (or 0.1 mrad)."""
    return round(float(value), 4)


def sample_item(kind: Kind, rng: np.random.Generator, *, crowded: bool,
                a3_share: float = 0.0) -> Item:
    """Realistic dimensions for one object of ``kind`` (m), rounded to 0.1 mm.

    A crowded desk gets no 30 cm rulers and only small triangles; with ``a3_share`` a
    paper is an A3 sheet that often.
    """
    u = rng.uniform
    if kind is Kind.PEN:
        d = round4(u(0.009, 0.011))
        return Item(kind, round4(u(0.13, 0.15)), d, d)
    if kind is Kind.ERASER:
        return Item(kind, round4(u(0.045, 0.065)), round4(u(0.02, 0.025)), round4(u(0.01, 0.012)))
    if kind is Kind.LEAD_CASE:
        return Item(kind, round4(u(0.07, 0.09)), round4(u(0.012, 0.02)), round4(u(0.006, 0.009)))
    if kind is Kind.RULER:
        length = float(rng.choice([0.15, 0.15, 0.20] if crowded else [0.15, 0.15, 0.20, 0.30]))
        return Item(kind, length, round4(u(0.025, 0.035)), 0.002)
    if kind is Kind.TRIANGLE_RULER:
        angle = float(rng.choice([30.0, 45.0]))
        length = round4(u(0.15, 0.17 if crowded else 0.20))
        return Item(kind, length, length * math.tan(math.radians(angle)), 0.002,
                     (("angle_deg", angle),))
    if kind is Kind.PAPER:
        length, width = ((0.297, 0.210), (0.210, 0.148))[int(rng.integers(2))]
        if a3_share > 0.0 and rng.random() < a3_share:
            length, width = A3_M
        gsm = float(rng.choice([60, 70, 80, 80, 90, 100, 120]))
        return Item(kind, length, width, paper_thickness_m(gsm), (("gsm", gsm),))
    length, width = ((0.21, 0.148), (0.24, 0.17), (0.26, 0.185))[int(rng.integers(3))]
    thickness = float(rng.choice([0.0025, 0.0065, 0.009, 0.012, 0.015, 0.024]))
    return Item(kind, length, width, thickness)


def desk_kinds(n: int, rng: np.random.Generator) -> list[Kind]:
    """The kinds on a desk of ``n`` objects: sheets, rulers, then small items."""
    dense = n > 80
    n_sheets = min(DENSE_MAX_SHEETS if dense else MAX_SHEETS, int(0.25 * n + 0.5))
    n_rulers = min(DENSE_MAX_RULERS if dense else MAX_RULERS, int(0.15 * n + 0.5))
    sheets = [Kind.PAPER if rng.random() < 0.5 else Kind.BOOK for _ in range(n_sheets)]
    rulers = [Kind.RULER if rng.random() < 0.6 else Kind.TRIANGLE_RULER for _ in range(n_rulers)]
    small_kinds = (Kind.PEN, Kind.PEN, Kind.ERASER, Kind.LEAD_CASE)
    small = [small_kinds[int(rng.integers(4))] for _ in range(n - n_sheets - n_rulers)]
    return sheets + rulers + small


class Desk:
    """The table, the holder and what has been placed so far (mutable while sampling)."""

    def __init__(self, outline: Polygon, holder_xy: tuple[float, float], *,
                 p_near: float, features: Features = ORIGINAL) -> None:
        self.outline = outline
        self.p_near = p_near
        self.features = features
        self.overhangs: list[Placed] = []  # sheets on sheets (they may reach past their support)
        self.table = Shape.of(outline)
        self.lo, self.hi = outline.min(axis=0), outline.max(axis=0)
        self.area_m2 = abs(signed_area(outline))
        self.holder_xy = np.array(holder_xy)
        self.holder = Shape.of(regular_polygon(HOLDER_RADIUS_M, holder_xy))
        self.placed: list[Placed] = []
        self.by_support: dict[str, list[Placed]] = {}
        self._centres: dict[str, np.ndarray] = {}
        self._radii: dict[str, np.ndarray] = {}
        self._full: dict[str, float] = {}  # support -> radius of the smallest item refused

    def get(self, oid: str) -> Placed:
        return next(p for p in self.placed if p.id == oid)

    def chain(self, oid: str) -> list[str]:
        """Ids below ``oid``, nearest first (the table and the holder left out)."""
        out = []
        current = self.get(oid).support
        while current not in (TABLE, HOLDER):
            out.append(current)
            current = self.get(current).support
        return out

    def add(self, placed: Placed) -> None:
        key = placed.support
        self.placed.append(placed)
        self.by_support.setdefault(key, []).append(placed)
        self._centres[key] = np.vstack([self._centres.get(key, np.empty((0, 2))),
                                        placed.pose.xy])
        self._radii[key] = np.append(self._radii.get(key, np.empty(0)), placed.item.radius_m)

    def try_place(self, oid: str, item: Item, *, support: str, tries: int,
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
        share = self.features.fixture_share
        aim = (("holder", "edge")[int(rng.integers(2))]
               if support == TABLE and share > 0.0 and rng.random() < share else None)
        outer = self.table if support == TABLE else self.get(support).shape
        margin = 0.0 if support == TABLE else 0.003
        local = item.local()
        found: list[tuple[float, Pose2D, Shape]] = []
        batches = max(1, math.ceil(tries / BATCH))
        for b in range(batches):
            near = near_to if b < batches // 4 else None
            gap_m = APART_GAP_M if b < batches // 2 else TOUCH_GAP_M
            if aim is not None and b < batches // 2:
                poses = self._aimed_poses(item, aim=aim, rng=rng)
            else:
                poses = self._sample_poses(item, support=support,
                                           near=None if near is None else others[near], rng=rng)
            c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
            rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (k, 2, 2)
            corners = np.einsum("kij,vj->kvi", rot, local) + poses[:, None, :2]
            r = np.hypot(poses[:, 0], poses[:, 1])
            ok = (r >= KEEPOUT_XY_M) & (r <= REACH_XY_M) & (outer.depth(corners) >= margin)
            if support == TABLE:
                to_holder = np.hypot(*(poses[:, :2] - self.holder_xy).T)
                # With fixtures aimed at, the footprint itself keeps TOUCH_GAP_M from the
                # cup (checked below); otherwise its bounding circle keeps 1 cm.
                if share == 0.0:
                    ok &= to_holder - HOLDER_RADIUS_M - item.radius_m >= 0.01
            if others:
                delta = poses[:, None, :2] - self._centres[support]  # (k, m, 2)
                bounds = (np.hypot(delta[..., 0], delta[..., 1]) - self._radii[support]
                          - item.radius_m)
            for k in np.flatnonzero(ok):
                shape = Shape.of(corners[k])
                if others and not self._gaps_ok(shape, bounds[k], others, gap_m=gap_m, near=near):
                    continue
                if share > 0.0 and support == TABLE and gap(shape, self.holder) < TOUCH_GAP_M:
                    continue
                if self.overhangs and not self._clear_of_overhangs(shape, item, support):
                    continue
                pose = Pose2D(*(float(v) for v in poses[k]))
                if item.kind in RIGID and not self._push_corridor(shape, pose, support):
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
        below = self.get(support) if support != TABLE else None
        self.add(Placed(oid, item, pose, shape, support,
                        z_m=below.top_m if below is not None else 0.0,
                        level=below.level + 1 if below is not None else 1))
        return True

    def place_in_holder(self, oid: str, item: Item, *, rng: np.random.Generator) -> None:
        """Stand ``item`` in the pen holder (its pose: the cup's centre, a random yaw)."""
        pose = Pose2D(round4(self.holder_xy[0]), round4(self.holder_xy[1]),
                      round4(rng.uniform(-math.pi, math.pi)))
        self.add(Placed(oid, item, pose, Shape.of(pose.to_world(item.local())), HOLDER))

    def _clear_of_overhangs(self, shape: Shape, item: Item, support: str) -> bool:
        """Whether ``shape`` on ``support`` keeps TOUCH_GAP_M from every stacked sheet
        whose heights it shares (outside its own stack)."""
        z = self.get(support).top_m if support != TABLE else 0.0
        mine = {support, *(self.chain(support) if support != TABLE else ())}
        for sheet in self.overhangs:
            if sheet.id in mine:
                continue
            if sheet.z_m < z + item.height_m and sheet.top_m > z \
                    and gap(shape, sheet.shape) < TOUCH_GAP_M:
                return False
        return True

    def try_stack_sheet(self, oid: str, item: Item, *, rng: np.random.Generator,
                        tries: int) -> bool:
        """Put sheet ``item`` onto a sheet with room for it; False if none takes it.

        The lower sheet is drawn among those below ``max_sheet_levels`` that carry no
        sheet yet; the upper one is offset by up to STACK_OFFSET_SHARE of its sides and
        turned by up to STACK_YAW_SPREAD_RAD, its centre over it, its footprint on the
        table, in reach, and clear of every other sheet and the holder.
        """
        lowers = [p for p in self.placed if p.item.kind in SHEETS
                  and p.level < self.features.max_sheet_levels
                  and not any(q.item.kind in SHEETS for q in self.by_support.get(p.id, ()))]
        if not lowers:
            return False
        lower = lowers[int(rng.integers(len(lowers)))]
        local = item.local()
        for _ in range(max(1, tries // BATCH)):
            offs = rng.uniform(-STACK_OFFSET_SHARE, STACK_OFFSET_SHARE, (BATCH, 2)) * [
                lower.item.length_m, lower.item.width_m]
            centres = lower.pose.to_world(offs)
            yaws = lower.pose.yaw_rad + rng.uniform(-STACK_YAW_SPREAD_RAD,
                                                    STACK_YAW_SPREAD_RAD, BATCH)
            for xy, yaw in zip(np.round(centres, 4), np.round(yaws, 4), strict=True):
                pose = Pose2D(float(xy[0]), float(xy[1]), float(yaw))
                shape = Shape.of(pose.to_world(local))
                r = math.hypot(pose.x_m, pose.y_m)
                if not KEEPOUT_XY_M <= r <= REACH_XY_M or self.table.depth(shape.points) < 0.0:
                    continue
                if lower.shape.depth(pose.xy[None, :]) < 0.005 or gap(shape, self.holder) \
                        < TOUCH_GAP_M:
                    continue
                chain = {lower.id, *self.chain(lower.id)}
                if any(gap(shape, p.shape) < TOUCH_GAP_M for p in self.placed
                       if p.id not in chain):
                    continue
                placed = Placed(oid, item, pose, shape, lower.id, z_m=lower.top_m,
                                level=lower.level + 1)
                self.add(placed)
                self.overhangs.append(placed)
                return True
        return False

    def _aimed_poses(self, item: Item, *, aim: str, rng: np.random.Generator) -> np.ndarray:
        """BATCH candidate poses a FIXTURE_GAP_M gap from the holder or a table edge."""
        k = BATCH
        yaw = rng.uniform(-math.pi, math.pi, k)
        gaps = rng.uniform(*FIXTURE_GAP_M, k)
        c, s = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
        half = 0.5 * np.column_stack([c * item.length_m + s * item.width_m,
                                      s * item.length_m + c * item.width_m])
        if aim == "holder":
            angle = rng.uniform(-math.pi, math.pi, k)
            u = np.column_stack([np.cos(angle), np.sin(angle)])
            # Half the rotated box's extent along u: the footprint's nearest point to the cup.
            extent = np.abs(u[:, 0]) * half[:, 0] + np.abs(u[:, 1]) * half[:, 1]
            xy = self.holder_xy + (HOLDER_RADIUS_M + gaps + extent)[:, None] * u
        else:
            edge = rng.integers(len(self.outline), size=k)
            a, b = self.outline[edge], self.outline[(edge + 1) % len(self.outline)]
            t = rng.uniform(0.1, 0.9, k)
            along = b - a
            inward = np.column_stack([-along[:, 1], along[:, 0]])
            inward /= np.hypot(inward[:, 0], inward[:, 1])[:, None]
            extent = np.abs(inward[:, 0]) * half[:, 0] + np.abs(inward[:, 1]) * half[:, 1]
            xy = a + t[:, None] * along + (gaps + extent)[:, None] * inward
        return np.round(np.column_stack([xy, yaw]), 4)

    def _push_corridor(self, shape: Shape, pose: Pose2D, support: str) -> bool:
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
                  if p.item.kind in SHEETS and p.id != support]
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
            swept = Shape.of(convex_hull(np.vstack([shape.points,
                                                     shape.points + (foot - pose.xy)])))
            if gap(swept, self.holder) <= 0.0:
                continue
            crossed = [p for p in sheets if gap(swept, p.shape) <= 0.0]
            if len(crossed) <= MAX_SHEETS_IN_PATH and all(
                    p.item.area_m2 < biggest for p in crossed):
                return True
        return False

    @staticmethod
    def _gaps_ok(shape: Shape, bounds: np.ndarray, others: list[Placed], *, gap_m: float,
                 near: int | None) -> bool:
        """Clear of ``others`` by ``gap_m``; ``near``-th one at TOUCH_GAP_M up to NEAR_M.

        ``bounds`` are lower bounds of the gaps from bounding circles.
        """
        if near is not None and bounds[near] >= NEAR_M:
            return False
        for k in np.flatnonzero(bounds < max(gap_m, NEAR_M)):
            found = gap(shape, others[k].shape)
            if k == near:
                if not TOUCH_GAP_M <= found < NEAR_M:
                    return False
            elif found < gap_m:
                return False
        return True

    @staticmethod
    def _clearance(shape: Shape, outer: Shape, others: list[Placed]) -> float:
        """Distance from a footprint to its support's edge or nearest neighbour (m)."""
        gaps = [gap(shape, o.shape) for o in others]
        return min([float(outer.depth(shape.points)), *gaps])

    def _sample_poses(self, item: Item, *, support: str, near: Placed | None,
                      rng: np.random.Generator) -> np.ndarray:
        """BATCH candidate poses (x_m, y_m, yaw_rad), rounded to 0.1 mm and 0.1 mrad.

        Uniform on the support, or in a disc around ``near``.
        """
        k = BATCH
        if item.kind is Kind.TRIANGLE_RULER:
            yaw = rng.uniform(-math.pi, math.pi, k)
        elif item.kind in SHEETS:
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

