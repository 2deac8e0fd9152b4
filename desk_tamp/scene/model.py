"""The scene model: a desk snapshot in the UR5e base frame (metres, radians, z up).

Values here are frozen and already validated; build them from JSON with
``desk_tamp.scene.io`` so that every check runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cached_property

import numpy as np

from desk_tamp.geometry import (
    Polygon,
    Pose2D,
    frozen_array,
    rectangle,
    regular_polygon,
    right_triangle,
)

TABLE = "table"
"""Support name for the table top."""
HOLDER = "holder"
"""Support name for the inside of the pen holder."""

UR5E_REACH_M = 0.85
"""UR5e reach from the base origin (Universal Robots' data sheet)."""
BASE_KEEPOUT_M = 0.15
"""Nothing may rest closer than this to the base axis: the arm's own base is there."""
PAPER_DENSITY_KG_M3 = 800.0
"""Office paper density; thickness = grammage / density (80 GSM -> 0.1 mm)."""
SPINE_SIDES = ("+y", "-y")
"""Which long edge of a book is its spine: the edge at +y or at -y of the book's own frame."""


class Kind(StrEnum):
    """Object classes of the detector (the pen holder and table are scene fixtures)."""

    PEN = "pen"
    ERASER = "eraser"
    LEAD_CASE = "lead_case"
    RULER = "ruler"
    TRIANGLE_RULER = "triangle_ruler"
    PAPER = "paper"
    BOOK = "book"


class Category(StrEnum):
    """The paper's three planner groups."""

    SMALL = "small"
    RIGID = "rigid"
    DEFORMABLE = "deformable"


CATEGORY_OF: dict[Kind, Category] = {
    Kind.PEN: Category.SMALL,
    Kind.ERASER: Category.SMALL,
    Kind.LEAD_CASE: Category.SMALL,
    Kind.RULER: Category.RIGID,
    Kind.TRIANGLE_RULER: Category.RIGID,
    Kind.PAPER: Category.DEFORMABLE,
    Kind.BOOK: Category.DEFORMABLE,
}

TRIANGLE_ANGLES_DEG = (30.0, 45.0)


def paper_thickness_m(gsm: float) -> float:
    """Sheet thickness (m) from grammage (g/m²) at office-paper density."""
    return gsm / 1000.0 / PAPER_DENSITY_KG_M3


@dataclass(frozen=True)
class Size:
    """Bounding box of an object's footprint (length along its x, width along y) and height."""

    length_m: float
    width_m: float
    height_m: float


@dataclass(frozen=True)
class SceneObject:
    """One object on the desk.

    ``pose`` is the footprint's bounding-box centre and yaw in the base frame;
    ``support`` is ``"table"``, ``"holder"`` or the id of the object it rests on;
    ``z_m`` is the height of its underside in the base frame. ``spine`` (books only) is
    the long edge that is the book's spine, ``"+y"`` or ``"-y"`` of its own frame
    (:data:`SPINE_SIDES`); None when it is unknown (perception need not tell), and then a
    pry tries both long edges.
    """

    id: str
    kind: Kind
    pose: Pose2D
    size: Size
    support: str
    z_m: float
    gsm: float | None = None
    angle_deg: float | None = None
    spine: str | None = None

    @property
    def category(self) -> Category:
        """The planner group of this object's kind."""
        return CATEGORY_OF[self.kind]

    @property
    def top_z_m(self) -> float:
        """Height of the object's top face in the base frame (m)."""
        return self.z_m + self.size.height_m

    @cached_property
    def footprint(self) -> Polygon:
        """The footprint polygon in the base frame (CCW, m)."""
        if self.kind is Kind.TRIANGLE_RULER:
            local = right_triangle(self.size.length_m, self.size.width_m)
        else:
            local = rectangle(self.size.length_m, self.size.width_m)
        return self.pose.to_world(local)


TABLE_THICKNESS_M = 0.03
"""Thickness of the table-top slab below ``Table.top_z_m`` (m): the collision world's
and the simulated world's table."""
CUP_WALL_M = 0.003
"""Thickness of the pen holder cup's wall (m; the scene gives the outer radius): a
moulded plastic or thin metal cup. The primitives' holder placements and the simulated
cup (``desk_tamp.sim.holder``) use it."""
CUP_FLOOR_M = 0.003
"""Thickness of the cup's floor above the table top (m): where the primitives let an
object land, and the simulated cup's base disc."""


@dataclass(frozen=True)
class Table:
    """The table top: its height and convex, counter-clockwise outline in the base frame."""

    top_z_m: float
    outline_xy_m: tuple[tuple[float, float], ...]

    @cached_property
    def outline_m(self) -> Polygon:
        """The outline as a read-only ``(N, 2)`` array (m)."""
        return frozen_array(self.outline_xy_m)

    @cached_property
    def edge_yaws_rad(self) -> tuple[float, ...]:
        """Direction of each outline edge (rad)."""
        p = self.outline_m
        d = np.roll(p, -1, axis=0) - p
        return tuple(math.atan2(float(dy), float(dx)) for dx, dy in d)

    @cached_property
    def axis_yaw_rad(self) -> float:
        """Direction of the longest edge: the desk's reference axis for alignment (rad)."""
        p = self.outline_m
        d = np.roll(p, -1, axis=0) - p
        longest = int(np.argmax(np.hypot(d[:, 0], d[:, 1])))
        return self.edge_yaws_rad[longest]


@dataclass(frozen=True)
class PenHolder:
    """The pen holder: an upright cup standing on the table."""

    x_m: float
    y_m: float
    radius_m: float
    height_m: float

    @cached_property
    def footprint(self) -> Polygon:
        """A 16-gon approximating the cup's circular footprint (m)."""
        return regular_polygon(self.radius_m, (self.x_m, self.y_m))


GoalAtom = tuple[str, ...]
"""A goal atom as (predicate, arg, ...), e.g. ("in-holder", "pen1", "holder")."""


@dataclass(frozen=True)
class Scene:
    """A desk snapshot: table, pen holder, objects, and an optional goal override."""

    name: str
    table: Table
    holder: PenHolder
    objects: tuple[SceneObject, ...]
    goal: tuple[GoalAtom, ...] | None = None
    description: str = ""
    _index: dict[str, SceneObject] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {o.id: o for o in self.objects})

    def get(self, object_id: str) -> SceneObject:
        """The object with this id (KeyError if absent)."""
        return self._index[object_id]

    def __contains__(self, object_id: object) -> bool:
        return object_id in self._index

    def resting_on(self, support: str) -> tuple[SceneObject, ...]:
        """Objects whose direct support is ``support`` (an id, "table" or "holder")."""
        return tuple(o for o in self.objects if o.support == support)

    def supports_chain(self, object_id: str) -> tuple[str, ...]:
        """Ids below an object, nearest first, ending at "table" or "holder"."""
        chain: list[str] = []
        current = self.get(object_id).support
        while current not in (TABLE, HOLDER):
            chain.append(current)
            current = self.get(current).support
        chain.append(current)
        return tuple(chain)

    def of_category(self, category: Category) -> tuple[SceneObject, ...]:
        """Objects of one planner group, in scene order."""
        return tuple(o for o in self.objects if o.category is category)


def make_table(top_z_m: float, outline_m: Polygon) -> Table:
    """A Table from an outline array (copied)."""
    return Table(top_z_m=top_z_m,
                 outline_xy_m=tuple((float(x), float(y)) for x, y in np.asarray(outline_m)))
