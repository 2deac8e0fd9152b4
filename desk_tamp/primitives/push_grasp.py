"""Push-grasp (the paper's Algorithm 1): push a ruler over an edge, pinch the overhang, lift.

Two PDDL actions share it: ``push-grasp-table-edge ?r ?o1 ?o2`` (S is the table; the
grounding already chose the edge, ``grounding.push_paths[ruler]``) and
``push-grasp-book-edge ?r ?b`` (S is the book the ruler lies on). The pose geometry is
in :mod:`desk_tamp.primitives.push_grasp_poses`; this module turns it into sketch steps:

1. splay the fingers (open): the open rear fingertip is the pusher (a triangle: straight
   fingers, the rear fingertip pair pushes; see :mod:`push_grasp_poses`);
2. free motion above the push start, straight down onto S behind the ruler's far long
   edge, push towards the edge until the ruler overhangs it, back off upwards;
3. free motion above the edge, straight down astride it (outer fingers below the
   surface top, inner ones on top of the ruler), close, lift 0.25 m;
4. ours: the holder placement for a ruler held by its edge (:func:`ruler_holder_steps`):
   the shared ``holder_place_steps`` assumes the long side along the TCP's x with the
   object held across its width, but the pinched ruler hangs from its edge; stood
   upright at the cup's centre it tipped over and went through the cup wall (C421).

Triangles (ours): first pinched near a corner by one finger pair and lowered hanging,
corner first, into the holder without the pitch (:mod:`triangle_hang`; pitched 90° the
pinched triangle swung about the pinch onto the rim, 0/12 in the rulers study); the
placement above follows as the fallback.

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
from desk_tamp.errors import PrimitiveError
from desk_tamp.geometry import as_ccw, centroid, wrap_angle
from desk_tamp.primitives.base import (
    PAPER_APPROACH_HEIGHT_M,
    Grip,
    MoveLinear,
    MoveTo,
    Rejection,
    Sketch,
    SketchStep,
    object_named,
    rotate_about_tcp_axis,
    top_down,
    translated,
)
from desk_tamp.primitives.contact_grasp import FINGERS, HOLDER_YAW_OFFSETS_RAD
from desk_tamp.primitives.holder_place import (
    CLEAR_ENOUGH_M,
    ENTRY_CLEARANCE_M,
    RIM_CLEARANCE_M,
    approach_dir_xy,
    entry_floor_z_m,
    holder_clearance_m,
    in_holder,
    rim_z_m,
    withdraw_tcp_z_m,
)
from desk_tamp.primitives.push_grasp_poses import (
    PushGraspParams,
    PushGraspPoses,
    book_edge_indices,
    lowest_fingertip_z_m,
    push_grasp_poses,
    pushed_footprint_m,
)
from desk_tamp.primitives.triangle_hang import (
    DEEP_HANG_M,
    MAX_FOLD_TWIST_RAD,
    Hang,
    NoHang,
    hang_holder_steps,
    hang_release_tcp,
    pinch_shifts_m,
    predict_hang,
    rotation_about_z,
)
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.scene.model import (
    CUP_FLOOR_M,
    CUP_WALL_M,
    HOLDER,
    TABLE,
    Category,
    Kind,
    Scene,
    SceneObject,
)
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.push_paths import push_paths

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
FLOOR_TOUCH_M = 0.01
"""A collision-model fingertip this close to a floor below S counts as touching it (the
straight fingers dip through a thin book where the splayed ones stay on its top; the
collision world also inflates the robot by a few millimetres)."""
HELD_EDGE_BEYOND_TCP_M = 0.006
"""Measured (C421, seed 0): the pinched ruler hangs from its edge, its width along the TCP's
z axis; its free long edge reaches this far past the TCP plane (the rest of its width lies
between the fingers, towards the hand)."""
FOOT_WALL_GAP_M = 0.005
"""At release the ruler's lower end is at least this far inside the cup wall ..."""
FOOT_FLOOR_GAP_M = 0.005
"""... and its lowest corner this far above the cup floor (it drops the rest)."""
FAR_RIM_GAP_M = 0.004
"""The leaning ruler's face passes this far inside the far rim while it goes in."""
HAND_RIM_GAP_M = RIM_CLEARANCE_M
"""At release the lowest pitched finger is at least this far above the rim (the shared
holder placement's clearance)."""
RELEASE_LEAN_RAD = math.radians(10.0)
"""Ours: the ruler is released leaning at most this far from the vertical, its centre of
mass over the cup; it then falls onto the far rim and rests there (measured: 10/10
straight rulers in a closed cup). Released at the rest lean (~46°, ``holder_lean_rad``)
its centre lay past the far rim and it jammed outside the cup (2/6)."""
ENTRY_M = ENTRY_CLEARANCE_M
"""Free motion over the holder ends with the ruler's lowest point this far above the rim."""
WITHDRAW_M = SOFT_GRIPPER.finger_length_m + 0.02
"""After the release the hand backs off this far along its fingers, out of the cup."""


