"""Separating pushes: push one object clear of another, or slide a ruler off its paper.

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

A limit of the straight-finger model: the pusher is 46 mm square, so it never fits
between two objects less than 4 cm apart (the pairs a push-apart separates) unless the
neighbour is low enough to pass over (a ruler). Push-apart then turns the push (the
pusher comes in from an end or a corner), and after those it offers lengthwise pushes
by a tilted single fingertip (:mod:`desk_tamp.primitives.tilted_push`); see
:func:`push_apart` and :func:`tilted_push_apart`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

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
    Grip,
    MoveLinear,
    MoveTo,
    Rejection,
    Sketch,
    moved_object,
    object_named,
    top_down,
    translated,
)
from desk_tamp.primitives.contact_grasp import FINGERS, natural_closing_yaw_rad
from desk_tamp.primitives.drag_slide import drag_steps
from desk_tamp.primitives.tilted_push import PRE_PUSH_CLEARANCE_M, TiltedPusher, plan_tilted_pushes
from desk_tamp.primitives.tilted_push import RETREAT_HEIGHT_M as TILTED_RETREAT_HEIGHT_M
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.scene.model import HOLDER, TABLE, Kind, Scene, SceneObject
from desk_tamp.symbolic.grounding import NEIGHBOUR_DISTANCE_M, Grounding, ground, pddl_name
from desk_tamp.symbolic.planner import PlanStep

PUSH_HEIGHT_FRACTION = 0.5
"""Fingertip height above the sliding surface, in heights of the pushed object."""
PUSH_HEIGHT_MAX_FRACTION = 0.85
"""Highest fingertips (in object heights) when raised to pass over a low object."""
RETREAT_HEIGHT_M = 0.08
"""Straight lift after the push."""
SLOW_DESCENT_M = 0.01
"""The descent stops this far above the pushing height and finishes in a short second
move: a long fast descent makes the sprung fingertips overshoot ~1 mm on stopping, enough
to catch a sheet of paper below a 2 mm ruler."""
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
MAX_PUSH_M = 0.20
"""Longest push-apart considered."""
MAX_SLIDE_M = 0.35
"""Longest slide off a paper considered."""
DIRECTION_OFFSETS_RAD = tuple(math.radians(a) for a in
                              (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180))
"""Push-apart directions tried, relative to the direction straight away from the neighbour."""
DEVIATION_COST_M_PER_RAD = 0.05
"""Ranking: each radian away from the straight-away direction counts as this much more push."""
CROWDING_COST_M = 0.5
"""Ranking: a push that leaves the object near a third one counts as this much more push."""
MAX_PUSH_DIRECTIONS = 4
"""At most this many directions are offered (two wrists each)."""
MAX_TILTED_WRISTS = 2
"""At most this many tilted pushers (wrist, roll side) per tilted push."""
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
        return self.distance_m * _unit(self.direction_rad)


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


def _unit(angle_rad: float) -> NDArray[np.float64]:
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


def _sweep(poly: Polygon, vector_m: NDArray[np.float64]) -> Polygon:
    p = np.asarray(poly, dtype=np.float64)
    if float(np.hypot(*vector_m)) < 1e-9:
        return p
    return convex_hull(np.vstack([p, p + vector_m]))


def _z_overlap(obj: SceneObject, low_m: float, high_m: float) -> bool:
    return obj.z_m < high_m and obj.top_z_m > low_m


def spans_pusher(obj: SceneObject, u: NDArray[np.float64]) -> bool:
    """Whether ``obj``'s footprint spans ``TWO_FINGER_MIN_WIDTH_M`` across push direction ``u``."""
    n = np.array([-u[1], u[0]])
    across = np.asarray(obj.footprint) @ n
    return float(across.max() - across.min()) >= TWO_FINGER_MIN_WIDTH_M


