"""The separating pushes' shared model: the upright pusher, a planned push, its steps.

Used by :mod:`desk_tamp.primitives.push_apart` (push one object clear of another) and
:mod:`desk_tamp.primitives.slide_off_paper` (slide a ruler off its paper); their
parameters are one :class:`SeparatingPushParams`.

The pusher is the soft gripper pointing down with its fingers *relaxed* (straight), the
fingertips' flat ends at half the pushed object's height above the surface it slides on.
The TCP's x axis is along the push, so the leading face is one finger of each pair (the
pairs sit along the TCP's y): it lies ``PUSHER_HALF_DEPTH_M`` ahead of the TCP and spans
±``PUSHER_HALF_WIDTH_M`` across, with a finger spacing - 2 finger radii =
14 mm gap between the two leading fingertips. The push line runs through the object's
footprint centroid, so a sliding object translates rather than turns; the sketch intends
exactly that translation. An object narrower across the push than
``TWO_FINGER_MIN_WIDTH_M`` (a pen or an eraser pushed end-on) would slip into that gap,
so the upright pusher does not push it end-on; a single fingertip on the push line was
tried and turned a pen 15° instead of pushing it (C213), so such pushes are left to the
tilted fingertip of :mod:`desk_tamp.primitives.tilted_push`.

Why relaxed and not closed (a deviation from the original, which pushes with the closed
gripper): closing bends each finger 0.49 rad about its root, which moves the tips 39 mm
inward *and lifts them ~10 mm* (83 mm fingers: 83·(1 - cos 0.49)), and the two pairs
cross past each other. A closed pusher commanded at half the height of a 2 mm ruler, a
10 mm pen or a 6-12 mm book has its tips 10 mm higher and sweeps over the object
without touching it (observed in physics: the ruler of C311 and the books of C222/demo
did not move). Straight fingers are exactly the collision model the refiner checks,
so the fingertips are where the plan puts them.

Every push is checked here in the plane before it is offered: the pushed footprint
stays on its support, sweeps through no other object (at its heights) nor the holder,
and the pusher's footprint (from its pre-push pose to the end of the push, grown by
``PUSHER_CLEARANCE_M``) meets nothing that reaches up to its fingertips. Sheets of
paper under the pusher are declared as contacts (the fingertips hover a millimetre or
so above them). Nothing here simulates the push: the result scene is the intended
outcome.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.errors import InputError
from desk_tamp.geometry import (
    Polygon,
    Pose2D,
    centroid,
    contains_polygon,
    convex_hull,
    frozen_array,
    penetration_depth,
    polygon_distance,
    wrap_angle,
)
from desk_tamp.primitives.base import (
    SHORT_APPROACH_HEIGHT_M,
    SLOW_DESCENT_M,
    Grip,
    MoveLinear,
    MoveTo,
    Sketch,
    moved_object,
    top_down,
)
from desk_tamp.primitives.contact_grasp import FINGERS, natural_closing_yaw_rad
from desk_tamp.primitives.tilted_push import PRE_PUSH_CLEARANCE_M
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.scene.model import HOLDER, TABLE, Kind, Scene, SceneObject
from desk_tamp.symbolic.grounding import NEIGHBOUR_DISTANCE_M
from desk_tamp.symbolic.planner import PlanStep

PUSH_HEIGHT_FRACTION = 0.5
"""Fingertip height above the sliding surface, in heights of the pushed object."""
PUSH_HEIGHT_MAX_FRACTION = 0.85
"""Highest fingertips (in object heights) when raised to pass over a low object."""
RETREAT_HEIGHT_M = 0.08
"""Straight lift after the push."""
SURFACE_CLEARANCE_M = 0.0017
"""Lowest fingertip (TCP-plane) height above the sliding surface: ~1 mm for the contact
envelope Bullet puts round the fingers' convex hulls (measured: contacts with a sheet at
1.1 mm below the commanded TCP plane) plus ~0.6 mm clear of the surface."""
TOP_CLEARANCE_M = 0.0003
"""The fingertips stay at least this far below the pushed object's top."""
PUSHER_HALF_DEPTH_M = SOFT_GRIPPER.finger_pair_pitch_m / 2 + SOFT_GRIPPER.finger_radius_m
"""TCP to the pusher's leading face, along the push (straight-finger model)."""
PUSHER_HALF_WIDTH_M = SOFT_GRIPPER.finger_spacing_m / 2 + SOFT_GRIPPER.finger_radius_m
"""Half the pusher's width across the push (straight-finger model)."""
PUSHER_CLEARANCE_M = 0.007
"""Clearance kept around the pusher's footprint to anything it must not touch (the refiner
inflates the robot by 5 mm)."""
PUSHER_VERTICAL_CLEARANCE_M = 0.006
"""Clearance kept between the fingertips and an object they pass over."""
SUPPORT_MARGIN_M = 0.01
"""A pushed footprint on the table stays this far inside the table's outline."""
PUSH_STEP_M = 0.0025
"""Resolution of the push-distance search."""
CROWDING_COST_M = 0.5
"""Ranking: a push that leaves the object near a third one counts as this much more push."""
TWO_FINGER_MIN_WIDTH_M = SOFT_GRIPPER.finger_spacing_m + 2 * SOFT_GRIPPER.finger_radius_m
"""The upright pusher only pushes an object at least this wide across the push (46 mm:
it spans both leading fingertips); a narrower one would slip into the gap between them."""