HANG_YAW_TURNS_RAD = tuple(math.radians(a) for a in (0.0, 90.0, -90.0))
"""A hanging triangle is carried to the holder with the hand turned by these about the
vertical from its lift orientation (the pendulum stays balanced; the turns let the
refiner avoid awkward wrist motions)."""

DEFAULT_PUSH_GRASP_PARAMS = PushGraspParams()
"""Algorithm 1's parameters as the paper's code has them."""


class PushGraspError(PrimitiveError):
    """A push-grasp step names objects the scene does not have, or not a ruler on the book."""


def push_grasp_table_edge(step: PlanStep, scene: Scene, grounding: Grounding, *,
                          params: PushGraspParams = DEFAULT_PUSH_GRASP_PARAMS
                          ) -> Iterator[Sketch | Rejection]:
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
                         edges=edges, floor_z_m=-math.inf, floor_id=None, params=params,
                         no_edge="no table edge is reachable, clear of objects and across it")


def push_grasp_book_edge(step: PlanStep, scene: Scene, grounding: Grounding, *,
                         params: PushGraspParams = DEFAULT_PUSH_GRASP_PARAMS
                         ) -> Iterator[Sketch | Rejection]:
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
                         edges=edges, floor_z_m=book.z_m, floor_id=book.support,
                         params=params, no_edge="PushDirection allows no edge of the book")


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
              floor_id: str | None, params: PushGraspParams, no_edge: str
              ) -> Iterator[Sketch | Rejection]:
    """The ranked sketches over ``edges`` of ``surface_m``; a Rejection when none has poses
    (``no_edge`` says why when ``edges`` is empty)."""
    result = in_holder(scene, ruler)
    hanging: list[tuple[int, str, tuple[SketchStep, ...], str]] = []
    unusable: dict[str, None] = {}  # each NoPoses (and NoHang) reason, in order, once
    if len(ruler.footprint) == 3:
        hanging = _hanging_triangle_sketches(
            scene, ruler, surface_id=surface_id, surface_m=surface_m, edges=edges,
            floor_z_m=floor_z_m, floor_id=floor_id, params=params, unusable=unusable)
    poses: list[tuple[int, str, PushGraspPoses]] = []
    for k in edges:
        for flip in (False, True):
            p = push_grasp_poses(footprint_xy_m=ruler.footprint,
                                 obj_yaw_rad=ruler.pose.yaw_rad, obj_z_m=ruler.z_m,
                                 surface_m=surface_m, edge_index=k, floor_z_m=floor_z_m,
                                 flip=flip, params=params)
            if isinstance(p, PushGraspPoses):
                wrist = "wrist turned 180°" if flip else "Algorithm 1's wrist"
                poses.append((k, f"edge {k} of {surface_id}, {wrist}", p))
            else:
                unusable[p.reason] = None
    combos = [(k, label, p, pull) for k, label, p in poses for pull in (False, True)]
    # Holder yaws round-robin over the combinations, so that early alternatives vary both;
    # the yaws whose hand stays clearest of what already stands in the holder first.
    offsets = sorted(HOLDER_YAW_OFFSETS_RAD, key=lambda off: -min(
        CLEAR_ENOUGH_M, holder_clearance_m(scene, ruler, yaw_rad=holder_yaw_rad(scene, off))))
    n = len(offsets)
    order = [(*combo, offsets[(i + shift) % n])
             for shift in range(n) for i, combo in enumerate(combos)]
    pitched: list[tuple[int, str, tuple[SketchStep, ...]]] = []
    for k, label, p, pull, off in order[:MAX_SKETCHES]:
        yaw = holder_yaw_rad(scene, off)
        steps = _steps(scene, ruler, p, surface_id=surface_id, floor_z_m=floor_z_m,
                       floor_id=floor_id, pull=pull,
                       place=ruler_holder_steps(scene, ruler, yaw_rad=yaw))
        lift = "lift pulled back" if pull else "vertical lift"
        pitched.append((k, f"{label}, {lift}, holder yaw {math.degrees(yaw):+.0f}°", steps))
    # A triangle's hangs released at least DEEP_HANG_M deep first, on any edge; then the
    # first edge (the grounding's, on the table) first, on each the other hangs that fold
    # into the pads before pitched (on a book, whose edges are all clear, every such hang
    # before pitched); last the hangs that turn edge-on to the pads (MAX_FOLD_TWIST_RAD).
    first = edges[0] if edges else None
    deep = [c[:3] for c in hanging if c[3] == "deep"]
    shallow = [c[:3] for c in hanging if c[3] == "shallow"]
    twisted = [c[:3] for c in hanging if c[3] == "twisted"]
    if surface_id == TABLE:
        ranked = (deep + [c for c in shallow if c[0] == first]
                  + [c for c in pitched if c[0] == first] + [c for c in shallow if c[0] != first]
                  + [c for c in pitched if c[0] != first])
    else:
        ranked = deep + shallow + pitched
    ranked += twisted
    for _, variant, steps in ranked[:MAX_SKETCHES]:
        yield Sketch(action=step, variant=variant, steps=steps, result_scene=result,
                     carried=ruler.id, carry_speed_fraction=params.carry_speed_fraction)
    if not ranked:
        yield Rejection(action=step, reason=(
            f"no push-grasp poses for {ruler.id} on {surface_id}: "
            + ("; ".join(unusable) if edges else no_edge)))