def object_push_outcome(scene: Scene, obj: SceneObject, *, direction_rad: float,
                        distance_m: float, support: str, neighbour: str | None = None,
                        sweep_through: Iterable[str] = (),
                        blocked: list[str] | None = None) -> bool | None:
    """Check where ``obj`` goes when pushed, whatever pushes it; None if it is unfit.

    Unfit: the moved footprint leaves ``support`` (the table's outline less
    ``SUPPORT_MARGIN_M``), or the swept footprint meets the holder or an object at the
    object's heights (other than ``sweep_through`` and objects riding on it). Otherwise
    returns whether it ends within the interference distance of a third object (not
    ``neighbour``, papers, nor its supports or riders). An object the sweep meets is
    added to ``blocked`` when given.
    """
    u = _unit(direction_rad)
    moved = np.asarray(obj.footprint) + distance_m * u
    swept = _sweep(obj.footprint, distance_m * u)
    if support == TABLE:
        on_support = contains_polygon(scene.table.outline_m, moved, tol_m=-SUPPORT_MARGIN_M)
    else:
        on_support = contains_polygon(scene.get(support).footprint, moved)
    if not on_support or penetration_depth(swept, scene.holder.footprint) > 0.0:
        return None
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
            if blocked is not None:
                blocked.append(other.id)
            return None
        if other.kind is not Kind.PAPER and other.id != neighbour \
                and obj.id not in scene.supports_chain(other.id) \
                and other.id not in scene.supports_chain(obj.id) \
                and polygon_distance(moved, other.footprint) < NEIGHBOUR_DISTANCE_M:
            crowding = True
    return crowding


def plan_push(scene: Scene, obj: SceneObject, *, direction_rad: float, distance_m: float,
              support: str, neighbour: str | None = None,
              sweep_through: Iterable[str] = (),
              blocked: list[str] | None = None) -> PlannedPush | None:
    """Check a push of ``obj`` by ``distance_m`` along ``direction_rad``; None if it is unfit.

    Unfit includes an object narrower across the push than ``TWO_FINGER_MIN_WIDTH_M``.

    ``support`` is the surface the object must end on ("table" or an id); ``neighbour``
    is the object it is pushed away from (not counted as crowding it at the end);
    ``sweep_through`` names objects the pushed footprint may sweep through (a
    neighbour it overlaps to begin with). Objects resting on ``obj`` ride along.
    The fingertips are at ``PUSH_HEIGHT_FRACTION`` of the object's height, raised up
    to ``PUSH_HEIGHT_MAX_FRACTION`` to pass ``PUSHER_VERTICAL_CLEARANCE_M`` over a low
    object. Objects the push or the pusher would meet are added to ``blocked``.
    """
    u = _unit(direction_rad)
    if not spans_pusher(obj, u):
        return None
    origin = centroid(obj.footprint)
    wide = back_extent_m(obj.footprint, origin, u, PUSHER_HALF_WIDTH_M + PUSHER_CLEARANCE_M)
    face = back_extent_m(obj.footprint, origin, u, PUSHER_HALF_WIDTH_M)
    start = origin - (wide + PUSHER_HALF_DEPTH_M + PRE_PUSH_CLEARANCE_M) * u
    end = origin - (face + PUSHER_HALF_DEPTH_M) * u + distance_m * u
    pusher = _sweep(pusher_footprint(start, u, grow_m=PUSHER_CLEARANCE_M), end - start)
    crowding = object_push_outcome(scene, obj, direction_rad=direction_rad,
                                   distance_m=distance_m, support=support,
                                   neighbour=neighbour, sweep_through=sweep_through,
                                   blocked=blocked)
    if crowding is None or penetration_depth(pusher, scene.holder.footprint) > 0.0:
        return None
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
        if blocked is not None:
            blocked.extend(in_reach)
        return None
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


