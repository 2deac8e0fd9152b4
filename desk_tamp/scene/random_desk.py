"""Seeded random desks: a realistic mix of 1 to 200 objects, placed by rejection sampling.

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
with N (about half the objects at 30, nearly all at 80). Above 80 objects (planning
at scale) the arm stands in the middle of a round table, an octagon within its reach
all round, with up to 16 sheets and 24 rulers. Nothing ever interpenetrates.

``variety=True`` gives the coverage desks: a rotated or non-rectangular table, sheets
stacked up to three high (items on sheets up to two high), items aimed at the pen
holder and the table edges, an A3 sheet now and then (too large for any book), and
up to two items already in the holder.

Poses are in the UR5e base frame (metres, radians, z up); the result goes through
:func:`desk_tamp.scene.io.scene_from_dict`, so it passes every check a scene file does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from desk_tamp.errors import SceneError
from desk_tamp.geometry import Polygon, as_ccw, contains_point, is_convex
from desk_tamp.scene.io import FORMAT, MAX_OBJECTS, VERSION, scene_from_dict
from desk_tamp.scene.model import TABLE, Kind, Scene
from desk_tamp.scene.random_layout import (
    HOLDER_HEIGHT_M,
    HOLDER_RADIUS_M,
    KEEPOUT_XY_M,
    MAX_RULERS,
    MAX_SHEETS,
    ORIGINAL,
    REACH_XY_M,
    RIGID,
    SHEETS,
    Desk,
    Features,
    Item,
    desk_kinds,
    round4,
    sample_item,
)

__all__ = ["MAX_OBJECTS", "MAX_RULERS", "MAX_SHEETS", "random_desk"]

STANDARD_OUTLINE_M = ((0.20, -0.45), (0.80, -0.45), (0.80, 0.45), (0.20, 0.45))
"""The built-in scenes' desk top, 0.6 × 0.9 m (base frame, m)."""
WIDE_OUTLINE_M = ((0.20, -0.55), (0.80, -0.55), (0.80, 0.55), (0.20, 0.55))
"""A 1.1 m wide desk top, used above WIDE_TABLE_FROM objects (base frame, m)."""
LARGE_OUTLINE_M = ((0.20, -0.65), (0.80, -0.65), (0.80, 0.65), (0.20, 0.65))
"""A 1.3 m wide desk top, used above CROWDED_FROM objects; its far corners are out of reach."""
ROUND_TABLE_RADIUS_M = 0.84
"""Circumradius of the octagonal table round the arm, above DENSE_FROM objects (its edges
lie 0.78 m from the base, within the UR5e's 0.85 m reach)."""
WIDE_TABLE_FROM = 15
CROWDED_FROM = 30
"""Above this many objects: the large table, and no 30 cm rulers or big triangles."""
DENSE_FROM = 80
"""Above this many objects: the round table round the arm."""
NEAR_PROBABILITY = 0.14
"""Chance that an object is aimed at a gap below NEAR_M from a random neighbour (up to
COMPACT_FROM objects; busier desks are cluttered enough by crowding)."""
ON_SHEET_PROBABILITY = 0.3
"""Chance that a small item or ruler tries the sheets before the table (up to 2.5× at 80)."""
SHEET_AREA_SHARE = 0.4
"""Sheets cover at most this share of the table; further ones become small items."""
COMPACT_FROM = 20
"""Above this many objects, sheets and rulers are laid close to the edges and each other."""
DENSE_COMPACT = 8
"""On the round table the first this many fitting poses are compared (it has room)."""
TABLE_TRIES = 400
SHEET_TRIES = 150
"""Rejection-sampling attempts per object on the table and on one sheet."""
RESTARTS = 8
"""Fresh layouts tried (continuing the same random stream) before giving up."""
VARIETY = Features(fixture_share=0.3, stack_share=0.45, max_sheet_levels=3, max_item_level=2,
                   a3_share=0.2)
"""What the coverage desks add (see ``random_layout.Features``)."""
IN_HOLDER_COUNTS = ((0, 0.6), (1, 0.25), (2, 0.15))
"""On a coverage desk, how many items start in the pen holder, with their chances."""


