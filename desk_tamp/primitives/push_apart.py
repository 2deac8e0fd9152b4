"""The ``push-apart`` and ``push-apart-from`` actions: push one object clear of another.

The upright pusher (:mod:`desk_tamp.primitives.push_model`) is 46 mm square, so it never
fits between two objects less than 4 cm apart (the pairs a push-apart separates) unless
the neighbour is low enough to pass over (a ruler). Push-apart then turns the push (the
pusher comes in from an end or a corner), and after those it offers lengthwise pushes
by a tilted single fingertip (:mod:`desk_tamp.primitives.tilted_push`); see
:func:`push_apart` and :func:`tilted_push_apart`.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterator
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.errors import ActionArgsError
from desk_tamp.geometry import (
    Polygon,
    Pose2D,
    centroid,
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
    translated,
)
from desk_tamp.primitives.contact_grasp import FINGERS, natural_closing_yaw_rad
from desk_tamp.primitives.push_model import (
    CROWDING_COST_M,
    DEFAULT_SEPARATING_PUSH_PARAMS,
    NoPush,
    NoPushCause,
    PlannedPush,
    SeparatingPushParams,
    check_push,
    first_clearing_distance_m,
    object_push_outcome,
    push_sketches,
    pushed_scene,
    unit,
)
from desk_tamp.primitives.tilted_push import RETREAT_HEIGHT_M as TILTED_RETREAT_HEIGHT_M
from desk_tamp.primitives.tilted_push import (
    TiltedPusher,
    TiltedPushHit,
    TiltTooLow,
    plan_tilted_pushes,
)
from desk_tamp.scene.model import HOLDER, Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding, ground
from desk_tamp.symbolic.names import pddl_name
from desk_tamp.symbolic.planner import PlanStep

MAX_PUSH_M = 0.20
"""Longest push-apart considered."""
DIRECTION_OFFSETS_RAD = tuple(math.radians(a) for a in
                              (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180))
"""Push-apart directions tried, relative to the direction straight away from the neighbour."""
DEVIATION_COST_M_PER_RAD = 0.05
"""Ranking: each radian away from the straight-away direction counts as this much more push."""
MAX_PUSH_DIRECTIONS = 4
"""At most this many directions are offered (two wrists each)."""
MAX_TILTED_WRISTS = 2
"""At most this many tilted pushers (wrist, roll side) per tilted push."""


class PushApartSkip(StrEnum):
    """Why push-apart drops a push direction besides the push checks (:class:`NoPush`)."""

    NEVER_CLEARS = f"never clear within {MAX_PUSH_M:.2f} m"
    """No push up to ``MAX_PUSH_M`` along the direction leaves the gap."""
    STILL_INTERFERES = "leave the pair interfering"
    """The pushed scene, re-grounded, still has the pair interfering."""


UprightRefusal = NoPush | PushApartSkip
"""Why an upright push-apart direction was not offered."""
TiltedRefusal = NoPush | PushApartSkip | TiltedPushHit | TiltTooLow
"""Why a tilted push-apart alternative was not offered: the lengthwise push itself is unfit
(:class:`NoPush`, :class:`PushApartSkip`), a tilted pusher would meet something
(:class:`TiltedPushHit`), or the object is too low for a tilted fingertip
(:class:`TiltTooLow`)."""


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
    that clears, and is kept when it passes :func:`check_push`. Ranked by push length,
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
        raise ActionArgsError("step.args", f"{y.id} is in the holder; it cannot be pushed")
    pair = ("interferes", pddl_name(x.id), pddl_name(y.id))
    in_the_way: dict[tuple[str, str], None] = {}
    upright_unfit: list[UprightRefusal] = []
    offered = False
    for pushed, other in ((y, x), (x, y)):
        if pushed.support == HOLDER:
            continue
        unfit: list[UprightRefusal] = []
        for sketch in _upright_pushes_apart(step, scene, grounding, pushed=pushed, other=other,
                                            pair=pair, params=params, unfit=unfit):
            offered = True
            yield sketch
        in_the_way.update(((pushed.id, b), None) for n in unfit if isinstance(n, NoPush)
                          for b in n.blocked if b not in (x.id, y.id))
        upright_unfit += unfit
    tilted_unfit: list[TiltedRefusal] = []
    for sketch in tilted_push_apart(step, scene, grounding, params=params, unfit=tilted_unfit):
        offered = True
        yield sketch
    if not offered:
        ways = sorted(in_the_way)
        named = ", ".join(f"{b} (pushing {p})" for p, b in ways) or "nothing in particular"
        yield Rejection(action=step, in_the_way=tuple(ways),
                        reason=f"no push of {y.id} or {x.id} clears them; in the way: {named}"
                        + _refusals_text(upright_unfit, tilted_unfit))


def _counted(refusals: list[UprightRefusal] | list[TiltedRefusal]) -> str:
    """The push refusals among ``refusals``, counted by cause in their enums' order."""
    found = Counter(r.cause if isinstance(r, NoPush) else r for r in refusals
                    if isinstance(r, NoPush | PushApartSkip))
    return ", ".join(f"{found[c]} {c.value}" for c in (*NoPushCause, *PushApartSkip)
                     if found[c])