def _pushed(scene: Scene, obj: SceneObject, push: PlannedPush, *, support: str,
            z_m: float) -> Scene:
    xy = obj.pose.xy + push.vector_m
    return moved_object(scene, obj.id, pose=Pose2D(float(xy[0]), float(xy[1]), obj.pose.yaw_rad),
                        support=support, z_m=z_m)


def _sketches(step: PlanStep, scene: Scene, obj: SceneObject, push: PlannedPush,
              result: Scene, what: str) -> Iterator[Sketch]:
    for index, yaw in enumerate(pusher_wrist_yaws_rad(push)):
        variant = (f"{what} {push.distance_m:.3f} m toward "
                   f"{math.degrees(push.direction_rad):+.0f}°, "
                   f"wrist {'natural' if index == 0 else 'turned'}")
        yield Sketch(action=step, variant=variant, steps=push_steps(scene, obj, push, yaw_rad=yaw),
                     result_scene=result, carried=None)


def _closest_direction(a: Polygon, b: Polygon) -> NDArray[np.float64]:
    """Unit direction from convex ``a`` to convex ``b`` along which they separate fastest."""
    if penetration_depth(a, b) > 0.0 or polygon_distance(a, b) < 1e-9:
        # Overlapping or touching: the separating-axis normal of least overlap, a to b.
        best, axis = math.inf, centroid(b) - centroid(a)
        for poly in (a, b):
            for i, p in enumerate(poly):
                edge = poly[(i + 1) % len(poly)] - p
                normal = np.array([-edge[1], edge[0]]) / float(np.hypot(*edge))
                pa, pb = a @ normal, b @ normal
                overlap = min(pa.max(), pb.max()) - max(pa.min(), pb.min())
                if overlap < best:
                    best, axis = overlap, normal
        toward = centroid(b) - centroid(a)
        return axis if float(axis @ toward) >= 0.0 else -axis
    best, vector = math.inf, centroid(b) - centroid(a)
    for first, second, sign in ((a, b, 1.0), (b, a, -1.0)):
        for v in first:
            for i, p in enumerate(second):
                q = second[(i + 1) % len(second)]
                pq = q - p
                t = min(1.0, max(0.0, float((v - p) @ pq) / float(pq @ pq)))
                d = p + t * pq - v
                if float(np.hypot(*d)) < best:
                    best, vector = float(np.hypot(*d)), sign * d
    return vector / float(np.hypot(*vector))


def _keep_out(grounding: Grounding, a: SceneObject, b: SceneObject) -> Polygon:
    """``a``'s footprint, or the region its push to a table edge sweeps when ``b`` blocks it."""
    path = grounding.push_paths.get(a.id)
    if path is not None and penetration_depth(path.swept_m, b.footprint) > 0.0:
        return np.asarray(path.swept_m)
    return np.asarray(a.footprint)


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


def _separating_distance(k_x: Polygon, k_y: Polygon, u: NDArray[np.float64], *,
                         gap_m: float) -> float | None:
    """The shortest push of ``k_y`` along ``u`` leaving ``gap_m`` to ``k_x``."""
    return first_clearing_distance_m(
        lambda d: polygon_distance(k_x, k_y + d * u) >= gap_m, MAX_PUSH_M)


