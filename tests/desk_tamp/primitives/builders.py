"""Shared builders for the primitive tests: small desks, the home pose, an IK check."""

from __future__ import annotations

from typing import Any

import numpy as np

from desk_tamp.primitives.base import MoveLinear, MoveTo, Sketch
from desk_tamp.robot import IkStatus, ik_closest_tcp
from desk_tamp.scene import Scene, scene_from_dict

Q_HOME_RAD = np.array([0.0, -1.571, 1.571, -1.571, -1.571, 0.0])
"""A home configuration for IK checks (rad)."""


def make_obj(oid: str, kind: str, x: float, y: float, yaw: float = 0.0,
             size: tuple[float, float, float | None] | None = None, **extra: Any) -> dict:
    """A scene-file object dict; a paper gets 80 GSM (and its height from it) unless given."""
    assert size is not None, "give the size (length, width, height or None)"
    dims = {"length_m": size[0], "width_m": size[1]}
    if size[2] is not None:
        dims["height_m"] = size[2]
    data: dict[str, Any] = {"id": oid, "kind": kind,
                            "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw}, "size": dims}
    if kind == "paper":
        data["gsm"] = 80
    data.update(extra)
    return data


def make_desk(*objects: dict) -> Scene:
    """A validated scene on the standard 0.6 × 0.9 m table, holder at (0.3, 0.36) m."""
    return scene_from_dict({
        "format": "desk-tamp-scene", "version": 1, "name": "primitive-test",
        "table": {"top_z_m": 0.0,
                  "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]},
        "pen_holder": {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1},
        "objects": list(objects),
    })


def ik_feasible(sketch: Sketch) -> bool:
    """Every pose of the sketch has an IK solution from the home configuration."""
    return all(ik_closest_tcp(s.T_base_tcp, Q_HOME_RAD).status is IkStatus.SOLVED
               for s in sketch.steps if isinstance(s, MoveTo | MoveLinear))
