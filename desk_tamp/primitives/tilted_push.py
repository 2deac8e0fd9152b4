"""A tilted single-fingertip pusher, for objects that lie too close to a neighbour.

The upright four-finger pusher of :mod:`desk_tamp.primitives.push_model` is
46 mm square and cannot come down beside two small objects 6–15 mm apart. Here the
gripper is rolled by ``TILT_ANGLES_RAD`` about the push direction (the TCP's x axis
stays horizontal, along ±push), so that two of the four straight fingers, one behind
the other on the push line, are lowest and the other two are ``SOFT_GRIPPER.finger_spacing_m``·sin
(tilt) higher. The leading low finger (the *pushing finger*) meets the pushed object's
end face with its tip centre at about half the object's height; the raised pair and
the gripper body lean over the side where the neighbour lies, high enough to pass over
it; the pushing finger leans the other way, so near the table only its tip (8 mm
radius, less across the push because of the tilt) has to fit beside the neighbour.
The push runs along the pushed object's long axis, through its footprint centroid, so
a sliding object translates; the lengthwise push goes on until the footprints are
``PUSH_APART_GAP_M`` apart.

Every candidate is checked here in 3-D before it is offered: the straight-finger and
body cylinders of the collision model, grown by ``TILTED_CLEARANCE_M`` (the refiner
inflates the robot by 5 mm), are sampled on their surfaces and each sample is swept
along the descent, the push and the lift, against every object as an upright prism
over its footprint. Only the intended contacts are exempt: the fingers with the pushed
object (during the push and lift), with its supports and with paper sheets beneath
it. The neighbour and everything else must stay clear.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.geometry import convex_hull, frozen_array
from desk_tamp.primitives.base import SHORT_APPROACH_HEIGHT_M, rotate_about_tcp_axis, top_down
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.robot.ur5e import TCP_OFFSET_M
from desk_tamp.scene.model import HOLDER, Kind, Scene, SceneObject

TILT_ANGLES_RAD = tuple(math.radians(a) for a in (35.0, 40.0, 45.0, 50.0))
"""Roll of the gripper about the push direction, tried in this order."""
TILTED_CLEARANCE_M = 0.006
"""Growth of the robot's cylinders in the check here: the refiner's 5 mm margin + 1 mm."""
TIP_HEIGHT_FRACTION = 0.5
"""Pushing fingertip's centre above the sliding surface, in heights of the pushed object."""
TIP_HEIGHT_MAX_FRACTION = 0.75
"""Highest the tip centre may be raised (to keep its lowest rim above the surface)."""
TIP_SURFACE_CLEARANCE_M = 0.0005
"""The pushing fingertip's lowest rim stays this far above the surface it slides over."""
PRE_PUSH_CLEARANCE_M = 0.01
"""Gap between the pusher and the object before a push (m): the tilted pushing finger and
the object's end face, or the upright pusher's face and the object (the refiner keeps
5 mm)."""
RETREAT_HEIGHT_M = 0.08
"""Straight lift after the push."""
AXIAL_STEP_M = 0.001
"""Spacing of the surface samples along a cylinder's axis."""
RIM_SAMPLES = 32
"""Samples around a cylinder's circumference."""
BODY_AXIAL_STEP_M = 0.004
"""Coarser axial spacing on the (much higher) gripper body."""
FINGER_NAMES = tuple(name for name, _, _ in SOFT_GRIPPER.finger_roots_xy_tool0_m)


@dataclass(frozen=True)
class TiltedPusher:
    """A checked tilted push: TCP poses before and after it, which finger pushes.

    ``T_start`` is the pre-push pose (pushing finger ``PRE_PUSH_CLEARANCE_M`` behind the
    object), ``T_end`` the pose at the end of the push; ``sheets`` are papers beneath
    the object that the fingers may brush.
    """

    T_start: NDArray[np.float64]
    T_end: NDArray[np.float64]
    finger: str
    tilt_rad: float
    yaw_rad: float
    sheets: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_start", frozen_array(self.T_start))
        object.__setattr__(self, "T_end", frozen_array(self.T_end))


