"""A built-in desk turned as a whole about its table's centre: a table outline that is
not axis-aligned (and, rounded to 0.1 mm, not an exact rectangle, so the world builds
its slab as a convex mesh), with every object and the holder turned with it."""

from __future__ import annotations

import math
from typing import Any

from desk_tamp.scene.builtin import builtin_scene_dict
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import Scene


def rotated_scene_dict(name: str, *, angle_deg: float) -> dict[str, Any]:
    """The scene-file dict of built-in ``name`` turned by ``angle_deg`` about +z through
    its table's centre; coordinates rounded to 0.1 mm."""
    data = builtin_scene_dict(name)
    outline = data["table"]["outline_m"]
    cx = sum(p[0] for p in outline) / len(outline)
    cy = sum(p[1] for p in outline) / len(outline)
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))

    def turn(x: float, y: float) -> tuple[float, float]:
        return (round(cx + c * (x - cx) - s * (y - cy), 4),
                round(cy + s * (x - cx) + c * (y - cy), 4))

    data["table"]["outline_m"] = [list(turn(x, y)) for x, y in outline]
    holder = data["pen_holder"]
    holder["x_m"], holder["y_m"] = turn(holder["x_m"], holder["y_m"])
    for obj in data["objects"]:
        pose = obj["pose"]
        pose["x_m"], pose["y_m"] = turn(pose["x_m"], pose["y_m"])
        pose["yaw_rad"] = pose["yaw_rad"] + math.radians(angle_deg)
    data["name"] = f"{name}-turned-{angle_deg:g}deg"
    return data


def rotated_scene(name: str, *, angle_deg: float) -> Scene:
    """:func:`rotated_scene_dict` as a validated Scene."""
    return scene_from_dict(rotated_scene_dict(name, angle_deg=angle_deg))