def _holder_xy(outline: Polygon) -> tuple[float, float]:
    """A pen-holder spot near the robot at the left of the desk, else elsewhere (m)."""
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    spots = [(x, y) for x in (lo[0] + 0.10, lo[0] + 0.15, lo[0] + 0.25)
             for y in (hi[1] - 0.09, lo[1] + 0.09, hi[1] - 0.15, lo[1] + 0.15)]
    # Then round the arm, for tables that surround it (left first).
    spots += [(0.35 * math.cos(a), 0.35 * math.sin(a)) for a in np.radians([60, 120, -60, 0])]
    for x, y in spots:
        inside = contains_point(outline, (x, y), tol_m=-(HOLDER_RADIUS_M + 0.005))
        if inside and KEEPOUT_XY_M + HOLDER_RADIUS_M <= math.hypot(x, y) <= REACH_XY_M:
            return round4(x), round4(y)
    raise SceneError("table_outline_m", "no room for the pen holder within the UR5e's reach; "
                                        "valid: a convex table top of at least 0.3 × 0.3 m "
                                        "within 0.85 m of the robot base")


def round_table_outline() -> Polygon:
    """The octagonal table round the arm (CCW, base frame, m), edges facing the axes."""
    angles = np.radians(22.5 + 45.0 * np.arange(8))
    return as_ccw(ROUND_TABLE_RADIUS_M * np.column_stack([np.cos(angles), np.sin(angles)]))


def varied_outline(rng: np.random.Generator) -> Polygon:
    """A rotated or non-rectangular desk top in front of the arm (CCW, base frame, m).

    0.5-0.6 m deep, 0.8-1.1 m wide, its near edge 0.18-0.25 m from the base; one of: a
    rectangle turned by up to 26°, a trapezoid narrower at the far side, a hexagon with
    both far corners cut, a pentagon with one far corner cut and turned by up to 11°.
    """
    depth, width, x0 = rng.uniform(0.5, 0.6), rng.uniform(0.8, 1.1), rng.uniform(0.18, 0.25)
    w = width / 2
    shape = int(rng.integers(4))
    if shape == 1:
        far = w - rng.uniform(0.1, 0.25)
        points = [(x0, -w), (x0 + depth, -far), (x0 + depth, far), (x0, w)]
    elif shape == 2:
        c = rng.uniform(0.08, 0.18)
        points = [(x0, -w), (x0 + depth - c, -w), (x0 + depth, -w + c), (x0 + depth, w - c),
                  (x0 + depth - c, w), (x0, w)]
    elif shape == 3:
        c = rng.uniform(0.15, 0.3)
        points = [(x0, -w), (x0 + depth, -w), (x0 + depth, w - c), (x0 + depth - c, w), (x0, w)]
    else:
        points = [(x0, -w), (x0 + depth, -w), (x0 + depth, w), (x0, w)]
    turn = rng.uniform(-0.45, 0.45) if shape == 0 else (
        rng.uniform(-0.2, 0.2) if shape == 3 else 0.0)
    p = np.array(points)
    centre = p.mean(axis=0)
    c, s = math.cos(turn), math.sin(turn)
    p = (p - centre) @ np.array([[c, s], [-s, c]]) + centre
    return as_ccw(np.round(p, 4))