@dataclass(frozen=True)
class PlannedPush:
    """One checked push in the plane (base frame, m).

    ``start_xy_m`` / ``end_xy_m`` are the TCP before and after the push at
    ``fingertip_z_m``; the object moves by ``distance_m`` along ``direction_rad``;
    ``sheets`` are papers the pusher passes over; ``crowding`` is set when the object
    ends within the interference distance of a third object.
    """

    direction_rad: float
    distance_m: float
    start_xy_m: NDArray[np.float64]
    end_xy_m: NDArray[np.float64]
    fingertip_z_m: float
    sheets: tuple[str, ...]
    crowding: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_xy_m", frozen_array(self.start_xy_m))
        object.__setattr__(self, "end_xy_m", frozen_array(self.end_xy_m))

    @property
    def vector_m(self) -> NDArray[np.float64]:
        """The object's planar displacement (m)."""
        return self.distance_m * unit(self.direction_rad)


@dataclass(frozen=True)
class SeparatingPushParams:
    """Parameters of the separating pushes (m).

    ``push_apart_gap_m``: the footprint gap a push-apart leaves (0.06 m: the original
    moves the target 0.05 m away, and the interference threshold is 0.04 m);
    ``slide_off_gap_m``: how far the ruler's footprint ends up clear of the paper's.
    """

    push_apart_gap_m: float = 0.06
    slide_off_gap_m: float = 0.01

    def __post_init__(self) -> None:
        for name in ("push_apart_gap_m", "slide_off_gap_m"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"SeparatingPushParams.{name}",
                                 f"{getattr(self, name)}; valid: > 0")


DEFAULT_SEPARATING_PUSH_PARAMS = SeparatingPushParams()


def unit(angle_rad: float) -> NDArray[np.float64]:
    """The unit vector at ``angle_rad`` in the base frame's xy plane."""
    return np.array([math.cos(angle_rad), math.sin(angle_rad)])


def _clip_half_plane(poly: Polygon, normal: NDArray[np.float64], offset: float) -> Polygon:
    """The part of convex ``poly`` where ``p · normal <= offset``."""
    out: list[NDArray[np.float64]] = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        fp, fq = float(p @ normal) - offset, float(q @ normal) - offset
        if fp <= 0.0:
            out.append(p)
        if fp * fq < 0.0:
            out.append(p + (fp / (fp - fq)) * (q - p))
    return np.array(out).reshape(-1, 2)


def back_extent_m(poly: Polygon, origin: NDArray[np.float64], u: NDArray[np.float64],
                  half_width_m: float) -> float:
    """How far ``poly`` reaches behind ``origin`` (against ``u``) within a strip along ``u``.

    The strip is ``half_width_m`` either side of the line through ``origin`` along ``u``.
    """
    n = np.array([-u[1], u[0]])
    local = np.asarray(poly, dtype=np.float64) - origin
    strip = _clip_half_plane(_clip_half_plane(local, n, half_width_m), -n, half_width_m)
    return float(np.max(-(strip @ u))) if len(strip) else 0.0