def push_apart(step: PlanStep, scene: Scene, grounding: Grounding, *,
               params: SeparatingPushParams = DEFAULT_SEPARATING_PUSH_PARAMS,
               ) -> Iterator[Sketch | Rejection]:
    """Sketches for ``push-apart ?x ?y ...``: push ``?y`` until it is clear of ``?x``.

    Clear: the footprints are ``params.push_apart_gap_m`` apart, and, where one of them is a
    ruler whose push to a table edge the other blocks, the other is that far from the
    push's swept region. Directions: straight away from ``?x`` (the direction of the
    footprints' least distance) and turned by ±30° … 180°; each gets the shortest push
    that clears, and is kept when it passes :func:`plan_push`. Ranked by push length,
    turn and whether ``?y`` ends near a third object; each result scene is re-grounded
    and kept only if ``?x`` and ``?y`` no longer interfere. Up to
    ``MAX_PUSH_DIRECTIONS`` directions × 2 wrists. (The original pushes the target
    0.05 m, or the neighbour 0.10 m; here the length follows from the gap.)

    Then the same upright pushes of ``?x`` away from ``?y`` (the pusher may fit behind
    only one of them, e.g. a pen can be pushed over a ruler beside it while the ruler
    cannot be pushed from the pen's side; separating either clears the pair). When the
    upright pusher fits nowhere (typically two small objects lying side by side 1–2 cm
    apart), the tilted single-fingertip pushes of :func:`tilted_push_apart` follow,
    after any upright ones. When none is offered, a Rejection names what was in the way
    of each pushed object.
    """
    x = object_named(scene, step.args[0])
    y = object_named(scene, step.args[1])
    if y.support == HOLDER:
        raise InputError("step.args", f"{y.id} is in the holder; it cannot be pushed")
    pair = ("interferes", pddl_name(x.id), pddl_name(y.id))
    in_the_way: dict[tuple[str, str], None] = {}
    offered = False
    for pushed, other in ((y, x), (x, y)):
        if pushed.support == HOLDER:
            continue
        blocked: list[str] = []
        for sketch in _upright_pushes_apart(step, scene, grounding, pushed=pushed, other=other,
                                            pair=pair, params=params, blocked=blocked):
            offered = True
            yield sketch
        in_the_way.update(((pushed.id, b), None) for b in blocked if b not in (x.id, y.id))
    for sketch in tilted_push_apart(step, scene, grounding, params=params):
        offered = True
        yield sketch
    if not offered:
        ways = sorted(in_the_way)
        named = ", ".join(f"{b} (pushing {p})" for p, b in ways) or "nothing in particular"
        yield Rejection(action=step, in_the_way=tuple(ways),
                        reason=f"no push of {y.id} or {x.id} clears them; in the way: {named}")


def push_apart_from(step: PlanStep, scene: Scene, grounding: Grounding, *,
                    params: SeparatingPushParams = DEFAULT_SEPARATING_PUSH_PARAMS,
                    ) -> Iterator[Sketch | Rejection]:
    """Sketches for ``push-apart-from ?x ?y ...``: ``?y`` was found in the way of ``?x``.

    When ``?y`` has gone (into the holder, or onto something else that moved) or lies
    ``params.push_apart_gap_m`` clear of ``?x`` already, one sketch without steps; else
    the sketches of :func:`push_apart` for the pair.
    """
    x = object_named(scene, step.args[0])
    y = object_named(scene, step.args[1])
    gone = y.support == HOLDER or x.support == HOLDER
    if gone or polygon_distance(x.footprint, y.footprint) >= params.push_apart_gap_m:
        yield Sketch(action=step, variant=f"{y.id} is clear of {x.id} already: no push",
                     steps=(), result_scene=scene)
        return
    yield from push_apart(PlanStep("push-apart", (x.id.lower(), y.id.lower(), *step.args[2:])),
                          scene, grounding, params=params)


