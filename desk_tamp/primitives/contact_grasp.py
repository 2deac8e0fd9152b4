"""Contact grasp of a small object (pen, eraser, lead case), then into the pen holder.

The paper's contact grasp (after Eppner et al.): open the soft fingers over the object,
closing across its width; lower them until the fingertips touch the surface it lies
on; close while the fingertips slide on that surface under the object; lift; then put
the object upright into the holder (:mod:`desk_tamp.primitives.holder_place`).

Alternatives, best first: for each horizontal direction the tool points in over the
holder, both grasp wrists (closing yaw = object yaw ± 90°, the same geometry with the
wrist turned half a turn). The wrist whose closing direction points more nearly at
the robot base comes first (the UR5e's natural top-down wrist, as at home). The holder
directions are ranked by how far the hand stays from what already stands in the
holder (:func:`~desk_tamp.primitives.holder_place.holder_clearance_m`, enough clearance
counting as a tie), so a second pen goes in on the side away from the first.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.errors import ActionArgsError, InputError
from desk_tamp.geometry import wrap_angle
from desk_tamp.primitives.base import (
    PAPER_APPROACH_HEIGHT_M,
    Grip,
    MoveLinear,
    MoveTo,
    Sketch,
    object_named,
    top_down,
)
from desk_tamp.primitives.holder_place import (
    CLEAR_ENOUGH_M,
    holder_clearance_m,
    holder_place_steps,
    in_holder,
)
from desk_tamp.scene.model import HOLDER, TABLE, Category, Kind, Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.names import pddl_name
from desk_tamp.symbolic.planner import PlanStep


@dataclass(frozen=True)
class ContactGraspParams:
    """Parameters of the contact grasp (m; depth in object heights), defaults the paper's.

    ``approach_height_m``: pre-grasp TCP height above the object's top (0.10 m);
    ``grasp_depth_factor``: grasp depth below the object's top in object heights (the
    paper's contact grasp 1.5; its non-contact grasp 0.5); ``lift_height_m``: lift after
    closing (0.15 m); ``pen_lift_height_m``: lift after closing on a pen (0.20 m: a pen
    is long enough to drag).
    """

    approach_height_m: float = PAPER_APPROACH_HEIGHT_M
    grasp_depth_factor: float = 1.5
    lift_height_m: float = 0.15
    pen_lift_height_m: float = 0.20

    def __post_init__(self) -> None:
        for name in ("approach_height_m", "grasp_depth_factor", "lift_height_m",
                     "pen_lift_height_m"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"ContactGraspParams.{name}",
                                 f"{getattr(self, name)}; valid: > 0")


DEFAULT_CONTACT_GRASP_PARAMS = ContactGraspParams()


THIN_SUPPORT_M = 0.002
"""A support this thin (a sheet) is pressed through: what lies under it is touched too."""
HOLDER_YAW_OFFSETS_RAD = tuple(math.radians(a) for a in (60.0, -60.0, 90.0, -90.0, 150.0,
                                                        -150.0))
"""Holder carry directions tried, relative to the tool reaching radially out over the cup.

Straight out is the worst choice for a holder near the base (at (0.3, 0.36) m no IK
branch of it is collision-free: the wrist comes over the arm's base); ±60° to ±90° off it
is collision-free on most branches for holders near and far (checked with the FCL world).
The last two come from the holder's other side, reaching back toward the base (for
holders near a table corner, or crowded on the usual side).
"""
FINGERS = "finger_*"
"""Link pattern of the four soft fingers."""


def support_top_z_m(scene: Scene, obj: SceneObject) -> float:
    """Height (m, base frame) of the top face of the surface ``obj`` rests on."""
    if obj.support == TABLE:
        return scene.table.top_z_m
    if obj.support == HOLDER:
        raise ActionArgsError("step.args", f"{obj.id} is already in the holder")
    return scene.get(obj.support).top_z_m


def pressed_surfaces(scene: Scene, obj: SceneObject, *, fingertip_z_m: float) -> tuple[str, ...]:
    """Ids of the surfaces under ``obj`` that fingertips at ``fingertip_z_m`` (m) press on.

    The direct support, and below it any surface within ``THIN_SUPPORT_M`` of the
    fingertips (the table under a sheet of paper).
    """
    chain = scene.supports_chain(obj.id)
    pressed = [chain[0]]
    for surface in chain[1:]:
        top = scene.table.top_z_m if surface == TABLE else scene.get(surface).top_z_m
        if fingertip_z_m - top <= THIN_SUPPORT_M:
            pressed.append(surface)
    return tuple(pressed)


def natural_closing_yaw_rad(x_m: float, y_m: float) -> float:
    """The closing direction (rad) of the UR5e's natural top-down wrist at (x, y): at the base."""
    return math.atan2(-y_m, -x_m)