def pusher_footprint(tcp_xy_m: NDArray[np.float64], u: NDArray[np.float64], *,
                     grow_m: float) -> Polygon:
    """The pusher's footprint around ``tcp_xy_m`` with its face along ``u``, grown by ``grow_m``."""
    n = np.array([-u[1], u[0]])
    a, b = PUSHER_HALF_DEPTH_M + grow_m, PUSHER_HALF_WIDTH_M + grow_m
    return np.array([tcp_xy_m + a * u + b * n, tcp_xy_m - a * u + b * n,
                     tcp_xy_m - a * u - b * n, tcp_xy_m + a * u - b * n])


def swept_polygon(poly: Polygon, vector_m: NDArray[np.float64]) -> Polygon:
    """The area ``poly`` covers while translated by ``vector_m`` (base frame, m)."""
    p = np.asarray(poly, dtype=np.float64)
    if float(np.hypot(*vector_m)) < 1e-9:
        return p
    return convex_hull(np.vstack([p, p + vector_m]))


class NoPushCause(StrEnum):
    """Why a push is unfit (:func:`check_push`)."""

    NARROW = "narrower than the pusher"
    """The object is narrower across the push than ``TWO_FINGER_MIN_WIDTH_M``."""
    OFF_SUPPORT = "off its support"
    """The pushed footprint would not end on its support."""
    INTO_HOLDER = "into the holder"
    """The object would sweep into the pen holder."""
    BLOCKED = "blocked"
    """The object would sweep into another object (``NoPush.blocked``)."""
    PUSHER_INTO_HOLDER = "pusher into the holder"
    """The pusher would sweep into the pen holder."""
    PUSHER_BLOCKED = "pusher blocked"
    """The pusher would meet other objects (``NoPush.blocked``)."""


@dataclass(frozen=True)
class NoPush:
    """Why a push is unfit: its cause, and the objects it or the pusher would meet."""

    cause: NoPushCause
    blocked: tuple[str, ...] = ()


def _z_overlap(obj: SceneObject, low_m: float, high_m: float) -> bool:
    return obj.z_m < high_m and obj.top_z_m > low_m


def spans_pusher(obj: SceneObject, u: NDArray[np.float64]) -> bool:
    """Whether ``obj``'s footprint spans ``TWO_FINGER_MIN_WIDTH_M`` across push direction ``u``."""
    n = np.array([-u[1], u[0]])
    across = np.asarray(obj.footprint) @ n
    return float(across.max() - across.min()) >= TWO_FINGER_MIN_WIDTH_M


def object_push_outcome(scene: Scene, obj: SceneObject, *, direction_rad: float,
                        distance_m: float, support: str, neighbour: str | None = None,
                        sweep_through: Iterable[str] = ()) -> bool | NoPush:
    """Check where ``obj`` goes when pushed, whatever pushes it; NoPush (why) if unfit.

    Unfit: the moved footprint leaves ``support`` (the table's outline less
    ``SUPPORT_MARGIN_M``), or the swept footprint meets the holder or an object at the
    object's heights (other than ``sweep_through`` and objects riding on it). Otherwise
    returns whether it ends within the interference distance of a third object (not
    ``neighbour``, papers, nor its supports or riders). The NoPush of an object the
    sweep meets names it.
    """
    u = unit(direction_rad)
    moved = np.asarray(obj.footprint) + distance_m * u
    swept = swept_polygon(obj.footprint, distance_m * u)
    if support == TABLE:
        on_support = contains_polygon(scene.table.outline_m, moved, tol_m=-SUPPORT_MARGIN_M)
    else:
        on_support = contains_polygon(scene.get(support).footprint, moved)
    if not on_support:
        return NoPush(NoPushCause.OFF_SUPPORT)
    if penetration_depth(swept, scene.holder.footprint) > 0.0:
        return NoPush(NoPushCause.INTO_HOLDER)
    below = set(scene.supports_chain(obj.id)) | {support}
    others = [o for o in scene.objects
              if o.id != obj.id and o.id not in below and o.support != HOLDER]
    riders = {o.id for o in others if obj.id in scene.supports_chain(o.id)}
    skip = set(sweep_through) | riders
    crowding = False
    for other in others:
        if other.id in skip:
            continue
        if _z_overlap(other, obj.z_m, obj.top_z_m) \
                and penetration_depth(swept, other.footprint) > 0.0:
            return NoPush(NoPushCause.BLOCKED, (other.id,))
        if other.kind is not Kind.PAPER and other.id != neighbour \
                and obj.id not in scene.supports_chain(other.id) \
                and other.id not in scene.supports_chain(obj.id) \
                and polygon_distance(moved, other.footprint) < NEIGHBOUR_DISTANCE_M:
            crowding = True
    return crowding