def _hanging_triangle_sketches(scene: Scene, ruler: SceneObject, *, surface_id: str,
                               surface_m: np.ndarray, edges: list[int], floor_z_m: float,
                               floor_id: str | None, params: PushGraspParams,
                               unusable: dict[str, None]
                               ) -> list[tuple[int, str, tuple[SketchStep, ...], str]]:
    """(edge, variant, steps, class) of a triangle pinched near a corner and lowered hanging
    into the holder (:mod:`triangle_hang`): first the hangs that fold into the pads (fold
    axis within ``MAX_FOLD_TWIST_RAD`` of the pad line) and go at least ``DEEP_HANG_M``
    deep (class "deep"), then the other hangs that fold into the pads ("shallow"), then
    those that turn edge-on to the pads ("twisted"); within each, the edges in the order
    given, on each the hangs that go deepest into the cup first. Why each pinch gives no
    hang (its :class:`~desk_tamp.primitives.triangle_hang.NoHang` reason) is added to
    ``unusable``."""
    outline = as_ccw(surface_m)
    options: list[tuple[int, int, float, str, PushGraspPoses, Hang]] = []
    for rank, k in enumerate(edges):
        a, b = outline[k], outline[(k + 1) % len(outline)]
        normal = np.array([b[1] - a[1], a[0] - b[0]]) / float(np.hypot(*(b - a)))
        shifts = pinch_shifts_m(ruler.footprint, edge_start_xy_m=a, edge_end_xy_m=b,
                                normal_xy=normal)
        for flip in (False, True):
            for shift, pair in shifts:
                p = push_grasp_poses(footprint_xy_m=ruler.footprint,
                                     obj_yaw_rad=ruler.pose.yaw_rad, obj_z_m=ruler.z_m,
                                     surface_m=surface_m, edge_index=k, floor_z_m=floor_z_m,
                                     flip=flip, grasp_shift_m=shift, pinch_at_m=pair,
                                     params=params)
                if not isinstance(p, PushGraspPoses):
                    unusable[p.reason] = None
                    continue
                pushed = pushed_footprint_m(ruler.footprint, shift_m=p.ruler_shift_m,
                                            normal_xy=p.push_dir_xy, edge_xy_m=p.p_g_xy_m)
                hang = predict_hang(footprint_xy_m=pushed,
                                    top_z_m=ruler.z_m + 0.5 * ruler.size.height_m,
                                    T_grasp=p.grasp, edge_xy_m=p.p_g_xy_m,
                                    normal_xy=p.push_dir_xy)
                if isinstance(hang, NoHang):
                    unusable[f"corner pinch on edge {k}: {hang.reason}"] = None
                    continue
                fit = hang_release_tcp(scene, hang, R_base_tcp=p.lift[:3, :3])
                if isinstance(fit, NoHang):
                    unusable[f"corner pinch on edge {k}: {fit.reason}"] = None
                    continue
                wrist = "wrist turned 180°" if flip else "Algorithm 1's wrist"
                label = (f"edge {k} of {surface_id}, {wrist}, pinched {shift:+.3f} m along "
                         f"the edge, hanging {fit[1] * 1000:.0f} mm into the cup")
                kind = (2 if hang.fold_twist_rad > MAX_FOLD_TWIST_RAD
                        else 1 if fit[1] < DEEP_HANG_M else 0)
                options.append((kind, rank, -fit[1], label, p, hang))
    options.sort(key=lambda o: o[:3])
    out = []
    for kind, _, _, label, p, hang in options:
        k = p.edge_index
        for pull in (False, True):
            for turn in HANG_YAW_TURNS_RAD:
                R = rotation_about_z(turn) @ p.lift[:3, :3]
                place = hang_holder_steps(scene, ruler, hang, R_base_tcp=R)
                if isinstance(place, NoHang):
                    unusable[f"corner pinch on edge {k}, hand turned "
                             f"{math.degrees(turn):+.0f}°: {place.reason}"] = None
                    continue
                steps = _steps(scene, ruler, p, surface_id=surface_id, floor_z_m=floor_z_m,
                               floor_id=floor_id, pull=pull, place=place)
                lift = "lift pulled back" if pull else "vertical lift"
                out.append((k, f"{label}, {lift}, hand turned {math.degrees(turn):+.0f}° over "
                            "the holder", steps, ("deep", "shallow", "twisted")[kind]))
    return out


