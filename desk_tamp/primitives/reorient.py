"""Reorientation of a sheet (paper or book) by pushing a corner along an arc (``reorient``).

The original's reorientation: the closed gripper, used as a compact pusher, pushes the
object at a corner of a long edge along an arc about the object's centre whose radius is
half the diagonal; the sweep is 1.5 × |yaw error| in ``ARC_WAYPOINTS`` = 10 waypoints.
The extra half of the sweep makes up for the slip of a pushed sheet; ``result_scene``
holds the intended effect, the object turned about its centre by exactly the yaw error.

The yaw error is the smallest rotation that squares the object's edges with the desk
(``table.axis_yaw_rad``, modulo 90°) when it lies on the table, or with the sheet below
it (modulo 180°) when it lies on a sheet, as :func:`desk_tamp.symbolic.grounding.is_neat`
judges neatness.

Which corners: turning by δ with sign s, the arc's tangent at a corner ``(±L/2, ±W/2)``
(object frame) presses into the corner's *long* edge only where ``sign(x·y) = -s``: two
diagonally opposite corners, the alternatives. The pusher comes down on the arc short of
the corner, outside the long edge by ``PUSHER_CLEARANCE_M``, and its waypoints run from
the corner's angle to 1.5·δ beyond it.

The pusher is the gripper with its fingers *relaxed* (straight), a deviation from the
original's closed gripper: closing bends the 83 mm fingers 0.49 rad, which lifts the tips
~10 mm, so a closed pusher at half the height of a 6.5-12 mm book sweeps over it. Straight
fingers are the collision model the refiner checks, so the tips are where the plan puts
them.

A sheet of *paper* is pushed the same way, with the fingertips commanded
``PAPER_PRESS_DEPTH_M`` below the support's top: the sprung tips retract and press on the
support, so the sheet's edge meets the side of a tip and cannot slip under it (in
physics, C211's sheet at 17.2° ended at -1.9°). Pressing *on* the sheet and carrying it
round its centre (tried before) does not work in physics: the sheet is thinner than
the fingertip's contact envelope, so the tip bears on the table through it and the
sheet gets ~0.2 N of the load; it slipped and turned 6° of 17°.

Frames: every pose is ``T_base_tcp`` (UR5e base frame, metres); see
:mod:`desk_tamp.primitives.base`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.errors import InputError, PrimitiveError
from desk_tamp.geometry import Pose2D, wrap_angle
from desk_tamp.primitives.base import (
    PAPER_APPROACH_HEIGHT_M,
    Grip,
    MoveLinear,
    MoveTo,
    Sketch,
    SketchStep,
    moved_object,
    object_named,
    top_down,
    wrist_turn_rad,
)
from desk_tamp.primitives.paper_grasp import beneath_sheets
from desk_tamp.scene.model import HOLDER, TABLE, Category, Kind, Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep

PUSH_HEIGHT_FRACTION = 0.5
"""Fingertip height above the object's support, as a fraction of its height (not for
paper: see ``PAPER_PRESS_DEPTH_M``)."""
PUSHER_CLEARANCE_M = 0.03
"""How far outside the long edge the TCP comes down: the rigid finger model reaches
23 mm from the TCP (15 mm half spacing + 8 mm radius), plus a margin."""
PAPER_PRESS_DEPTH_M = 0.003
"""Paper: how far below the support's top the straight fingertips are commanded: the
sprung tips retract and press on the support (0.6 N preload + 300 N/m), so the sheet's
edge meets the side of the tip and cannot slip under it."""
SQUARE_TOL_RAD = 1e-6
"""A yaw error below this needs no push."""


@dataclass(frozen=True)
class ReorientParams:
    """Parameters of the reorientation push, defaults the original's.

    ``sweep_factor``: arc sweep per radian of yaw error (1.5 × |yaw|);
    ``arc_waypoints``: waypoints along the pushing arc (10); ``approach_height_m``:
    approach and withdraw distance above the pushing height (0.10 m).
    """

    sweep_factor: float = 1.5
    arc_waypoints: int = 10
    approach_height_m: float = PAPER_APPROACH_HEIGHT_M

    def __post_init__(self) -> None:
        if not self.sweep_factor > 0.0:
            raise InputError("ReorientParams.sweep_factor", f"{self.sweep_factor}; valid: > 0")
        if self.arc_waypoints < 1:
            raise InputError("ReorientParams.arc_waypoints",
                             f"{self.arc_waypoints}; valid: >= 1")
        if not self.approach_height_m > 0.0:
            raise InputError("ReorientParams.approach_height_m",
                             f"{self.approach_height_m}; valid: > 0")


DEFAULT_REORIENT_PARAMS = ReorientParams()


class ReorientError(PrimitiveError):
    """A reorient step names a missing object or one that is not a sheet on a surface."""


@dataclass(frozen=True)
class PushArc:
    """One reorienting push: arc centre, radius, start and waypoint angles (base frame).

    ``start_angle_rad`` is where the pusher comes down; ``waypoint_angles_rad`` are the
    ``arc_waypoints`` angles it pushes through, the last ``sweep_factor``·δ past the
    corner's angle ``corner_angle_rad``.
    """

    centre_xy_m: NDArray[np.float64]
    radius_m: float
    corner_angle_rad: float
    start_angle_rad: float
    waypoint_angles_rad: tuple[float, ...]

    def point(self, angle_rad: float) -> NDArray[np.float64]:
        """The arc point at ``angle_rad`` (base frame, m)."""
        return self.centre_xy_m + self.radius_m * np.array([math.cos(angle_rad),
                                                            math.sin(angle_rad)])


def yaw_error_rad(scene: Scene, obj: SceneObject) -> float:
    """The rotation (rad, counter-clockwise positive) that squares ``obj``'s edges.

    With the desk axis modulo 90° on the table; with the sheet below modulo 180°.
    """
    if obj.support == TABLE:
        return -wrap_angle(4.0 * (obj.pose.yaw_rad - scene.table.axis_yaw_rad)) / 4.0
    if obj.support == HOLDER:
        raise ReorientError(f"{obj.id!r} stands in the holder; only a sheet is reoriented")
    below = scene.get(obj.support)
    return -wrap_angle(2.0 * (obj.pose.yaw_rad - below.pose.yaw_rad)) / 2.0


def push_arcs(obj: SceneObject, rotation_rad: float, *,
              params: ReorientParams = DEFAULT_REORIENT_PARAMS) -> list[PushArc]:
    """The two corner pushes that turn ``obj`` by ``rotation_rad``, nearer the base first."""
    sign = 1.0 if rotation_rad >= 0.0 else -1.0
    half_l, half_w = 0.5 * obj.size.length_m, 0.5 * obj.size.width_m
    radius = math.hypot(half_l, half_w)
    # Back-off along the arc so the TCP is PUSHER_CLEARANCE_M outside the long edge.
    reach = min(1.0, (half_w + PUSHER_CLEARANCE_M) / radius)
    backoff = min(math.asin(reach) - math.asin(half_w / radius), math.atan2(half_l, half_w))
    sweep = params.sweep_factor * abs(rotation_rad)
    n = params.arc_waypoints
    arcs: list[PushArc] = []
    for cx, cy in ((half_l, -sign * half_w), (-half_l, sign * half_w)):
        corner = math.atan2(cy, cx) + obj.pose.yaw_rad
        arcs.append(PushArc(
            centre_xy_m=obj.pose.xy, radius_m=radius, corner_angle_rad=corner,
            start_angle_rad=corner - sign * backoff,
            waypoint_angles_rad=tuple(corner + sign * sweep * k / n for k in range(1, n + 1))))
    arcs.sort(key=lambda a: float(np.linalg.norm(a.point(a.corner_angle_rad))))
    return arcs


def reorient(step: PlanStep, scene: Scene, grounding: Grounding, *,
             params: ReorientParams = DEFAULT_REORIENT_PARAMS) -> Iterator[Sketch]:
    """Sketches for ``reorient ?x``: push a corner of sheet ?x until its edges are square.

    Alternatives, best first: the two long-edge corners that turn it the right way
    (nearer the robot base first), each with the wrist turned the least, then both with
    the wrist turned 90° further. A sheet already square yields one sketch without steps.
    """
    del grounding
    obj = object_named(scene, step.args[0])
    if obj.category is not Category.DEFORMABLE:
        raise ReorientError(f"reorient turns a paper or book; {obj.id!r} is a {obj.kind}")
    rotation = yaw_error_rad(scene, obj)
    result = moved_object(scene, obj.id, pose=Pose2D(obj.pose.x_m, obj.pose.y_m,
                                                     obj.pose.yaw_rad + rotation))
    if abs(rotation) < SQUARE_TOL_RAD:
        yield Sketch(action=step, variant="already square: no push", steps=(),
                     result_scene=result)
        return
    arcs = push_arcs(obj, rotation, params=params)
    # reorient-stack: the sheets above ride along, and the pusher at the edge may touch them.
    riders = tuple(o.id for o in scene.objects if obj.id in scene.supports_chain(o.id))
    # Beside an object lying on sheets the fingertips touch what those lie on (0.1 mm below).
    under = beneath_sheets(scene, obj.support)
    for extra_turn in (0.0, math.pi / 2):
        for rank, arc in enumerate(arcs):
            mid = arc.point(arc.waypoint_angles_rad[params.arc_waypoints // 2])
            # The closed 2 × 2 finger bundle is symmetric under quarter turns: pick the
            # quarter turn of the object's yaw nearest the arm's natural wrist yaw.
            yaw = min((obj.pose.yaw_rad + k * math.pi / 2 for k in range(4)),
                      key=lambda y: wrist_turn_rad(mid, y)) + extra_turn
            yield Sketch(
                action=step,
                variant=(f"push the {'nearer' if rank == 0 else 'farther'} long-edge corner "
                         f"{math.degrees(rotation):+.1f}° (sweep "
                         f"{math.degrees(params.sweep_factor * rotation):+.1f}°)"
                         + (", wrist turned 90°" if extra_turn else "")),
                steps=_push_steps(obj, arc, yaw_rad=yaw,
                                  approach_height_m=params.approach_height_m, riders=riders,
                                  under=under),
                result_scene=result,
            )


def push_height_m(obj: SceneObject) -> float:
    """TCP (straight fingertips) height of the arc push (base frame, m).

    Half the object's height above its support; for a sheet of paper
    ``PAPER_PRESS_DEPTH_M`` below the support's top, the fingertips pressed on it.
    """
    if obj.kind is Kind.PAPER:
        return obj.z_m - PAPER_PRESS_DEPTH_M
    return obj.z_m + PUSH_HEIGHT_FRACTION * obj.size.height_m


def _push_steps(obj: SceneObject, arc: PushArc, *, yaw_rad: float,
                approach_height_m: float, riders: tuple[str, ...] = (),
                under: tuple[str, ...] = ()) -> tuple[SketchStep, ...]:
    """Relax, come down beside the edge, push along the arc, go back up (``riders``:
    what lies on ``obj`` and turns with it, which the pushing fingers may touch;
    ``under``: what lies under ``obj``'s support when that is a sheet, touched through it;
    :func:`~desk_tamp.primitives.paper_grasp.beneath_sheets`)."""
    z_push = push_height_m(obj)

    def pose(angle_rad: float, z_m: float) -> NDArray[np.float64]:
        x, y = (float(v) for v in arc.point(angle_rad))
        return top_down(x_m=x, y_m=y, z_m=z_m, yaw_rad=yaw_rad)

    fingers = "finger_*"
    # A rider overhanging the pushed edge is met on the way down too; it turns with the stack.
    beside = AllowedContacts.of((fingers, obj.support), *((fingers, u) for u in under),
                                *((fingers, r) for r in riders))
    pushing = beside | AllowedContacts.of((fingers, obj.id))
    last = arc.waypoint_angles_rad[-1]
    steps: list[SketchStep] = [
        Grip("relax", label="straighten the fingers into a pusher"),
        MoveTo(pose(arc.start_angle_rad, z_push + approach_height_m),
               label="above the pushing corner"),
        MoveLinear(pose(arc.start_angle_rad, z_push), label="down beside the long edge",
                   allowed=beside),
    ]
    n = len(arc.waypoint_angles_rad)
    steps += [MoveLinear(pose(angle, z_push), label=f"push along the arc ({k}/{n})",
                         allowed=pushing)
              for k, angle in enumerate(arc.waypoint_angles_rad, start=1)]
    steps.append(MoveLinear(pose(last, z_push + approach_height_m), label="withdraw up",
                            allowed=pushing))
    return tuple(steps)