def _outline(table_outline_m: Sequence[Sequence[float]] | None, n: int) -> Polygon:
    """The table outline (CCW, base frame, m): given, or by desk size."""
    if table_outline_m is None:
        if n > DENSE_FROM:
            return round_table_outline()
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
                table_outline_m: Sequence[Sequence[float]] | None = None,
                variety: bool = False) -> Scene:
    """A random but realistic desk of exactly ``n_objects`` objects (1 to 200).

    Deterministic for a given ``seed`` (``numpy.random.default_rng(seed)``). The table
    is the built-in 0.6 × 0.9 m top, 1.1 m wide above WIDE_TABLE_FROM objects, 1.3 m
    wide above CROWDED_FROM and round the arm above DENSE_FROM; with ``variety`` (the
    coverage desks) a random rotated or non-rectangular top (``varied_outline``);
    ``table_outline_m`` gives another convex outline in the base frame (m). A sheet
    that finds no room becomes a small item. Raises SceneError for a bad argument, or
    when the objects cannot all be placed in RESTARTS fresh layouts.
    """
    if isinstance(n_objects, bool) or not isinstance(n_objects, int | np.integer) \
            or not 1 <= n_objects <= MAX_OBJECTS:
        raise SceneError("n_objects", f"{n_objects!r} is not valid; valid: 1 to {MAX_OBJECTS}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SceneError("seed", f"{seed!r} is not valid; valid: a non-negative integer")
    n = int(n_objects)
    rng = np.random.default_rng(int(seed))
    features = VARIETY if variety else ORIGINAL
    outline = (varied_outline(rng) if variety and table_outline_m is None
               else _outline(table_outline_m, n))
    holder_xy = _holder_xy(outline)
    # Busy desks are cluttered enough without aiming objects at each other.
    p_near = NEAR_PROBABILITY if n <= COMPACT_FROM else 0.0
    in_holder = 0
    if variety:
        counts, chances = zip(*IN_HOLDER_COUNTS, strict=True)
        in_holder = min(n - 1, int(rng.choice(counts, p=chances)))
    for _ in range(RESTARTS):
        desk = _layout(n, Desk(outline, holder_xy, p_near=p_near, features=features), rng,
                       in_holder=in_holder)
        if desk is not None:
            name = f"random-n{n}-seed{seed}" + ("-variety" if variety else "")
            return scene_from_dict(_scene_dict(desk, name=name, n=n, seed=int(seed)),
                                   source=f"random desk (n={n}, seed={seed})")
    raise SceneError("n_objects", f"{n} objects do not fit on this table ({RESTARTS} layouts "
                                  "tried); valid: fewer objects or a larger table_outline_m")


def _layout(n: int, desk: Desk, rng: np.random.Generator, *, in_holder: int = 0) -> Desk | None:
    """Place ``n`` objects on an empty desk (the last ``in_holder`` small items or rulers
    go into the pen holder); None when one finds no room."""
    counts: dict[str, int] = {}
    compact = 1 if n <= COMPACT_FROM else 1 + (n - COMPACT_FROM) // 2
    if n > DENSE_FROM:
        compact = DENSE_COMPACT
    features = desk.features

    def next_id(kind: Kind) -> str:
        stem = "triangle" if kind is Kind.TRIANGLE_RULER else kind.value
        counts[stem] = counts.get(stem, 0) + 1
        return f"{stem}{counts[stem]}"

    items = [sample_item(kind, rng, crowded=n > CROWDED_FROM, a3_share=features.a3_share)
             for kind in desk_kinds(n, rng)]
    # Sheets in drawn order, then rulers, then small items, each group biggest first.
    rank = {Kind.PAPER: 0, Kind.BOOK: 0, Kind.RULER: 1, Kind.TRIANGLE_RULER: 1}
    items.sort(key=lambda it: (rank.get(it.kind, 2), 0.0 if it.kind in SHEETS else -it.area_m2))
    held = [i for i, it in enumerate(items) if it.kind not in SHEETS][-in_holder:] \
        if in_holder else []
    sheet_area_m2 = 0.0
    for index, item in enumerate(items):
        if index in held:
            desk.place_in_holder(next_id(item.kind), item, rng=rng)
            continue
        if item.kind in SHEETS:
            stacked = features.stack_share > 0.0 and rng.random() < features.stack_share
            if stacked and desk.try_stack_sheet(next_id(item.kind), item, rng=rng,
                                                tries=SHEET_TRIES):
                continue
            if stacked:
                counts[item.kind.value] -= 1
            sheet_area_m2 += item.area_m2
            if sheet_area_m2 <= SHEET_AREA_SHARE * desk.area_m2:
                oid = next_id(item.kind)
                if desk.try_place(oid, item, support=TABLE, tries=TABLE_TRIES, rng=rng,
                                  compact=compact):
                    continue
                counts[item.kind.value] -= 1
            small = Kind.ERASER if rng.random() < 0.5 else Kind.LEAD_CASE
            item = sample_item(small, rng, crowded=True)
        if not _place_item(desk, next_id(item.kind), item, rng=rng, n=n,
                           compact=compact if item.kind in RIGID else 1):
            return None
    return desk


def _place_item(desk: Desk, oid: str, item: Item, *, rng: np.random.Generator,
                n: int, compact: int) -> bool:
    """Place a small item or ruler on a sheet or the table; False if it finds no room.

    Only sheets it fits on are tried (up to ``max_item_level`` high), emptiest first.
    Crowded desks try the sheets first more often: from ON_SHEET_PROBABILITY at 20
    objects to 2.5 times that at 80.
    """
    sheets = [p for p in desk.placed if p.item.kind in SHEETS
              and p.level <= desk.features.max_item_level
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


def _scene_dict(desk: Desk, *, name: str, n: int, seed: int) -> dict[str, object]:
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
        "name": name,
        "description": f"random desk: {n} objects, seed {seed}",
        "table": {"top_z_m": 0.0, "outline_m": [[float(x), float(y)] for x, y in desk.outline]},
        "pen_holder": {"x_m": float(hx), "y_m": float(hy), "radius_m": HOLDER_RADIUS_M,
                       "height_m": HOLDER_HEIGHT_M},
        "objects": objects,
    }