def _steps(scene: Scene, ruler: SceneObject, p: PushGraspPoses, *, surface_id: str,
           floor_z_m: float, floor_id: str | None, pull: bool,
           place: tuple[SketchStep, ...]) -> tuple[SketchStep, ...]:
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
    up = [0.0, 0.0, PAPER_APPROACH_HEIGHT_M]
    back = -RETREAT_BACK_M * p.push_dir_xy
    retreat = translated(p.push_end, [back[0], back[1], RETREAT_UP_M])
    return (
        Grip("open", label="splay the fingers: the open rear fingertip pushes")
        if p.push_grip == "open" else
        Grip("relax", label="straight fingers: the rear fingertip pair pushes"),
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
        *place,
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



def _foot_wall_gap_m(scene: Scene, obj: SceneObject) -> float:
    """Gap between the ruler's lower end and the cup wall on the foot's side (m).

    At least ``FOOT_WALL_GAP_M``; more where the ruler's width, which lies along a chord
    there, needs it (a chord of the object's width plus 2 mm a side). Objects too wide
    for any chord (triangles) get ``FOOT_WALL_GAP_M``.
    """
    inner = scene.holder.radius_m - CUP_WALL_M
    half = 0.5 * obj.size.width_m + 0.002
    if half >= inner:
        return FOOT_WALL_GAP_M
    return max(FOOT_WALL_GAP_M, inner - math.sqrt(inner**2 - half**2))


def holder_lean_rad(scene: Scene, obj: SceneObject) -> float:
    """Lean from the vertical (rad) of the ruler going into the cup.

    In the vertical plane of the lean, the ruler's axis runs from its lower end, at the
    cup floor ``_foot_wall_gap_m`` inside the wall on one side, to just inside the far
    rim, its flat face ``FAR_RIM_GAP_M`` clear of it: solves
    ``(2 r − g) cos λ − (h − f) sin λ = t / 2 + gap`` (r inner radius, g the foot's wall
    gap, h − f rim above the floor less the foot's floor gap, t the ruler's thickness).
    """
    inner = scene.holder.radius_m - CUP_WALL_M
    floor = scene.table.top_z_m + CUP_FLOOR_M
    a = 2.0 * inner - _foot_wall_gap_m(scene, obj)
    b = rim_z_m(scene) - floor - FOOT_FLOOR_GAP_M
    c = 0.5 * obj.size.height_m + FAR_RIM_GAP_M
    return math.acos(min(1.0, c / math.hypot(a, b))) - math.atan2(b, a)


def ruler_holder_steps(scene: Scene, ruler: SceneObject, *,
                       yaw_rad: float) -> tuple[SketchStep, ...]:
    """Steps that put a ruler held by its edge (after the pinch) into the pen holder.

    Ours (the paper only says "place it in the pen holder"). The pinched ruler hangs
    from its edge: its long side along the TCP's x axis, its width along the TCP's z
    axis, its flat faces across the closing direction (TCP y). The TCP is pitched 90°
    about its y axis (fingers horizontal, along ``yaw_rad + 90°``) and then turned by
    the lean about its z axis, so the ruler leans towards the closing direction
    ``yaw_rad`` with its flat face towards the far rim. The lean is the rest lean
    (:func:`holder_lean_rad`: foot in the cup's corner, face on the far rim), capped at
    ``RELEASE_LEAN_RAD`` so that the ruler's centre of mass is over the cup and it falls
    onto the far rim once released; the part of its axis below the rim is centred on the
    cup's axis. (Measured with the closed cup: released at the 46° rest lean its centre
    lay past the far rim and it jammed outside, 2/6; nearly upright, 10/10. The earlier
    note that an upright ruler went through the wall was made while the cup had a hole.)

    Steps: free motion to that pose slid up along the ruler until its lowest point is
    ``ENTRY_M`` above the rim or above what already stands in the holder; straight down
    along the ruler until its lower end is ``FOOT_FLOOR_GAP_M`` above the floor, or
    (shorter rulers) until the lowest finger is ``HAND_RIM_GAP_M`` above the rim (the
    ruler then slides down the rest); open; back off horizontally along the fingers.
    """
    lean = min(holder_lean_rad(scene, ruler), RELEASE_LEAN_RAD)
    h = scene.holder
    inner = h.radius_m - CUP_WALL_M
    floor = scene.table.top_z_m + CUP_FLOOR_M
    centre = np.array([h.x_m, h.y_m, 0.0])
    e_far = np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])
    d_f = np.array([*(-approach_dir_xy(yaw_rad)), 0.0])
    x_dir = math.cos(lean) * np.array([0.0, 0.0, 1.0]) + math.sin(lean) * e_far
    # The part of the axis below the rim is centred on the cup's axis (at the rest lean the
    # foot would sit in the wall's corner).
    depth = rim_z_m(scene) - (floor + FOOT_FLOOR_GAP_M)
    offset = min(0.5 * depth * math.tan(lean), inner - _foot_wall_gap_m(scene, ruler))
    foot = centre - offset * e_far
    foot[2] = floor + FOOT_FLOOR_GAP_M
    tcp = foot + 0.5 * ruler.size.length_m * x_dir \
        + (0.5 * ruler.size.width_m - HELD_EDGE_BEYOND_TCP_M) * d_f
    finger_drop = (0.5 * SOFT_GRIPPER.finger_pair_pitch_m * (math.cos(lean) + math.sin(lean))
                   + SOFT_GRIPPER.finger_radius_m)
    low_ok = rim_z_m(scene) + HAND_RIM_GAP_M + finger_drop
    release = tcp + max(0.0, low_ok - tcp[2]) / x_dir[2] * x_dir
    lowest = release[2] - 0.5 * ruler.size.length_m * x_dir[2]
    above = release + max(0.0, entry_floor_z_m(scene, ruler) + ENTRY_M - lowest) / x_dir[2] * x_dir

    def pose(p: np.ndarray) -> np.ndarray:
        T = top_down(x_m=float(p[0]), y_m=float(p[1]), z_m=float(p[2]), yaw_rad=yaw_rad)
        return rotate_about_tcp_axis(rotate_about_tcp_axis(T, "y", 0.5 * math.pi), "z", lean)

    T_release = pose(release)
    T_off = translated(T_release, -WITHDRAW_M * d_f)
    into_cup = AllowedContacts.of((FINGERS, HOLDER), ("gripper_body", HOLDER))
    steps: tuple[SketchStep, ...] = (
        MoveTo(pose(above), label="over the holder, the ruler leaning, face to the far rim"),
        MoveLinear(T_release, label="slide the ruler down into the cup along itself",
                   allowed=into_cup),
        Grip("open", label="release: the ruler rests between the corner and the far rim"),
        MoveLinear(T_off, label="back off along the fingers", allowed=into_cup),
    )
    # The next motion starts clear of the holder's solid (it rises to the ruler's
    # conservative top, underside + length).
    clear_z = withdraw_tcp_z_m(scene, ruler, finger_drop_m=finger_drop)
    if T_off[2, 3] < clear_z:
        T_up = T_off.copy()
        T_up[2, 3] = clear_z
        steps += (MoveLinear(T_up, label="lift clear of the holder", allowed=into_cup),)
    return steps