def _refusals_text(upright: list[UprightRefusal], tilted: list[TiltedRefusal]) -> str:
    """The refusals of :func:`push_apart`'s rejection, counted by cause ("" when none)."""
    refused = _counted(upright)
    tilted_pushes = _counted(tilted)
    met = Counter(r.obstacle for r in tilted if isinstance(r, TiltedPushHit))
    pushers = ", ".join(f"{met[o]} meeting {o}" for o in sorted(met))
    low = sorted({(r.obj_id, r.height_m) for r in tilted if isinstance(r, TiltTooLow)})
    too_low = ", ".join(f"{o} ({h * 1000:.0f} mm high)" for o, h in low)
    return ((f" (upright pushes refused: {refused})" if refused else "")
            + (f" (tilted pushes refused: {tilted_pushes})" if tilted_pushes else "")
            + (f" (tilted pushers refused: {pushers})" if pushers else "")
            + (f" (too low for a tilted fingertip: {too_low})" if too_low else ""))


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
    pair = (pddl_name(x.id), pddl_name(y.id))
    yield from push_apart(PlanStep("push-apart", (*pair, *step.args[2:])), scene, grounding,
                          params=params)


def _upright_pushes_apart(step: PlanStep, scene: Scene, grounding: Grounding, *,
                          pushed: SceneObject, other: SceneObject,
                          pair: tuple[str, ...], params: SeparatingPushParams,
                          unfit: list[UprightRefusal] | None = None) -> Iterator[Sketch]:
    """Upright pushes of ``pushed`` away from ``other`` (see :func:`push_apart`), best first;
    why each unfit one is unfit is added to ``unfit`` (when given)."""
    k_other, k_pushed = _keep_out(grounding, other, pushed), _keep_out(grounding, pushed, other)
    away = _closest_direction(k_other, k_pushed)
    away_rad = math.atan2(away[1], away[0])
    disjoint = penetration_depth(other.footprint, pushed.footprint) == 0.0
    ignore = () if disjoint else (other.id,)
    ranked: list[tuple[float, PlannedPush]] = []
    for offset in DIRECTION_OFFSETS_RAD:
        direction = away_rad + offset
        distance = _separating_distance(k_other, k_pushed, unit(direction),
                                            gap_m=params.push_apart_gap_m)
        if distance is None:
            if unfit is not None:
                unfit.append(PushApartSkip.NEVER_CLEARS)
            continue
        push = check_push(scene, pushed, direction_rad=direction, distance_m=distance,
                          support=pushed.support, neighbour=other.id, sweep_through=ignore)
        if isinstance(push, NoPush):
            if unfit is not None:
                unfit.append(push)
            continue
        cost = distance + DEVIATION_COST_M_PER_RAD * abs(offset)
        ranked.append((cost + (CROWDING_COST_M if push.crowding else 0.0), push))
    ranked.sort(key=lambda item: item[0])
    offered = 0
    for _, push in ranked:
        if offered >= MAX_PUSH_DIRECTIONS:
            break
        result = pushed_scene(scene, pushed, push, support=pushed.support, z_m=pushed.z_m)
        if pair in ground(result).init:
            if unfit is not None:
                unfit.append(PushApartSkip.STILL_INTERFERES)
            continue
        offered += 1
        yield from push_sketches(step, scene, pushed, push, result,
                             f"push {pushed.id} away from {other.id}")


def tilted_push_apart(step: PlanStep, scene: Scene, grounding: Grounding, *,
                      params: SeparatingPushParams = DEFAULT_SEPARATING_PUSH_PARAMS,
                      unfit: list[TiltedRefusal] | None = None) -> Iterator[Sketch]:
    """Push-apart alternatives with a tilted single fingertip (:mod:`.tilted_push`).

    For two objects too close for the upright pusher: either object of the pair (``?y``
    first) is pushed lengthwise, along its long axis either way, until the footprints
    (or the keep-out regions of :func:`push_apart`) are ``params.push_apart_gap_m`` apart.
    Each push must pass :func:`object_push_outcome` and have a tilted pusher that
    passes :func:`desk_tamp.primitives.tilted_push.check_tilted_push`; its result
    scene, re-grounded, must no longer have the pair interfering. Ranked by push
    length (+ ``CROWDING_COST_M`` when the object ends near a third one); up to
    ``MAX_PUSH_DIRECTIONS`` pushes, ``MAX_TILTED_WRISTS`` pushers each. Why each
    refused push or pusher is unfit (:data:`TiltedRefusal`) is added to ``unfit`` (when
    given).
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
            distance = _separating_distance(k_other, k_pushed, unit(direction),
                                            gap_m=params.push_apart_gap_m)
            if distance is None:
                if unfit is not None:
                    unfit.append(PushApartSkip.NEVER_CLEARS)
                continue
            crowding = object_push_outcome(scene, pushed, direction_rad=direction,
                                           distance_m=distance, support=pushed.support,
                                           neighbour=other.id)
            if isinstance(crowding, NoPush):
                if unfit is not None:
                    unfit.append(crowding)
                continue
            cost = distance + (CROWDING_COST_M if crowding else 0.0)
            ranked.append((cost, order, pushed, direction, distance))
    ranked.sort(key=lambda item: item[:2])
    offered = 0
    for _, _, pushed, direction, distance in ranked:
        if offered >= MAX_PUSH_DIRECTIONS:
            return
        xy = pushed.pose.xy + distance * unit(direction)
        result = moved_object(scene, pushed.id,
                              pose=Pose2D(float(xy[0]), float(xy[1]), pushed.pose.yaw_rad))
        if pair in ground(result).init:
            if unfit is not None:
                unfit.append(PushApartSkip.STILL_INTERFERES)
            continue
        start_xy = pushed.pose.xy - 0.05 * unit(direction)
        natural = natural_closing_yaw_rad(*start_xy)
        yaws = sorted((wrap_angle(direction - math.pi / 2), wrap_angle(direction + math.pi / 2)),
                      key=lambda yaw: abs(wrap_angle(yaw - natural)))
        hits: list[TiltedPushHit | TiltTooLow] = []
        pushers = plan_tilted_pushes(scene, pushed, direction_rad=direction,
                                     distance_m=distance, yaws_rad=yaws, unfit=hits)
        if unfit is not None:
            unfit.extend(hits)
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