def check_push(scene: Scene, obj: SceneObject, *, direction_rad: float, distance_m: float,
               support: str, neighbour: str | None = None,
               sweep_through: Iterable[str] = ()) -> PlannedPush | NoPush:
    """Check a push of ``obj`` by ``distance_m`` along ``direction_rad``: the push, or
    :class:`NoPush` saying why it is unfit.

    Unfit includes an object narrower across the push than ``TWO_FINGER_MIN_WIDTH_M``.

    ``support`` is the surface the object must end on ("table" or an id); ``neighbour``
    is the object it is pushed away from (not counted as crowding it at the end);
    ``sweep_through`` names objects the pushed footprint may sweep through (a
    neighbour it overlaps to begin with). Objects resting on ``obj`` ride along.
    The fingertips are at ``PUSH_HEIGHT_FRACTION`` of the object's height, raised up
    to ``PUSH_HEIGHT_MAX_FRACTION`` to pass ``PUSHER_VERTICAL_CLEARANCE_M`` over a low
    object. The NoPush names the objects the push or the pusher would meet.
    """
    u = unit(direction_rad)
    if not spans_pusher(obj, u):
        return NoPush(NoPushCause.NARROW)
    origin = centroid(obj.footprint)
    wide = back_extent_m(obj.footprint, origin, u, PUSHER_HALF_WIDTH_M + PUSHER_CLEARANCE_M)
    face = back_extent_m(obj.footprint, origin, u, PUSHER_HALF_WIDTH_M)
    start = origin - (wide + PUSHER_HALF_DEPTH_M + PRE_PUSH_CLEARANCE_M) * u
    end = origin - (face + PUSHER_HALF_DEPTH_M) * u + distance_m * u
    pusher = swept_polygon(pusher_footprint(start, u, grow_m=PUSHER_CLEARANCE_M), end - start)
    crowding = object_push_outcome(scene, obj, direction_rad=direction_rad,
                                   distance_m=distance_m, support=support,
                                   neighbour=neighbour, sweep_through=sweep_through)
    if isinstance(crowding, NoPush):
        return crowding
    if penetration_depth(pusher, scene.holder.footprint) > 0.0:
        return NoPush(NoPushCause.PUSHER_INTO_HOLDER)
    below = set(scene.supports_chain(obj.id)) | {support}
    others = [o for o in scene.objects
              if o.id != obj.id and o.id not in below and o.support != HOLDER]
    sheets = tuple(o.id for o in others if o.kind is Kind.PAPER and o.top_z_m <= obj.z_m
                   and penetration_depth(pusher, o.footprint) > 0.0)
    under_pusher = [o for o in others if o.id not in sheets
                    and penetration_depth(pusher, o.footprint) > 0.0]
    fingertip_z = max(obj.z_m + PUSH_HEIGHT_FRACTION * obj.size.height_m,
                      min(obj.z_m + SURFACE_CLEARANCE_M, obj.top_z_m - TOP_CLEARANCE_M))
    highest = max((o.top_z_m for o in under_pusher if o.z_m < obj.top_z_m), default=-math.inf)
    raised = highest + PUSHER_VERTICAL_CLEARANCE_M
    if raised <= obj.z_m + PUSH_HEIGHT_MAX_FRACTION * obj.size.height_m:
        fingertip_z = max(fingertip_z, raised)
    # (1 µm of slack: the raised height was computed from the same top; float round-off.)
    reach = (fingertip_z - PUSHER_VERTICAL_CLEARANCE_M + 1e-6,
             fingertip_z + SOFT_GRIPPER.finger_length_m)
    in_reach = [o.id for o in under_pusher if _z_overlap(o, *reach)]
    if in_reach:
        return NoPush(NoPushCause.PUSHER_BLOCKED, tuple(in_reach))
    return PlannedPush(direction_rad=wrap_angle(direction_rad), distance_m=distance_m,
                       start_xy_m=start, end_xy_m=end, fingertip_z_m=fingertip_z,
                       sheets=sheets, crowding=crowding)


