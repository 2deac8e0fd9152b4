"""Place into the holder: carry a grasped object over the cup, pitch it upright, lower, drop.

Shared by the contact grasp and the push-grasp. The object is held across its width
(fingers along its y), its long side along the TCP's x axis; pitching the TCP by 90°
about its y axis stands the long side upright so it enters the cup end first. The
pitched fingers point horizontally, along ``closing yaw + 90°``; the gripper comes from
the opposite side, the *approach side* ``closing yaw - 90°``.

Deviations from the paper (which only says "place it in the pen holder"), and why:

- **Slot off the centre, on the approach side** (small objects): in an empty holder the
  object goes down ``max_slot_radius_m`` (about 20 mm) out from the cup's axis towards
  the gripper, not at the centre; with objects already in it, at the point within that
  radius clearest of them (``holder_slot_xy_m``). Lowered at the centre, the second pen
  hit the first one standing there and knocked it out, and the horizontal fingers, 83 mm
  long, reached across the whole cup. ``WALL_GAP_M`` (16 mm) is kept from the wall
  because the soft grasp holds the object a few mm off the TCP and the opening fingers
  drag it towards the hand: with 4 mm, erasers and pens caught the rim and fell outside.
  Other objects (rulers, triangles: held off-centre by the push-grasp) keep the centre.
- **Fingers above the rim at release**: the straight move down stops with the lowest
  pitched finger ``RIM_CLEARANCE_M`` above the rim (or, for a long ruler, with its lower
  end just above the cup floor), and the object drops the rest. A TCP at the rim put the
  lower finger pair 23 mm below it, into the wall.
- **Entry above what already stands in the holder**: the object's lower end starts
  ``ENTRY_CLEARANCE_M`` above the rim or above the tallest object in the holder (its
  conservative top, underside + length), whichever is higher. The collision model treats
  the holder as a solid 100 mm cylinder and omits what stands in it, so the free motion
  there cannot see pens sticking out of the cup.
- **Choice of the approach side** (``holder_clearance_m``): callers rank their holder
  yaws by how far the slot and the fingers' and hand's strip stay from the objects
  already in the holder (each taken as its bounding-box centre ± its longest possible
  lean along its read-back yaw), so the gripper comes in from the side away from them
  and the object does not land on one standing there.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.geometry import Pose2D, point_segment_distance, wrap_angle
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, SketchStep, rotate_about_tcp_axis
from desk_tamp.primitives.base import top_down as top_down_pose
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.scene.model import CUP_FLOOR_M, CUP_WALL_M, HOLDER, Category, Scene, SceneObject

ENTRY_CLEARANCE_M = 0.03
"""Gap between the object's lower end and the rim (or the holder's tallest object) above it."""
RIM_CLEARANCE_M = 0.012
"""Gap between the lowest pitched finger and the rim at release (the object drops the rest)."""
FLOOR_CLEARANCE_M = 0.005
"""Least gap between a long object's lower end and the cup's bottom at release."""
WALL_GAP_M = 0.016
"""Gap between the held object's cross-section and the inside of the cup wall at the slot."""
PITCHED_FINGER_DROP_M = SOFT_GRIPPER.finger_pair_pitch_m / 2 + SOFT_GRIPPER.finger_radius_m
"""How far the lowest finger reaches below the TCP once pitched (the lower pair plus radius)."""
HAND_REACH_M = SOFT_GRIPPER.finger_length_m + SOFT_GRIPPER.body_radius_m
"""Horizontal reach of fingers and hand behind the TCP considered for clearance (m)."""
HAND_HALF_WIDTH_M = SOFT_GRIPPER.finger_spacing_m / 2 + SOFT_GRIPPER.finger_radius_m
"""Half-width of the pitched finger pairs across the closing direction (m)."""
SLOT_GRID_M = 0.004
"""Spacing of the candidate slots searched when the holder is not empty (m)."""
CLEAR_ENOUGH_M = 0.03
"""A slot this clear of the holder's contents is as good as any clearer one (m)."""
MAX_LEAN_SIN = 0.66
"""sin of the steepest lean of a pen in the cup (foot at one wall, resting on the far rim:
atan(84 mm / 97 mm) = 41°)."""

IN_CUP_CONTACTS = AllowedContacts.of(("finger_*", HOLDER), ("gripper_body", HOLDER))
"""What may touch the pen holder while a placement lowers into it, releases and withdraws
(and while the retreat leaves it): the fingers and the gripper body."""


def rim_z_m(scene: Scene) -> float:
    """Height of the holder's rim (m, base frame)."""
    return scene.table.top_z_m + scene.holder.height_m


def approach_dir_xy(yaw_rad: float) -> NDArray[np.float64]:
    """Unit xy vector from the TCP towards the hand over the holder, for closing yaw ``yaw_rad``."""
    a = yaw_rad - math.pi / 2
    return np.array([math.cos(a), math.sin(a)])