def _upright_pushes_apart(step: PlanStep, scene: Scene, grounding: Grounding, *,
                          pushed: SceneObject, other: SceneObject,
                          pair: tuple[str, ...], params: SeparatingPushParams,
                          blocked: list[str] | None = None) -> Iterator[Sketch]:
    """Upright pushes of ``pushed`` away from ``other`` (see :func:`push_apart`), best first."""
    k_other, k_pushed = _keep_out(grounding, other, pushed), _keep_out(grounding, pushed, other)
    away = _closest_direction(k_other, k_pushed)
    away_rad = math.atan2(away[1], away[0])
    disjoint = penetration_depth(other.footprint, pushed.footprint) == 0.0
    ignore = () if disjoint else (other.id,)
    ranked: list[tuple[float, PlannedPush]] = []
    for offset in DIRECTION_OFFSETS_RAD:
        direction = away_rad + offset
        distance = _separating_distance(k_other, k_pushed, _unit(direction),
                                            gap_m=params.push_apart_gap_m)
        if distance is None:
            continue
        push = plan_push(scene, pushed, direction_rad=direction, distance_m=distance,
                         support=pushed.support, neighbour=other.id, sweep_through=ignore,
                         blocked=blocked)
        if push is None:
            continue
        cost = distance + DEVIATION_COST_M_PER_RAD * abs(offset)
        ranked.append((cost + (CROWDING_COST_M if push.crowding else 0.0), push))
    ranked.sort(key=lambda item: item[0])
    offered = 0
    for _, push in ranked:
        if offered >= MAX_PUSH_DIRECTIONS:
            break
        result = _pushed(scene, pushed, push, support=pushed.support, z_m=pushed.z_m)
        if pair in ground(result).init:
            continue
        offered += 1
        yield from _sketches(step, scene, pushed, push, result,
                             f"push {pushed.id} away from {other.id}")


def tilted_push_apart(step: PlanStep, scene: Scene, grounding: Grounding, *,
                      params: SeparatingPushParams = DEFAULT_SEPARATING_PUSH_PARAMS,
                      ) -> Iterator[Sketch]:
    """Push-apart alternatives with a tilted single fingertip (:mod:`.tilted_push`).

    For two objects too close for the upright pusher: either object of the pair (``?y``
    first) is pushed lengthwise, along its long axis either way, until the footprints
    (or the keep-out regions of :func:`push_apart`) are ``params.push_apart_gap_m`` apart.
    Each push must pass :func:`object_push_outcome` and have a tilted pusher that
    passes :func:`desk_tamp.primitives.tilted_push.check_tilted_push`; its result
    scene, re-grounded, must no longer have the pair interfering. Ranked by push
    length (+ ``CROWDING_COST_M`` when the object ends near a third one); up to
    ``MAX_PUSH_DIRECTIONS`` pushes, ``MAX_TILTED_WRISTS`` pushers each.
    """
    x = object_named(scene, step.args[0])
    y = object_named(scene, step.args[1])
    pair = ("interferes", pddl_name(x.id), pddl_name(y.id))
    ranked: list[tuple[float, int, SceneObject, float, float]] = []
    for order, (pushed, other) in enumerate(((y, x), (x, y))):
        if pushed.support == HOLDER:
            continue
        k_other, k_pushed = _keep_out(grounding, other, pushed), _keep_out(grounding, pushed, other)
        for direction in (pushed.pose.yaw_rad, pushed.pose.yaw_rad + math.pi):
            distance = _separating_distance(k_other, k_pushed, _unit(direction),
                                            gap_m=params.push_apart_gap_m)
            if distance is None:
                continue
            crowding = object_push_outcome(scene, pushed, direction_rad=direction,
                                           distance_m=distance, support=pushed.support,
                                           neighbour=other.id)
            if crowding is None:
                continue
            cost = distance + (CROWDING_COST_M if crowding else 0.0)
            ranked.append((cost, order, pushed, direction, distance))
    ranked.sort(key=lambda item: item[:2])
    offered = 0
    for _, _, pushed, direction, distance in ranked:
        if offered >= MAX_PUSH_DIRECTIONS:
            return
        xy = pushed.pose.xy + distance * _unit(direction)
        result = moved_object(scene, pushed.id,
                              pose=Pose2D(float(xy[0]), float(xy[1]), pushed.pose.yaw_rad))
        if pair in ground(result).init:
            continue
        start_xy = pushed.pose.xy - 0.05 * _unit(direction)
        natural = natural_closing_yaw_rad(*start_xy)
        yaws = sorted((wrap_angle(direction - math.pi / 2), wrap_angle(direction + math.pi / 2)),
                      key=lambda yaw: abs(wrap_angle(yaw - natural)))
        pushers = plan_tilted_pushes(scene, pushed, direction_rad=direction,
                                     distance_m=distance, yaws_rad=yaws)
        if not pushers:
            continue
        offered += 1
        other = x if pushed is y else y
        for pusher in pushers[:MAX_TILTED_WRISTS]:
            variant = (f"tilted fingertip ({pusher.finger}, "
                       f"{math.degrees(pusher.tilt_rad):.0f}°) pushes {pushed.id} "
                       f"{distance:.3f} m lengthwise toward {math.degrees(direction):+.0f}°, "
                       f"clear of {other.id}")
            yield Sketch(action=step, variant=variant,
                         steps=tilted_push_steps(scene, pushed, pusher, distance_m=distance),
                         result_scene=result, carried=None)


