"""Push-grasp (the paper's Algorithm 1): push a ruler over an edge, pinch the overhang, lift.

Two PDDL actions share it: ``push-grasp-table-edge ?r ?o1 ?o2`` (S is the table; the
grounding already chose the edge, ``grounding.push_paths[ruler]``) and
``push-grasp-book-edge ?r ?b`` (S is the book the ruler lies on). The pose geometry is
in :mod:`desk_tamp.primitives.algorithm1`; this module turns it into sketch steps:

1. splay the fingers (open): the open rear fingertip is the pusher;
2. free motion above the push start, straight down onto S behind the ruler's far long
   edge, push towards the edge until the ruler overhangs it, back off upwards;
3. free motion above the edge, straight down astride it (outer fingers below the
   surface top, inner ones on top of the ruler), close, lift 0.25 m;
4. the shared holder placement.

Alternatives, best first: the edges (for the table the grounding's edge, then the other
clear edges within 45° of the ruler, nearest first; for a book both edges PushDirection
allows, nearest first), each with Algorithm 1's wrist and the wrist turned 180° (the
gripper is symmetric), each with the paper's vertical lift and a lift pulled back over
the surface (a vertical 0.25 m lift at a far edge leaves the arm's reach); the holder
yaws go round-robin over these; at most ``MAX_SKETCHES``.

Not covered: a grounding push path marked ``lengthwise`` (the ruler pushed end first, a
fallback beyond the paper) yields no sketch for that edge: the ruler would be held by
its end, across the TCP's y axis, which ``holder_place_steps`` does not handle.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.errors import DeskTampError
from desk_tamp.geometry import centroid, wrap_angle
from desk_tamp.primitives.algorithm1 import (
    PushGraspPoses,
    book_edge_indices,
    lowest_fingertip_z_m,
    push_grasp_poses,
)
from desk_tamp.primitives.base import (
    Grip,
    MoveLinear,
    MoveTo,
    Sketch,
    SketchStep,
    object_named,
    translated,
)
from desk_tamp.primitives.holder_place import holder_place_steps, in_holder
from desk_tamp.scene.model import TABLE, Category, Kind, Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.push_paths import push_paths

APPROACH_M = 0.10
"""Free motions end this far above the pose they lead to (the paper's 0.10 m approach)."""
RETREAT_UP_M = 0.05
"""After the push the hand rises this far ..."""
RETREAT_BACK_M = 0.01
"""... and backs off this far from the ruler."""
MAX_SKETCHES = 8
"""At most this many alternatives per action."""
LIFT_CLEAR_M = 0.03
"""Ours: the pulled-back lift first rises this far, so the outer fingers clear the edge ..."""
LIFT_PULL_M = 0.20
"""... then rises the rest of the 0.25 m lift while moving this far back over the surface
(for far edges, where a vertical lift leaves the arm's reach)."""
HOLDER_YAW_OFFSETS_RAD = tuple(math.radians(a) for a in (60.0, -60.0, 90.0))
"""Holder closing yaws tried, relative to the fingers pointing away from the robot base
(the contact grasp's first three)."""
FLOOR_TOUCH_M = 0.01
"""A collision-model fingertip this close to a floor below S counts as touching it (the
straight fingers dip through a thin book where the splayed ones stay on its top; the
collision world also inflates the robot by a few millimetres)."""
FINGERS = "finger_*"


class PushGraspError(DeskTampError):
    """A push-grasp step names objects the scene does not have, or not a ruler on the book."""


def push_grasp_table_edge(step: PlanStep, scene: Scene, grounding: Grounding) -> Iterator[Sketch]:
    """Sketches for ``push-grasp-table-edge ?r ?o1 ?o2``: S is the table.

    The grounding's edge (``grounding.push_paths[ruler]``) comes first, then the other
    table edges within 45° of the ruler that are reachable and clear, nearest first. The
    grounding's edge is used as chosen; the other edges are judged on ``scene`` as given.
    """
    ruler = _ruler(scene, step.args[0])
    edges: list[int] = []
    chosen = grounding.push_paths.get(ruler.id)
    if chosen is not None:
        edges.append(chosen.edge_index)
    for path in push_paths(scene, ruler):
        clear = not (path.holder_blocks or path.sheet_blockers or path.small_blockers
                     or path.rigid_blockers)
        if path.reachable and clear and not path.lengthwise and path.edge_index not in edges:
            edges.append(path.edge_index)
    yield from _sketches(step, scene, ruler, surface_id=TABLE, surface_m=scene.table.outline_m,
                         edges=edges, floor_z_m=-math.inf, floor_id=None)


def push_grasp_book_edge(step: PlanStep, scene: Scene, grounding: Grounding) -> Iterator[Sketch]:
    """Sketches for ``push-grasp-book-edge ?r ?b``: S is the book the ruler lies on.

    The book edges PushDirection allows (its long edges when the ruler is within 45° of
    the book's yaw, else its short ones), nearest to the ruler first. ``grounding`` is
    not needed (the book's edges are fixed by the geometry).
    """
    del grounding
    ruler = _ruler(scene, step.args[0])
    book = object_named(scene, step.args[1])
    if book.kind is not Kind.BOOK or ruler.support != book.id:
        raise PushGraspError(f"{step}: {ruler.id!r} does not lie on a book {book.id!r} "
                             f"(it rests on {ruler.support!r})")
    edges = book_edge_indices(book_m=book.footprint, book_yaw_rad=book.pose.yaw_rad,
                              obj_yaw_rad=ruler.pose.yaw_rad,
                              position_xy_m=centroid(ruler.footprint))
    yield from _sketches(step, scene, ruler, surface_id=book.id, surface_m=book.footprint,
                         edges=edges, floor_z_m=book.z_m, floor_id=book.support)


def _ruler(scene: Scene, name: str) -> SceneObject:
    obj = object_named(scene, name)
    if obj.category is not Category.RIGID:
        raise PushGraspError(f"{obj.id!r} is a {obj.kind}, not a ruler or triangle ruler")
    return obj


def holder_yaw_rad(scene: Scene, offset_rad: float = 0.0) -> float:
    """Closing yaw over the holder with the pitched fingers pointing away from the base (rad).

    ``holder_place_steps`` pitches the TCP 90° about its y axis, so the fingers point
    along the top-down TCP's x axis, at closing yaw + 90°; ``offset_rad`` turns it.
    """
    h = scene.holder
    return wrap_angle(math.atan2(h.y_m, h.x_m) - 0.5 * math.pi + offset_rad)


def _sketches(step: PlanStep, scene: Scene, ruler: SceneObject, *, surface_id: str,
              surface_m: np.ndarray, edges: list[int], floor_z_m: float,
              floor_id: str | None) -> Iterator[Sketch]:
    poses: list[tuple[str, PushGraspPoses]] = []
    for k in edges:
        for flip in (False, True):
            found = push_grasp_poses(footprint_xy_m=ruler.footprint,
                                     obj_yaw_rad=ruler.pose.yaw_rad, obj_z_m=ruler.z_m,
                                     surface_m=surface_m, edge_index=k, floor_z_m=floor_z_m,
                                     flip=flip)
            if found is not None:
                wrist = "wrist turned 180°" if flip else "Algorithm 1's wrist"
                poses.append((f"edge {k} of {surface_id}, {wrist}", found))
    combos = [(label, p, pull) for label, p in poses for pull in (False, True)]
    # Holder yaws round-robin over the combinations, so that early alternatives vary both.
    n = len(HOLDER_YAW_OFFSETS_RAD)
    order = [(*combo, HOLDER_YAW_OFFSETS_RAD[(i + shift) % n])
             for shift in range(n) for i, combo in enumerate(combos)]
    result = in_holder(scene, ruler)
    for label, p, pull, off in order[:MAX_SKETCHES]:
        yaw = holder_yaw_rad(scene, off)
        steps = _steps(scene, ruler, p, surface_id=surface_id, floor_z_m=floor_z_m,
                       floor_id=floor_id, holder_yaw_rad=yaw, pull=pull)
        lift = "lift pulled back" if pull else "vertical lift"
        yield Sketch(action=step,
                     variant=f"{label}, {lift}, holder yaw {math.degrees(yaw):+.0f}°",
                     steps=steps, result_scene=result, carried=ruler.id)


def _steps(scene: Scene, ruler: SceneObject, p: PushGraspPoses, *, surface_id: str,
           floor_z_m: float, floor_id: str | None, holder_yaw_rad: float, pull: bool
           ) -> tuple[SketchStep, ...]:
    on_ruler = (FINGERS, ruler.id)
    on_surface = (FINGERS, surface_id)
    # The collision model's fingers are straight; where they dip through a thin book to
    # the floor below, that contact is declared too.
    floor = [(FINGERS, floor_id)] if floor_id is not None and min(
        lowest_fingertip_z_m(p.push_start), lowest_fingertip_z_m(p.push_end)
    ) < floor_z_m + FLOOR_TOUCH_M else []
    push = AllowedContacts.of(on_ruler, on_surface, *floor)
    grasp_floor = [(FINGERS, floor_id)] if floor_id is not None else []
    grasp = AllowedContacts.of(on_ruler, on_surface, *grasp_floor)
    # The lift starts with the inner fingertips resting on S.
    lift = AllowedContacts.of(on_ruler, on_surface)
    up = [0.0, 0.0, APPROACH_M]
    back = -RETREAT_BACK_M * p.push_dir_xy
    retreat = translated(p.push_end, [back[0], back[1], RETREAT_UP_M])
    return (
        Grip("open", label="splay the fingers: the open rear fingertip pushes"),
        MoveTo(translated(p.push_start, up), label="above the push start"),
        MoveLinear(p.push_start, label="fingertip down behind the ruler's far edge",
                   allowed=push),
        MoveLinear(p.push_end, label=f"push the ruler {p.ruler_shift_m:.3f} m over the edge",
                   allowed=push),
        MoveLinear(retreat, label="back off the pushed ruler", allowed=push),
        MoveTo(translated(p.grasp, up), label="above the edge, astride the overhang"),
        MoveLinear(p.grasp, label="down astride the edge, outer fingers below the top",
                   allowed=grasp),
        Grip("close", label="pinch the overhanging ruler"),
        *_lift_steps(p, lift, pull=pull),
        *holder_place_steps(scene, ruler, yaw_rad=holder_yaw_rad),
    )


def lift_poses(p: PushGraspPoses, *, pull: bool) -> tuple[np.ndarray, ...]:
    """The lift's TCP poses after the grasp: Algorithm 1's vertical 0.25 m, or pulled back.

    The pulled lift rises ``LIFT_CLEAR_M`` first, then goes on to 0.25 m above the grasp
    while moving ``LIFT_PULL_M`` back over the surface, away from the edge.
    """
    if not pull:
        return (p.lift,)
    d = -LIFT_PULL_M * p.push_dir_xy
    return (translated(p.grasp, [0.0, 0.0, LIFT_CLEAR_M]),
            translated(p.lift, [d[0], d[1], 0.0]))


def _lift_steps(p: PushGraspPoses, allowed: AllowedContacts, *,
                pull: bool) -> tuple[MoveLinear, ...]:
    poses = lift_poses(p, pull=pull)
    labels = ("lift the ruler",) if len(poses) == 1 else (
        "lift the ruler clear of the edge", "lift the ruler, pulling it back over the surface")
    return tuple(MoveLinear(T, label=label, allowed=allowed)
                 for T, label in zip(poses, labels, strict=True))