def max_slot_radius_m(scene: Scene, obj: SceneObject) -> float:
    """How far from the cup's axis (m) the held upright ``obj``'s centre line may go down.

    Its horizontal cross-section (width across the closing direction, height along the
    approach) stays ``WALL_GAP_M`` inside the cup wall. Non-small objects (held off their
    centre line by the push-grasp): 0, the cup's centre.
    """
    if obj.category is not Category.SMALL:
        return 0.0
    half_w, half_t = obj.size.width_m / 2, obj.size.height_m / 2
    inner = scene.holder.radius_m - CUP_WALL_M - WALL_GAP_M
    return max(0.0, math.sqrt(max(0.0, inner**2 - half_w**2)) - half_t)


def _others_in_holder(scene: Scene, obj: SceneObject) -> list[SceneObject]:
    return [o for o in scene.objects if o.support == HOLDER and o.id != obj.id]


def _slot_clearance_m(scene: Scene, obj: SceneObject, slot: NDArray[np.float64], *,
                      yaw_rad: float) -> float:
    centre = np.array([scene.holder.x_m, scene.holder.y_m])
    hand_end = slot + HAND_REACH_M * approach_dir_xy(yaw_rad)
    finger_low_z = _release_tcp_z_m(scene, obj) - PITCHED_FINGER_DROP_M
    own = 0.5 * max(obj.size.width_m, obj.size.height_m)
    best = math.inf
    for other in _others_in_holder(scene, obj):
        lean = 0.5 * other.size.length_m * MAX_LEAN_SIN
        d = lean * np.array([math.cos(other.pose.yaw_rad), math.sin(other.pose.yaw_rad)])
        c = other.pose.xy
        a, b = c + d, c - d
        top = a if np.linalg.norm(a - centre) >= np.linalg.norm(b - centre) else b
        radius = 0.5 * max(other.size.width_m, other.size.height_m)
        best = min(best, point_segment_distance(slot, a, b) - radius - own)
        if other.z_m + other.size.length_m >= finger_low_z:
            best = min(best, _segments_distance(slot, hand_end, c, top) - radius
                       - HAND_HALF_WIDTH_M)
    return best


def _slot_and_clearance(scene: Scene, obj: SceneObject, *, yaw_rad: float
                        ) -> tuple[NDArray[np.float64], float]:
    h = scene.holder
    centre = np.array([h.x_m, h.y_m])
    r_max = max_slot_radius_m(scene, obj)
    toward_hand = approach_dir_xy(yaw_rad)
    near_side = centre + r_max * toward_hand
    candidates = [near_side]
    if r_max > 0.0 and _others_in_holder(scene, obj):
        steps = np.arange(-r_max, r_max + 1e-9, SLOT_GRID_M)
        candidates += [centre + np.array([dx, dy]) for dx in steps for dy in steps
                       if math.hypot(dx, dy) <= r_max + 1e-9]
    scored = [(_slot_clearance_m(scene, obj, p, yaw_rad=yaw_rad), float((p - centre) @ toward_hand),
               -i, p) for i, p in enumerate(candidates)]
    clearance, _, _, slot = max(scored, key=lambda t: (min(CLEAR_ENOUGH_M, t[0]), t[1], t[2]))
    return slot, clearance


def holder_slot_xy_m(scene: Scene, obj: SceneObject, *, yaw_rad: float) -> NDArray[np.float64]:
    """Where (xy, m, base frame) the held upright ``obj``'s centre line goes down into the cup.

    Small objects: in an empty holder, ``max_slot_radius_m`` out from the cup's axis on
    the approach side of closing yaw ``yaw_rad``; otherwise the point within that radius
    (the near-side point, or a ``SLOT_GRID_M`` grid) with the largest clearance from what
    is already there (:func:`holder_clearance_m`), the near side first among those with
    ``CLEAR_ENOUGH_M`` or more. Other objects: the cup's centre.
    """
    return _slot_and_clearance(scene, obj, yaw_rad=yaw_rad)[0]


def _segments_distance(a0: ArrayLike, a1: ArrayLike, b0: ArrayLike, b1: ArrayLike) -> float:
    p, q, r, s = (np.asarray(v, dtype=np.float64) for v in (a0, a1, b0, b1))

    def cross(o: NDArray[np.float64], u: NDArray[np.float64], v: NDArray[np.float64]) -> float:
        return float((u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0]))

    d1, d2, d3, d4 = cross(r, s, p), cross(r, s, q), cross(p, q, r), cross(p, q, s)
    if d1 * d2 < 0.0 and d3 * d4 < 0.0:
        return 0.0
    return min(point_segment_distance(p, r, s), point_segment_distance(q, r, s),
               point_segment_distance(r, p, q), point_segment_distance(s, p, q))


def holder_clearance_m(scene: Scene, obj: SceneObject, *, yaw_rad: float) -> float:
    """Gap (m) between ``obj`` going into its slot and the objects already in the holder.

    Each other object in the holder is taken as the segment through its read-back
    bounding-box centre, ± half its length × ``MAX_LEAN_SIN`` along its read-back yaw
    (the lean direction of an upright object), thickened by half its cross-section; its
    top is the end farther from the cup's axis (the foot stands inside). The gap is the
    smaller of: from ``obj``'s slot (thickened by its own cross-section) to that segment
    (where ``obj`` lands), and, for an object whose conservative top (underside + length)
    reaches the fingers' height at release, from the hand (the segment from the slot back
    ``HAND_REACH_M`` along the approach side of closing yaw ``yaw_rad``, ±
    ``HAND_HALF_WIDTH_M``) to its upper half. Negative when they overlap; ``inf`` when the
    holder is empty.
    """
    return _slot_and_clearance(scene, obj, yaw_rad=yaw_rad)[1]