def push_steps(scene: Scene, obj: SceneObject, push: PlannedPush, *,
               yaw_rad: float) -> tuple[Grip | MoveTo | MoveLinear, ...]:
    """Relax, go behind ``obj``, descend, push, lift: the motion of one ``push``.

    ``yaw_rad`` is the TCP's closing direction (push direction ± 90°: two wrists).
    """
    z = push.fingertip_z_m
    (xs, ys), (xe, ye) = push.start_xy_m, push.end_xy_m
    surfaces = (*scene.supports_chain(obj.id), *push.sheets)
    sliding = AllowedContacts.of(*((FINGERS, s) for s in surfaces))
    pushing = sliding | AllowedContacts.of((FINGERS, obj.id))
    return (
        Grip("relax", label="straighten the fingers into a pusher"),
        MoveTo(top_down(x_m=xs, y_m=ys, z_m=z + SHORT_APPROACH_HEIGHT_M, yaw_rad=yaw_rad),
               label=f"above the pre-push pose behind {obj.id}"),
        MoveLinear(top_down(x_m=xs, y_m=ys, z_m=z + SLOW_DESCENT_M, yaw_rad=yaw_rad),
                   label="down near pushing height", allowed=sliding),
        MoveLinear(top_down(x_m=xs, y_m=ys, z_m=z, yaw_rad=yaw_rad),
                   label="slowly down to pushing height", allowed=sliding),
        MoveLinear(top_down(x_m=xe, y_m=ye, z_m=z, yaw_rad=yaw_rad),
                   label=f"push {obj.id} {push.distance_m:.3f} m", allowed=pushing),
        MoveLinear(top_down(x_m=xe, y_m=ye, z_m=z + RETREAT_HEIGHT_M, yaw_rad=yaw_rad),
                   label="lift clear", allowed=pushing),
    )


def pusher_wrist_yaws_rad(push: PlannedPush) -> tuple[float, float]:
    """The two closing yaws that put the TCP's x axis along ±push, the natural wrist first."""
    natural = natural_closing_yaw_rad(*push.start_xy_m)
    yaws = (wrap_angle(push.direction_rad - math.pi / 2),
            wrap_angle(push.direction_rad + math.pi / 2))
    first, second = sorted(yaws, key=lambda yaw: abs(wrap_angle(yaw - natural)))
    return first, second


def pushed_scene(scene: Scene, obj: SceneObject, push: PlannedPush, *, support: str,
                 z_m: float) -> Scene:
    """``scene`` with ``obj`` moved by the push onto ``support`` at height ``z_m`` (m)."""
    xy = obj.pose.xy + push.vector_m
    return moved_object(scene, obj.id, pose=Pose2D(float(xy[0]), float(xy[1]), obj.pose.yaw_rad),
                        support=support, z_m=z_m)


def push_sketches(step: PlanStep, scene: Scene, obj: SceneObject, push: PlannedPush,
                  result: Scene, what: str) -> Iterator[Sketch]:
    """One sketch of ``push`` per pusher wrist yaw, each ending in ``result``; ``what``
    begins the variant's text."""
    for index, yaw in enumerate(pusher_wrist_yaws_rad(push)):
        variant = (f"{what} {push.distance_m:.3f} m toward "
                   f"{math.degrees(push.direction_rad):+.0f}°, "
                   f"wrist {'natural' if index == 0 else 'turned'}")
        yield Sketch(action=step, variant=variant, steps=push_steps(scene, obj, push, yaw_rad=yaw),
                     result_scene=result, carried=None)


def first_clearing_distance_m(clears: Callable[[float], bool], max_m: float) -> float | None:
    """The shortest push (multiple of ``PUSH_STEP_M``, ≤ ``max_m``) for which ``clears`` holds.

    Scans in steps of four ``PUSH_STEP_M``, then refines the first step that clears.
    """
    coarse = 4 * PUSH_STEP_M
    for k in range(1, math.ceil(max_m / coarse) + 1):
        if clears(min(k * coarse, max_m)):
            for j in range(1, 5):
                d = (k - 1) * coarse + j * PUSH_STEP_M
                if d <= max_m and clears(d):
                    return d
            return min(k * coarse, max_m)
    return None
