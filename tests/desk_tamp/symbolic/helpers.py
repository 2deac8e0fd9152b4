"""Small builders for hand-made test desks."""

from __future__ import annotations

from typing import Any

from desk_tamp.scene import Scene, scene_from_dict

SIZES = {
    "pen": (0.14, 0.01, 0.01),
    "eraser": (0.05, 0.02, 0.01),
    "lead_case": (0.08, 0.015, 0.008),
    "ruler": (0.20, 0.03, 0.002),
    "book": (0.21, 0.148, 0.015),
    "paper": (0.297, 0.21, None),
}


def obj(oid: str, kind: str, x: float, y: float, yaw: float = 0.0, **extra: Any) -> dict:
    """An object dict with a default size for its kind; extra keys (on, gsm, size) override."""
    length, width, height = SIZES.get(kind, (0.15, None, 0.002))
    size = {"length_m": length}
    if width is not None:
        size["width_m"] = width
    if height is not None:
        size["height_m"] = height
    data = {"id": oid, "kind": kind, "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw}, "size": size}
    if kind == "paper":
        data["gsm"] = 80
    if kind == "triangle_ruler":
        data["angle_deg"] = 45
    data.update(extra)
    return data


def desk(*objects: dict, goal: list | None = None, name: str = "test",
         outline: list | None = None) -> Scene:
    """A validated scene on the standard 0.6 × 0.9 m table (or ``outline``), holder at
    (0.3, 0.36)."""
    data = {
        "format": "desk-tamp-scene", "version": 1, "name": name,
        "table": {"top_z_m": 0.0,
                  "outline_m": outline or [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45],
                                           [0.2, 0.45]]},
        "pen_holder": {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1},
        "objects": list(objects),
    }
    if goal is not None:
        data["goal"] = goal
    return scene_from_dict(data)


def index_of(plan, action: str, *args: str) -> int:
    """Position of the first step with this action whose args start with ``args``."""
    for i, step in enumerate(plan):
        if step.action == action and step.args[: len(args)] == args:
            return i
    raise AssertionError(f"no step {action} {args} in plan: {[str(s) for s in plan]}")
