"""Collision shapes of a desk: the table top, the pen holder and the objects, from a Scene.

Each fixture or object becomes one convex solid in the robot base frame (m):

- ``"table"``: the top slab, ``TABLE_THICKNESS_M`` thick with its upper face at
  ``table.top_z_m``. A rectangular outline becomes an exact box; any other (convex)
  outline a prism over the outline.
- ``"holder"``: a *solid* upright cylinder of the cup's outer radius and height standing
  on the table. FCL has no hollow cup primitive, so the inside of the cup is not free
  space here: dropping a pen in means declaring the holder an allowed contact (or keeping
  the gripper above the rim, which is what the place-in-holder primitive does).
- a pen: a cylinder lying along the object's x, radius ``max(width, height) / 2``, its
  underside at ``z_m``;
- a triangle ruler: a prism over its (triangular) footprint from ``z_m`` to ``top_z_m``;
- every other kind (eraser, lead case, ruler, book, paper): a box of the object's size
  from ``z_m`` to ``top_z_m``, yawed with its pose.

Objects resting in the holder (``support == "holder"``) are not shapes of their own: the
holder's cylinder rises to the highest point any of them may reach (underside + length,
as if it stood upright), so free motions keep clear of pens standing proud of the rim
(a leaning top reaching out past the rim is not covered). Placing another object in
declares the holder, contents included, an allowed contact. Nothing here imports a
simulator; shapes are plain data that a checker (FCL in :mod:`desk_tamp.collision.world`)
or a test (pybullet) can instantiate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.geometry import as_ccw, frozen_array
from desk_tamp.scene.model import HOLDER, TABLE, TABLE_THICKNESS_M, Kind, Scene, SceneObject

_RECTANGLE_TOL_M = 1e-9


def _pose(*, yaw_rad: float, xyz_m: ArrayLike, pitch_rad: float = 0.0) -> NDArray[np.float64]:
    """Read-only 4x4 ``Trans(xyz) Rz(yaw) Ry(pitch)``."""
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    T = np.eye(4)
    T[:3, :3] = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]
    )
    T[:3, 3] = np.asarray(xyz_m, dtype=np.float64)
    T.setflags(write=False)
    return T


@dataclass(frozen=True, eq=False)
class BoxShape:
    """A box of half extents ``half_extents_m`` (3,) centred at ``T_base_shape``'s origin."""

    id: str
    T_base_shape: NDArray[np.float64]
    half_extents_m: tuple[float, float, float]

    def aabb_m(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned bounds ``(lo, hi)`` in the base frame (m)."""
        extent = np.abs(self.T_base_shape[:3, :3]) @ np.asarray(self.half_extents_m)
        centre = self.T_base_shape[:3, 3]
        return centre - extent, centre + extent


@dataclass(frozen=True, eq=False)
class CylinderShape:
    """A solid cylinder along ``T_base_shape``'s local z, centred at its origin (m)."""

    id: str
    T_base_shape: NDArray[np.float64]
    radius_m: float
    length_m: float

    def aabb_m(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned bounds ``(lo, hi)`` in the base frame (m)."""
        axis = self.T_base_shape[:3, 2]
        extent = np.abs(axis) * self.length_m / 2 + self.radius_m * np.sqrt(
            np.clip(1.0 - axis**2, 0.0, 1.0)
        )
        centre = self.T_base_shape[:3, 3]
        return centre - extent, centre + extent


@dataclass(frozen=True, eq=False)
class PrismShape:
    """A vertical prism: convex CCW ``outline_xy_m`` (N, 2) extruded from ``z_lo_m`` to ``z_hi_m``.

    Vertices are in the base frame (the shape's pose is the identity).
    """

    id: str
    outline_xy_m: NDArray[np.float64]
    z_lo_m: float
    z_hi_m: float

    def vertices_m(self) -> NDArray[np.float64]:
        """``(2N, 3)`` vertices in the base frame: the bottom ring, then the top ring."""
        n = len(self.outline_xy_m)
        bottom = np.column_stack([self.outline_xy_m, np.full(n, self.z_lo_m)])
        top = np.column_stack([self.outline_xy_m, np.full(n, self.z_hi_m)])
        return np.vstack([bottom, top])

    def faces(self) -> tuple[tuple[int, ...], ...]:
        """Faces as vertex-index loops, counter-clockwise seen from outside."""
        n = len(self.outline_xy_m)
        bottom = tuple(range(n - 1, -1, -1))
        top = tuple(range(n, 2 * n))
        sides = tuple((i, (i + 1) % n, (i + 1) % n + n, i + n) for i in range(n))
        return (bottom, top, *sides)

    def aabb_m(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned bounds ``(lo, hi)`` in the base frame (m)."""
        vertices = self.vertices_m()
        return vertices.min(axis=0), vertices.max(axis=0)


Shape = BoxShape | CylinderShape | PrismShape


def _rectangle(outline: NDArray[np.float64]) -> tuple[float, float, float, float, float] | None:
    """``(cx, cy, yaw, length, width)`` if the outline is a rectangle, else None."""
    if len(outline) != 4:
        return None
    edges = np.roll(outline, -1, axis=0) - outline
    for i in range(4):
        if abs(float(edges[i] @ edges[(i + 1) % 4])) > _RECTANGLE_TOL_M:
            return None
    centre = outline.mean(axis=0)
    yaw = math.atan2(float(edges[0, 1]), float(edges[0, 0]))
    length, width = float(np.hypot(*edges[0])), float(np.hypot(*edges[1]))
    return float(centre[0]), float(centre[1]), yaw, length, width


def table_shape(scene: Scene) -> Shape:
    """The table-top slab (see module): a box for a rectangle, else a prism."""
    outline = as_ccw(scene.table.outline_m)
    z_hi = scene.table.top_z_m
    rect = _rectangle(outline)
    if rect is None:
        return PrismShape(TABLE, outline, z_hi - TABLE_THICKNESS_M, z_hi)
    cx, cy, yaw, length, width = rect
    T = _pose(yaw_rad=yaw, xyz_m=(cx, cy, z_hi - TABLE_THICKNESS_M / 2))
    return BoxShape(TABLE, T, (length / 2, width / 2, TABLE_THICKNESS_M / 2))


def holder_shape(scene: Scene) -> CylinderShape:
    """The pen holder and what stands in it as one solid cylinder on the table (see module)."""
    holder = scene.holder
    base_z = scene.table.top_z_m
    top_z = max([base_z + holder.height_m,
                 *(o.z_m + o.size.length_m for o in scene.objects if o.support == HOLDER)])
    T = _pose(yaw_rad=0.0, xyz_m=(holder.x_m, holder.y_m, (base_z + top_z) / 2))
    return CylinderShape(HOLDER, T, holder.radius_m, top_z - base_z)


def object_shape(obj: SceneObject) -> Shape:
    """The collision solid of one object (see module for each kind)."""
    size, pose = obj.size, obj.pose
    if obj.kind is Kind.PEN:
        radius = max(size.width_m, size.height_m) / 2
        centre = (pose.x_m, pose.y_m, obj.z_m + radius)
        T = _pose(yaw_rad=pose.yaw_rad, xyz_m=centre, pitch_rad=math.pi / 2)
        return CylinderShape(obj.id, T, radius, size.length_m)
    if obj.kind is Kind.TRIANGLE_RULER:
        return PrismShape(obj.id, frozen_array(as_ccw(obj.footprint)), obj.z_m, obj.top_z_m)
    T = _pose(yaw_rad=pose.yaw_rad, xyz_m=(pose.x_m, pose.y_m, (obj.z_m + obj.top_z_m) / 2))
    return BoxShape(obj.id, T, (size.length_m / 2, size.width_m / 2, size.height_m / 2))


def environment_shapes(scene: Scene) -> tuple[Shape, ...]:
    """Table, holder, then every object not in the holder, in scene order."""
    objects = tuple(object_shape(o) for o in scene.objects if o.support != HOLDER)
    return (table_shape(scene), holder_shape(scene), *objects)