def grasp_wrist_yaws_rad(obj: SceneObject) -> tuple[float, float]:
    """The two closing yaws across ``obj``'s width (rad), the natural wrist first."""
    natural = natural_closing_yaw_rad(obj.pose.x_m, obj.pose.y_m)
    yaws = (wrap_angle(obj.pose.yaw_rad + math.pi / 2), wrap_angle(obj.pose.yaw_rad - math.pi / 2))
    first, second = sorted(yaws, key=lambda yaw: abs(wrap_angle(yaw - natural)))
    return first, second


def holder_yaws_rad(scene: Scene, obj: SceneObject) -> tuple[float, ...]:
    """Closing yaws (rad) over the holder for ``obj``, best first.

    After :func:`holder_place_steps` pitches the TCP, the tool points along yaw + 90°.
    The ``HOLDER_YAW_OFFSETS_RAD`` directions, stably sorted by the hand's clearance
    from the objects already in the holder (capped at ``CLEAR_ENOUGH_M``), largest first.
    """
    reach_out = math.atan2(scene.holder.y_m, scene.holder.x_m)
    yaws = [wrap_angle(reach_out - math.pi / 2 + offset) for offset in HOLDER_YAW_OFFSETS_RAD]
    return tuple(sorted(yaws, key=lambda yaw: -min(
        CLEAR_ENOUGH_M, holder_clearance_m(scene, obj, yaw_rad=yaw))))


def contact_grasp(step: PlanStep, scene: Scene, grounding: Grounding, *,
                  params: ContactGraspParams = DEFAULT_CONTACT_GRASP_PARAMS) -> Iterator[Sketch]:
    """Sketches for ``contact-grasp ?x ?s ?n ?m``: grasp small ``?x`` off ``?s``, into the holder.

    Steps: open; free motion to ``params.approach_height_m`` above the object, fingers
    closing across its width; straight descent until the fingertips reach the support's
    top (the grasp depth ``params.grasp_depth_factor`` (1.5) × height below the object's
    top, clamped at the support: the soft fingers press on it); close; straight lift by
    ``params.lift_height_m`` (``params.pen_lift_height_m`` for a pen); the holder-place
    steps. Up to 8 sketches: 2
    grasp wrists × 4 holder carry directions, interleaved so that both wrists are
    tried before the next holder direction.
    """
    del grounding  # the scene holds everything this primitive needs
    obj = object_named(scene, step.args[0])
    if obj.category is not Category.SMALL:
        raise ActionArgsError("step.args", f"{obj.id} is a {obj.kind.value}, not a small object")
    if len(step.args) > 1 and step.args[1] != pddl_name(obj.support):
        raise ActionArgsError("step.args",
                              f"{obj.id} rests on {obj.support}, not on {step.args[1]}")
    support_top = support_top_z_m(scene, obj)
    grasp_z = max(obj.top_z_m - params.grasp_depth_factor * obj.size.height_m, support_top)
    lift_m = params.pen_lift_height_m if obj.kind is Kind.PEN else params.lift_height_m
    surfaces = pressed_surfaces(scene, obj, fingertip_z_m=grasp_z)
    descend = AllowedContacts.of(*((FINGERS, s) for s in surfaces), (FINGERS, obj.id))
    holding = AllowedContacts.of((FINGERS, obj.id))
    x, y = obj.pose.x_m, obj.pose.y_m
    wrists = grasp_wrist_yaws_rad(obj)
    for h_index, holder_yaw in enumerate(holder_yaws_rad(scene, obj)):
        result = in_holder(scene, obj, yaw_rad=holder_yaw)
        for w_index, yaw in enumerate(wrists):
            T_above = top_down(x_m=x, y_m=y, z_m=obj.top_z_m + params.approach_height_m,
                               yaw_rad=yaw)
            T_grasp = top_down(x_m=x, y_m=y, z_m=grasp_z, yaw_rad=yaw)
            T_lift = top_down(x_m=x, y_m=y, z_m=grasp_z + lift_m, yaw_rad=yaw)
            steps = (
                Grip("open", label="open the fingers"),
                MoveTo(T_above, label=f"above {obj.id}, closing across it"),
                MoveLinear(T_grasp, label=f"fingertips down onto {obj.support}",
                           allowed=descend),
                Grip("close", label=f"close on {obj.id}, fingertips sliding on {obj.support}"),
                MoveLinear(T_lift, label=f"lift {obj.id} {lift_m:.2f} m", allowed=holding),
                *holder_place_steps(scene, obj, yaw_rad=holder_yaw),
            )
            variant = (f"grasp wrist {'natural' if w_index == 0 else 'turned'} "
                       f"(closing yaw {math.degrees(yaw):+.0f}°), holder direction "
                       f"{h_index + 1} (yaw {math.degrees(holder_yaw):+.0f}°)")
            yield Sketch(action=step, variant=variant, steps=steps, result_scene=result,
                         carried=obj.id)