def finger_tips_m(T_base_tcp: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """Base-frame centre of each straight finger's tip disc (m)."""
    T = np.asarray(T_base_tcp, dtype=np.float64)
    return {name: T[:3, :3] @ np.array([x, y, 0.0]) + T[:3, 3]
            for name, x, y in SOFT_GRIPPER.finger_roots_xy_tool0_m}


def tilted_pose(*, direction_rad: float, yaw_rad: float, tilt_rad: float,
                tip_xyz_m: NDArray[np.float64]) -> tuple[NDArray[np.float64], str]:
    """A rolled TCP pose whose lowest leading fingertip centre is at ``tip_xyz_m``.

    ``yaw_rad`` is the top-down closing yaw (push direction ± 90°, so the TCP's x axis
    is along ±push); the pose is rolled by ``tilt_rad`` about that x axis (its sign
    picks which side goes down). Returns the pose and the pushing finger's name.
    """
    T = rotate_about_tcp_axis(top_down(x_m=0.0, y_m=0.0, z_m=0.0, yaw_rad=yaw_rad), "x",
                              tilt_rad)
    u = np.array([math.cos(direction_rad), math.sin(direction_rad), 0.0])
    tips = finger_tips_m(T)
    lowest = min(p[2] for p in tips.values())
    low = [name for name, p in tips.items() if p[2] < lowest + 1e-9]
    finger = max(low, key=lambda name: float(tips[name] @ u))
    T[:3, 3] = np.asarray(tip_xyz_m, dtype=np.float64) - tips[finger]
    return T, finger


def _cylinder_samples(base_m: NDArray[np.float64], axis: NDArray[np.float64], *,
                      length_m: float, radius_m: float, step_m: float) -> NDArray[np.float64]:
    """Surface (and half-radius) points of a cylinder from ``base_m`` along unit ``axis``."""
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    angles = np.linspace(0.0, 2 * math.pi, RIM_SAMPLES, endpoint=False)
    ring = np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2
    t = np.linspace(0.0, length_m, max(2, math.ceil(length_m / step_m) + 1))
    rings = [radius_m * ring, 0.5 * radius_m * ring]
    side = (base_m + t[:, None, None] * axis + rings[0][None]).reshape(-1, 3)
    inner = (base_m + t[:, None, None] * axis + rings[1][None]).reshape(-1, 3)
    caps = [base_m + s * length_m * axis + f * radius_m * ring
            for s in (0.0, 1.0) for f in (0.0, 0.25, 0.75)]
    return np.vstack([side, inner, *caps])


def robot_samples_m(T_base_tcp: NDArray[np.float64], *,
                    grow_m: float) -> dict[str, NDArray[np.float64]]:
    """Sample points on each finger's and the body's cylinder, grown by ``grow_m`` (m).

    The cylinders grow as the refiner's do: radius + ``grow_m``, each end ``grow_m`` out.
    """
    T = np.asarray(T_base_tcp, dtype=np.float64)
    up = -T[:3, 2]  # from the fingertips toward the flange
    out: dict[str, NDArray[np.float64]] = {}
    for name, tip in finger_tips_m(T).items():
        out[name] = _cylinder_samples(
            tip - grow_m * up, up, length_m=SOFT_GRIPPER.finger_length_m + 2 * grow_m,
            radius_m=SOFT_GRIPPER.finger_radius_m + grow_m, step_m=AXIAL_STEP_M)
    body_base = T[:3, 3] + (TCP_OFFSET_M - SOFT_GRIPPER.root_z_m - grow_m) * up
    out["gripper_body"] = _cylinder_samples(
        body_base, up, length_m=SOFT_GRIPPER.root_z_m + 2 * grow_m,
        radius_m=SOFT_GRIPPER.body_radius_m + grow_m, step_m=BODY_AXIAL_STEP_M)
    return out


@dataclass(frozen=True)
class Prism:
    """An upright convex prism: a CCW footprint between two heights (m)."""

    id: str
    footprint: NDArray[np.float64]
    bottom_z_m: float
    top_z_m: float


def object_prism(obj: SceneObject) -> Prism:
    """The prism an object occupies."""
    return Prism(obj.id, convex_hull(obj.footprint), obj.z_m, obj.top_z_m)


def sweep_hits(points_m: NDArray[np.float64], sweep_m: NDArray[np.float64],
               prism: Prism) -> bool:
    """Whether any point, moved along ``sweep_m`` (3-D, m), enters ``prism``'s interior."""
    p = np.asarray(points_m, dtype=np.float64)
    v = np.asarray(sweep_m, dtype=np.float64)
    poly = prism.footprint
    nxt = np.roll(poly, -1, axis=0)
    edge = nxt - poly
    normals = np.column_stack([edge[:, 1], -edge[:, 0]])  # outward for a CCW polygon
    offsets = np.einsum("ij,ij->i", normals, poly)
    # Half-spaces n·x <= c: the footprint's edges, then z >= bottom and z <= top.
    n3 = np.vstack([np.column_stack([normals, np.zeros(len(poly))]),
                    [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    c3 = np.concatenate([offsets, [-prism.bottom_z_m, prism.top_z_m]])
    slack = c3[None, :] - p @ n3.T  # >= 0 inside, per half-space
    rate = n3 @ v
    lo = np.zeros(len(p))
    hi = np.ones(len(p))
    for k, r in enumerate(rate):
        if abs(r) < 1e-12:
            hi = np.where(slack[:, k] <= 0.0, -1.0, hi)
        elif r > 0.0:
            hi = np.minimum(hi, slack[:, k] / r)
        else:
            lo = np.maximum(lo, slack[:, k] / r)
    return bool(np.any(lo < hi))


def _obstacles(scene: Scene, obj: SceneObject) -> list[Prism]:
    below = set(scene.supports_chain(obj.id))
    prisms = [object_prism(o) for o in scene.objects
              if o.id != obj.id and o.id not in below and o.support != HOLDER]
    holder = scene.holder
    prisms.append(Prism(HOLDER, convex_hull(holder.footprint), scene.table.top_z_m,
                        scene.table.top_z_m + holder.height_m))
    return prisms


@dataclass(frozen=True)
class TiltedPushHit:
    """Why a tilted pusher is unfit (:func:`check_tilted_push`): the first robot link
    (``gripper_body`` or a finger) that would meet something it must not, and that
    thing's id (an object, or ``holder``)."""

    link: str
    obstacle: str


@dataclass(frozen=True)
class TiltTooLow:
    """Why no tilted pusher is tried for an object at all (:func:`plan_tilted_pushes`):
    at every tilt of ``TILT_ANGLES_RAD`` the pushing fingertip's centre would have to be
    higher than ``TIP_HEIGHT_MAX_FRACTION`` of the object's ``height_m`` (m) to keep its
    rim above the surface."""

    obj_id: str
    height_m: float


def check_tilted_push(scene: Scene, obj: SceneObject, *, T_start: NDArray[np.float64],
                      push_m: NDArray[np.float64]) -> tuple[str, ...] | TiltedPushHit:
    """Check the descent to ``T_start``, the push by ``push_m`` (3-vector) and the lift.

    Returns the paper sheets the fingers brush (to be declared as contacts), or the
    :class:`TiltedPushHit` naming the first grown robot cylinder that would meet
    something it must not (the pushed object before the push, the neighbour or any
    other object, the holder) and what it meets.
    """
    T_end = np.array(T_start)
    T_end[:3, 3] += push_m
    down = np.array([0.0, 0.0, SHORT_APPROACH_HEIGHT_M])
    lift = np.array([0.0, 0.0, RETREAT_HEIGHT_M])
    start = robot_samples_m(T_start, grow_m=TILTED_CLEARANCE_M)
    end = robot_samples_m(T_end, grow_m=TILTED_CLEARANCE_M)
    sheets: list[str] = []
    for prism in [object_prism(obj), *_obstacles(scene, obj)]:
        pushed = prism.id == obj.id
        sheet = (not pushed and prism.id in scene
                 and scene.get(prism.id).kind is Kind.PAPER and prism.top_z_m <= obj.z_m)
        for link, points in start.items():
            finger = link != "gripper_body"
            hit = sweep_hits(points, down, prism)
            if not (pushed and finger):  # the fingers may touch the pushed object
                hit = hit or sweep_hits(points, push_m, prism) \
                    or sweep_hits(end[link], lift, prism)
            if hit and sheet and finger:
                if prism.id not in sheets:
                    sheets.append(prism.id)
            elif hit:
                return TiltedPushHit(link=link, obstacle=prism.id)
    return tuple(sheets)


def plan_tilted_pushes(scene: Scene, obj: SceneObject, *, direction_rad: float,
                       distance_m: float, yaws_rad: Iterable[float],
                       unfit: list[TiltedPushHit | TiltTooLow] | None = None
                       ) -> list[TiltedPusher]:
    """Checked tilted pushers that push ``obj`` by ``distance_m`` along ``direction_rad``.

    The push line runs through the footprint centroid. For each tilt in
    ``TILT_ANGLES_RAD`` (smallest first), each wrist in ``yaws_rad`` and each roll
    side, the pushing fingertip's centre is put at ``TIP_HEIGHT_FRACTION`` of the
    object's height (raised, up to ``TIP_HEIGHT_MAX_FRACTION``, until its lowest rim
    is ``TIP_SURFACE_CLEARANCE_M`` above the surface), behind the object's end face;
    the candidates that pass :func:`check_tilted_push` are returned, best first; the
    :class:`TiltedPushHit` of each one that fails is added to ``unfit`` (when given), or
    one :class:`TiltTooLow` when the object is too low for every tilt.
    """
    u2 = np.array([math.cos(direction_rad), math.sin(direction_rad)])
    u = np.array([u2[0], u2[1], 0.0])
    centre = np.mean(np.asarray(obj.footprint), axis=0)
    back = float(np.max(-(np.asarray(obj.footprint) - centre) @ u2))
    found: list[TiltedPusher] = []
    too_low = 0
    for tilt in TILT_ANGLES_RAD:
        rim_drop = SOFT_GRIPPER.finger_radius_m * math.sin(tilt)
        tip_dz = max(TIP_HEIGHT_FRACTION * obj.size.height_m, rim_drop + TIP_SURFACE_CLEARANCE_M)
        if tip_dz > TIP_HEIGHT_MAX_FRACTION * obj.size.height_m:
            too_low += 1
            continue
        # Across the push the tilted tip is unchanged in extent along it: radius r.
        tip_xy = centre - (back + SOFT_GRIPPER.finger_radius_m + PRE_PUSH_CLEARANCE_M) * u2
        tip = np.array([tip_xy[0], tip_xy[1], obj.z_m + tip_dz])
        for yaw in yaws_rad:
            for side in (1.0, -1.0):
                T_start, finger = tilted_pose(direction_rad=direction_rad, yaw_rad=yaw,
                                              tilt_rad=side * tilt, tip_xyz_m=tip)
                push = (distance_m + PRE_PUSH_CLEARANCE_M) * u
                sheets = check_tilted_push(scene, obj, T_start=T_start, push_m=push)
                if isinstance(sheets, TiltedPushHit):
                    if unfit is not None:
                        unfit.append(sheets)
                    continue
                T_end = np.array(T_start)
                T_end[:3, 3] += push
                found.append(TiltedPusher(T_start=T_start, T_end=T_end, finger=finger,
                                          tilt_rad=tilt, yaw_rad=yaw, sheets=sheets))
        if found:
            return found
    if too_low == len(TILT_ANGLES_RAD) and unfit is not None:
        unfit.append(TiltTooLow(obj_id=obj.id, height_m=obj.size.height_m))
    return found