def tilted_push_steps(scene: Scene, obj: SceneObject, pusher: TiltedPusher, *,
                      distance_m: float) -> tuple[Grip | MoveTo | MoveLinear, ...]:
    """Relax, go above the tilted pre-push pose, descend, push, lift: one tilted push.

    The fingers are relaxed (straight, as in the collision model): the single low
    fingertip does the pushing, the others stay clear of everything.
    """
    surfaces = (*scene.supports_chain(obj.id), *pusher.sheets)
    sliding = AllowedContacts.of(*((FINGERS, s) for s in surfaces))
    pushing = sliding | AllowedContacts.of((FINGERS, obj.id))
    return (
        Grip("relax", label="relax the fingers straight for a single-fingertip push"),
        MoveTo(translated(pusher.T_start, (0.0, 0.0, SHORT_APPROACH_HEIGHT_M)),
               label=f"above the tilted pre-push pose behind {obj.id}"),
        MoveLinear(pusher.T_start, label="down to pushing height", allowed=sliding),
        MoveLinear(pusher.T_end, label=f"push {obj.id} {distance_m:.3f} m with {pusher.finger}",
                   allowed=pushing),
        MoveLinear(translated(pusher.T_end, (0.0, 0.0, TILTED_RETREAT_HEIGHT_M)),
                   label="lift clear", allowed=pushing),
    )


def _rotated(u: NDArray[np.float64], turn_rad: float) -> NDArray[np.float64]:
    c, s = math.cos(turn_rad), math.sin(turn_rad)
    return np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])


def _slide_distance(sheets: list[SceneObject], ruler: SceneObject, u: NDArray[np.float64], *,
                    gap_m: float) -> float | None:
    """The shortest slide of ``ruler`` along ``u`` leaving it ``gap_m`` off every sheet of
    ``sheets`` (its paper, and what that paper lies on)."""
    footprint = np.asarray(ruler.footprint)
    return first_clearing_distance_m(
        lambda d: all(polygon_distance(s.footprint, footprint + d * u) >= gap_m
                      for s in sheets), MAX_SLIDE_M)


def _lands_clear(scene: Scene, ruler: SceneObject, push: PlannedPush,
                 sheets: list[SceneObject]) -> bool:
    """Whether a ruler slid off a raised stack sweeps, at table level, past nothing on
    the table (the push checks only the heights it starts at)."""
    if ruler.z_m <= scene.table.top_z_m + 1e-9 or len(sheets) < 2:
        return True
    swept = _sweep(ruler.footprint, push.vector_m)
    chain = {s.id for s in sheets}
    return not any(penetration_depth(swept, o.footprint) > 0.0 for o in scene.objects
                   if o.support == TABLE and o.id not in chain)


