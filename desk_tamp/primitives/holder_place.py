"""Place into the holder: carry a grasped object over the cup, pitch it upright, lower, release.

Shared by the contact grasp and the push-grasp. The object is held across its width
(fingers along its y), its long side along the TCP's x axis; pitching the TCP by 90°
about its y axis stands the long side upright so it enters the cup end first.
"""

from __future__ import annotations

import dataclasses
import math

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.geometry import Pose2D
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, SketchStep, rotate_about_tcp_axis
from desk_tamp.primitives.base import top_down as top_down_pose
from desk_tamp.scene.model import HOLDER, Scene, SceneObject

ENTRY_CLEARANCE_M = 0.03
"""Gap between the object's lower end and the cup's rim before it is lowered in."""
INSERT_DEPTH_FRACTION = 0.5
"""How much of the object's length goes below the rim before release."""


def holder_place_steps(scene: Scene, obj: SceneObject, *, yaw_rad: float) -> tuple[SketchStep, ...]:
    """Steps that put the held ``obj`` upright into the pen holder.

    ``yaw_rad`` is the horizontal direction the fingers close along over the cup
    (free choice; alternatives let the refiner avoid awkward wrist turns).
    """
    h = scene.holder
    rim_z = scene.table.top_z_m + h.height_m
    half = 0.5 * obj.size.length_m
    above = rim_z + ENTRY_CLEARANCE_M + half  # TCP height with the lower end above the rim
    inside = rim_z + half - INSERT_DEPTH_FRACTION * obj.size.length_m
    T_above = rotate_about_tcp_axis(
        top_down_pose(x_m=h.x_m, y_m=h.y_m, z_m=above, yaw_rad=yaw_rad), "y", math.pi / 2)
    T_inside = T_above.copy()
    T_inside[2, 3] = max(inside, scene.table.top_z_m + half + 0.005)
    into_cup = AllowedContacts.of(("finger_*", HOLDER), ("gripper_body", HOLDER))
    return (
        MoveTo(T_above, label="over the holder, upright"),
        MoveLinear(T_inside, label="lower into the holder", allowed=into_cup),
        Grip("open", label="release in the holder"),
        MoveLinear(T_above, label="withdraw from the holder", allowed=into_cup),
    )


def in_holder(scene: Scene, obj: SceneObject) -> Scene:
    """``scene`` with ``obj`` standing in the holder (its footprint pose at the cup's centre)."""
    h = scene.holder
    new = dataclasses.replace(obj, pose=Pose2D(h.x_m, h.y_m, obj.pose.yaw_rad), support=HOLDER,
                              z_m=scene.table.top_z_m)
    return dataclasses.replace(scene, objects=tuple(new if o.id == obj.id else o
                                                    for o in scene.objects))
