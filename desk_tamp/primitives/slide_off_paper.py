"""The ``slide-off-paper`` action: push a ruler off the sheet it lies on with the upright
pusher of :mod:`desk_tamp.primitives.push_model`."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import ActionArgsError
from desk_tamp.geometry import (
    centroid,
    penetration_depth,
    polygon_distance,
    wrap_angle,
)
from desk_tamp.primitives.base import (
    Rejection,
    Sketch,
    object_named,
)
from desk_tamp.primitives.contact_grasp import natural_closing_yaw_rad
from desk_tamp.primitives.drag_slide import drag_steps
from desk_tamp.primitives.push_model import (
    CROWDING_COST_M,
    DEFAULT_SEPARATING_PUSH_PARAMS,
    NoPush,
    NoPushCause,
    PlannedPush,
    SeparatingPushParams,
    check_push,
    first_clearing_distance_m,
    push_sketches,
    pushed_scene,
    swept_polygon,
    unit,
)
from desk_tamp.scene.model import HOLDER, TABLE, Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding, ground
from desk_tamp.symbolic.names import pddl_name
from desk_tamp.symbolic.planner import PlanStep

MAX_SLIDE_M = 0.35
"""Longest slide off a paper considered."""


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
    swept = swept_polygon(ruler.footprint, push.vector_m)
    chain = {s.id for s in sheets}
    return not any(penetration_depth(swept, o.footprint) > 0.0 for o in scene.objects
                   if o.support == TABLE and o.id not in chain)


def slide_off_paper(step: PlanStep, scene: Scene, grounding: Grounding, *,
                    params: SeparatingPushParams = DEFAULT_SEPARATING_PUSH_PARAMS,
                    ) -> Iterator[Sketch | Rejection]:
    """Sketches for ``slide-off-paper ?r ?p ...``: push ruler ``?r`` sideways off paper ``?p``.

    The ruler is pushed across its long side, toward the side where its later push to
    a table edge goes (``grounding.push_paths[?r].foot_xy_m``), until its footprint is
    ``params.slide_off_gap_m`` clear of the paper's, and of every sheet the paper lies
    on (a paper on a book: the ruler goes off the stack onto the table); the pusher
    meets the middle of the long side away from that destination (Algorithm 1's push
    point), fingertips half the ruler's height above the paper. The other side is the
    alternative when the first slide would leave the table, hit an object or break the
    later push. It ends on the table, its push path re-checked by grounding the result.
    Two wrists each. When no direction is usable, one Rejection counts why.
    """
    ruler = object_named(scene, step.args[0])
    paper = object_named(scene, step.args[1])
    if ruler.support != paper.id:
        raise ActionArgsError("step.args",
                              f"{ruler.id} rests on {ruler.support}, not on {paper.id}")
    sheets = [scene.get(s) for s in scene.supports_chain(ruler.id) if s not in (TABLE, HOLDER)]
    side = unit(ruler.pose.yaw_rad + math.pi / 2)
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
    along = unit(ruler.pose.yaw_rad)
    directions += [_rotated(u, turn) for u in directions[:2] for turn in (math.pi / 4,
                                                                          -math.pi / 4)]
    directions += [along, -along]
    ranked: list[tuple[float, int, PlannedPush]] = []
    no_distance = lands_on = 0
    causes: Counter[NoPushCause] = Counter()
    blocked: list[str] = []
    for index, u in enumerate(directions):
        distance = _slide_distance(sheets, ruler, u, gap_m=params.slide_off_gap_m)
        if distance is None:
            no_distance += 1
            continue
        push = check_push(scene, ruler, direction_rad=math.atan2(u[1], u[0]),
                          distance_m=distance, support=TABLE)
        if isinstance(push, NoPush):
            causes[push.cause] += 1
            blocked.extend(push.blocked)
        elif _lands_clear(scene, ruler, push, sheets):
            ranked.append((CROWDING_COST_M if push.crowding else 0.0, index, push))
        else:
            lands_on += 1
    name = pddl_name(ruler.id)
    usable = []
    for _, _, push in sorted(ranked, key=lambda item: item[:2]):
        result = pushed_scene(scene, ruler, push, support=TABLE, z_m=scene.table.top_z_m)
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
        yield from push_sketches(step, scene, ruler, push, result,
                                 f"slide {ruler.id} off {paper.id}")
    if not usable:
        refused = [f"{causes[c]} {c.value}" for c in NoPushCause if causes[c]]
        if lands_on:
            refused.append(f"{lands_on} sweeping into an object on the table")
        yield Rejection(action=step, reason=(
            f"no slide of {ruler.id} off {paper.id} in {len(directions)} directions: "
            f"{no_distance} never clear the sheets, "
            f"{sum(causes.values()) + lands_on} refused by the push checks"
            + (f" ({', '.join(refused)}"
               + (f"; in the way: {', '.join(sorted(set(blocked)))}" if blocked else "")
               + ")" if refused else "")
            + f", {len(ranked)} break its later push to a table edge"))