def slide_off_paper(step: PlanStep, scene: Scene, grounding: Grounding, *,
                    params: SeparatingPushParams = DEFAULT_SEPARATING_PUSH_PARAMS,
                    ) -> Iterator[Sketch]:
    """Sketches for ``slide-off-paper ?r ?p ...``: push ruler ``?r`` sideways off paper ``?p``.

    The ruler is pushed across its long side, toward the side where its later push to
    a table edge goes (``grounding.push_paths[?r].foot_xy_m``), until its footprint is
    ``params.slide_off_gap_m`` clear of the paper's, and of every sheet the paper lies
    on (a paper on a book: the ruler goes off the stack onto the table); the pusher
    meets the middle of the long side away from that destination (Algorithm 1's push
    point), fingertips half the ruler's height above the paper. The other side is the
    alternative when the first slide would leave the table, hit an object or break the
    later push. It ends on the table, its push path re-checked by grounding the result.
    Two wrists each.
    """
    ruler = object_named(scene, step.args[0])
    paper = object_named(scene, step.args[1])
    if ruler.support != paper.id:
        raise InputError("step.args", f"{ruler.id} rests on {ruler.support}, not on {paper.id}")
    sheets = [scene.get(s) for s in scene.supports_chain(ruler.id) if s not in (TABLE, HOLDER)]
    side = _unit(ruler.pose.yaw_rad + math.pi / 2)
    path = grounding.push_paths.get(ruler.id)
    origin = centroid(ruler.footprint)
    if path is not None:
        toward = 1.0 if float((np.asarray(path.foot_xy_m) - origin) @ side) >= 0.0 else -1.0
        directions = [toward * side, -toward * side]
    else:
        directions = sorted((side, -side),
                            key=lambda u: _slide_distance(
                                sheets, ruler, u, gap_m=params.slide_off_gap_m) or math.inf)
    # Wider alternatives when neither side works (the table edge or an object there, or
    # a slide that breaks the later push): 45° off each side, then along the ruler.
    along = _unit(ruler.pose.yaw_rad)
    directions += [_rotated(u, turn) for u in directions[:2] for turn in (math.pi / 4,
                                                                          -math.pi / 4)]
    directions += [along, -along]
    ranked: list[tuple[float, int, PlannedPush]] = []
    for index, u in enumerate(directions):
        distance = _slide_distance(sheets, ruler, u, gap_m=params.slide_off_gap_m)
        if distance is None:
            continue
        push = plan_push(scene, ruler, direction_rad=math.atan2(u[1], u[0]),
                         distance_m=distance, support=TABLE)
        if push is not None and _lands_clear(scene, ruler, push, sheets):
            ranked.append((CROWDING_COST_M if push.crowding else 0.0, index, push))
    name = pddl_name(ruler.id)
    usable = []
    for _, _, push in sorted(ranked, key=lambda item: item[:2]):
        result = _pushed(scene, ruler, push, support=TABLE, z_m=scene.table.top_z_m)
        if any(atom[:2] == ("push-ready", name) for atom in ground(result).init):
            usable.append((push, result))
    # Pressed and dragged first (the sheet stays put, :mod:`.drag_slide`), then pushed.
    across = (wrap_angle(ruler.pose.yaw_rad + math.pi / 2),
              wrap_angle(ruler.pose.yaw_rad - math.pi / 2))
    natural = natural_closing_yaw_rad(ruler.pose.x_m, ruler.pose.y_m)
    wrists = sorted(across, key=lambda yaw: abs(wrap_angle(yaw - natural)))
    for push, result in usable:
        vector = (float(push.vector_m[0]), float(push.vector_m[1]))
        for index, yaw in enumerate(wrists):
            yield Sketch(action=step,
                         variant=(f"press and drag {ruler.id} off {paper.id} "
                                  f"{push.distance_m:.3f} m toward "
                                  f"{math.degrees(push.direction_rad):+.0f}°, wrist "
                                  f"{'natural' if index == 0 else 'turned'}"),
                         steps=drag_steps(scene, ruler, vector_xy_m=vector, yaw_rad=yaw),
                         result_scene=result, carried=None)
    for push, result in usable:
        yield from _sketches(step, scene, ruler, push, result, f"slide {ruler.id} off {paper.id}")
