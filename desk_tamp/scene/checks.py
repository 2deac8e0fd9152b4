"""Geometric checks of a Scene: on the table, over its support, no overlaps, in reach."""

from __future__ import annotations

import math

import numpy as np

from desk_tamp.errors import SceneError
from desk_tamp.geometry import contains_point, penetration_depth
from desk_tamp.scene.model import (
    BASE_KEEPOUT_M,
    HOLDER,
    TABLE,
    UR5E_REACH_M,
    Category,
    Scene,
    SceneObject,
)

EDGE_TOL_M = 0.002
"""How far a footprint may poke past the table outline (perception noise)."""
OVERLAP_TOL_M = 0.001
"""Footprints of objects at the same level may overlap by this much (touching)."""


def check_scene(scene: Scene) -> None:
    """Raise SceneError at the first geometric inconsistency of ``scene``."""
    index = {o.id: i for i, o in enumerate(scene.objects)}
    _check_holder(scene)
    for i, obj in enumerate(scene.objects):
        if obj.support == HOLDER:
            if obj.category is Category.DEFORMABLE:
                raise SceneError(f"objects[{i}].on", f"a {obj.kind} cannot stand in the pen "
                                                     "holder; valid: table or a book/paper id")
            continue
        _check_on_table(scene, i, obj)
        if obj.support != TABLE:
            below = scene.get(obj.support)
            if not contains_point(below.footprint, obj.pose.xy, tol_m=0.001):
                raise SceneError(f"objects[{i}].on", f"the centre of {obj.id!r} is not over "
                                                     f"{below.id!r}; move it or change 'on'")
        _check_reach(f"objects[{i}].pose", obj.id, obj.pose.x_m, obj.pose.y_m, obj.top_z_m)
    free = [o for o in scene.objects if o.support != HOLDER]
    for a_pos, a in enumerate(free):
        for b in free[a_pos + 1:]:
            if _related(scene, a, b) or not _z_overlap(a, b):
                continue
            depth = penetration_depth(a.footprint, b.footprint)
            if depth > OVERLAP_TOL_M:
                raise SceneError(f"objects[{index[b.id]}]", f"{b.id!r} interpenetrates {a.id!r} "
                                                            f"by {depth:.3f} m at the same level; "
                                                            "move one or set 'on'")
        if a.support == TABLE:
            depth = penetration_depth(a.footprint, scene.holder.footprint)
            if depth > OVERLAP_TOL_M:
                raise SceneError(f"objects[{index[a.id]}].pose", f"{a.id!r} overlaps the pen "
                                                                 f"holder by {depth:.3f} m")


def _check_holder(scene: Scene) -> None:
    h = scene.holder
    if not contains_point(scene.table.outline_m, (h.x_m, h.y_m), tol_m=-h.radius_m + EDGE_TOL_M):
        raise SceneError("pen_holder", "the pen holder must stand wholly on the table")
    _check_reach("pen_holder", "the pen holder", h.x_m, h.y_m, scene.table.top_z_m + h.height_m)


def _check_on_table(scene: Scene, i: int, obj: SceneObject) -> None:
    outline = scene.table.outline_m
    worst = 0.0
    for vertex in obj.footprint:
        if not contains_point(outline, vertex, tol_m=EDGE_TOL_M):
            worst = max(worst, _outside_by(outline, vertex))
    if worst > 0.0:
        raise SceneError(f"objects[{i}].pose", f"{obj.id!r} reaches {worst:.3f} m past the table "
                                               "edge; every footprint corner must lie on the table")


def _outside_by(outline: np.ndarray, point: np.ndarray) -> float:
    worst = 0.0
    for k in range(len(outline)):
        a, b = outline[k], outline[(k + 1) % len(outline)]
        edge = b - a
        left = (edge[0] * (point[1] - a[1]) - edge[1] * (point[0] - a[0])) / np.hypot(*edge)
        worst = max(worst, -float(left))
    return worst


def _check_reach(field: str, name: str, x: float, y: float, z: float) -> None:
    distance = math.sqrt(x * x + y * y + z * z)
    if distance > UR5E_REACH_M:
        raise SceneError(field, f"{name} at ({x:.3f}, {y:.3f}) is {distance:.3f} m from the robot "
                                f"base; the UR5e reaches {UR5E_REACH_M} m")
    if math.hypot(x, y) < BASE_KEEPOUT_M:
        raise SceneError(field, f"{name} at ({x:.3f}, {y:.3f}) is inside the robot base's "
                                f"{BASE_KEEPOUT_M} m keep-out")


def _related(scene: Scene, a: SceneObject, b: SceneObject) -> bool:
    """True when one object rests (directly or through others) on the other."""
    return b.id in scene.supports_chain(a.id) or a.id in scene.supports_chain(b.id)


def _z_overlap(a: SceneObject, b: SceneObject) -> bool:
    """Same support, or height ranges overlapping by more than the tolerance."""
    if a.support == b.support:
        return True
    return min(a.top_z_m, b.top_z_m) - max(a.z_m, b.z_m) > OVERLAP_TOL_M