def _release_tcp_z_m(scene: Scene, obj: SceneObject) -> float:
    fingers_clear = rim_z_m(scene) + RIM_CLEARANCE_M + PITCHED_FINGER_DROP_M
    long_object = scene.table.top_z_m + FLOOR_CLEARANCE_M + 0.5 * obj.size.length_m
    return max(fingers_clear, long_object)


def entry_floor_z_m(scene: Scene, obj: SceneObject) -> float:
    """The height (m) an object entering the holder must come in above: the rim, or the
    conservative top (underside + length) of anything already standing in it."""
    tops = [o.z_m + o.size.length_m for o in scene.objects
            if o.support == HOLDER and o.id != obj.id]
    return max([rim_z_m(scene), *tops])


def withdraw_tcp_z_m(scene: Scene, obj: SceneObject, *,
                     finger_drop_m: float = PITCHED_FINGER_DROP_M) -> float:
    """TCP height (m) at which fingers reaching ``finger_drop_m`` below the TCP clear,
    by ``RIM_CLEARANCE_M``, everything the holder may hold once ``obj`` is in it.

    The collision model's holder rises to its contents' highest possible tops (underside
    + length, :mod:`desk_tamp.collision.environment`), so the next motion can only start
    above them. ``obj`` itself may land on anything in the holder that stays below the
    rim (an eraser, a lead case: the camera cannot see those), or on the floor, and stand
    upright there; objects proud of the rim are leant against, not landed on.
    """
    floor = scene.table.top_z_m + CUP_FLOOR_M
    rim = rim_z_m(scene)
    tops = [o.z_m + o.size.length_m for o in scene.objects
            if o.support == HOLDER and o.id != obj.id]
    landing_z = max([floor, *(t for t in tops if t <= rim)])
    highest = max([landing_z + obj.size.length_m, *tops])
    return highest + RIM_CLEARANCE_M + finger_drop_m


def holder_place_steps(scene: Scene, obj: SceneObject, *, yaw_rad: float) -> tuple[SketchStep, ...]:
    """Steps that put the held ``obj`` upright into the pen holder.

    ``yaw_rad`` is the horizontal direction the fingers close along over the cup
    (free choice; alternatives let the refiner avoid awkward wrist turns); it also
    sets the slot (``holder_slot_xy_m``). Steps: free motion to the upright pose with
    the lower end ``ENTRY_CLEARANCE_M`` above the rim or the holder's contents; straight
    down until the lowest finger is ``RIM_CLEARANCE_M`` above the rim; open (the object
    drops); straight back up, at least until the fingers clear the top the object may
    have once it has landed (:func:`withdraw_tcp_z_m`).
    """
    half = 0.5 * obj.size.length_m
    x, y = holder_slot_xy_m(scene, obj, yaw_rad=yaw_rad)
    release_z = _release_tcp_z_m(scene, obj)
    above_z = max(entry_floor_z_m(scene, obj) + ENTRY_CLEARANCE_M + half, release_z)
    T_above = rotate_about_tcp_axis(
        top_down_pose(x_m=float(x), y_m=float(y), z_m=above_z, yaw_rad=yaw_rad), "y",
        math.pi / 2)
    T_release = T_above.copy()
    T_release[2, 3] = release_z
    T_withdraw = T_above.copy()
    T_withdraw[2, 3] = max(above_z, withdraw_tcp_z_m(scene, obj))
    return (
        MoveTo(T_above, label="over the holder, upright"),
        MoveLinear(T_release, label="lower into the holder, fingers above the rim",
                   allowed=IN_CUP_CONTACTS),
        Grip("open", label="release: the object drops into the holder"),
        MoveLinear(T_withdraw, label="withdraw from the holder", allowed=IN_CUP_CONTACTS),
    )


def in_holder(scene: Scene, obj: SceneObject, *, yaw_rad: float | None = None) -> Scene:
    """``scene`` with ``obj`` standing in the holder.

    With ``yaw_rad`` (the closing yaw over the holder) the object is recorded at its slot
    (``holder_slot_xy_m``), yawed towards the cup's centre (the way it leans once
    dropped); without it, at the cup's centre with its yaw kept.
    """
    h = scene.holder
    if yaw_rad is None:
        pose = Pose2D(h.x_m, h.y_m, obj.pose.yaw_rad)
    else:
        x, y = holder_slot_xy_m(scene, obj, yaw_rad=yaw_rad)
        pose = Pose2D(float(x), float(y), wrap_angle(yaw_rad + math.pi / 2))
    new = dataclasses.replace(obj, pose=pose, support=HOLDER, z_m=scene.table.top_z_m)
    return dataclasses.replace(scene, objects=tuple(new if o.id == obj.id else o
                                                    for o in scene.objects))
