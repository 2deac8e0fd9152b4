"""Pry grasp of a book, pulled onto the top of the book stack (``pry-and-stack``).

The paper's pry-grasping primitive (Section III-B, Fig. "Pry-grasping primitive"):

1. *Contact*: the open gripper, tilted by the prying angle α about the book's edge,
   sets one fingertip on the cover just inside the pried edge and the other at the
   bottom of that edge, on the support just outside it; the gripper closes.
2. *Prying*: the gripper rotates by α about the bottom of the edge, levelling itself;
   the outer fingertip lifts the edge ("the angle at which the spine is pried up").
3. *Pulling*: the gripper pulls the book horizontally toward the target book, through
   the target's near long-edge midpoint 0.01 m above its top, then to 0.02 m above its
   top; the book slides into a stable grasp on the way and rotates with the wrist until
   its edges are parallel to the target's.
4. *Stacking*: the gripper opens, the book lies on the target, the gripper withdraws.

Modelling choices, stated because the original leaves them open:

- The spine is modelled as the book's long edge nearest the target book (the scene
  model has no spine); that edge is pried and leads during the pull.
- The original ends the pull at the target's far long-edge midpoint. Here the last pull
  waypoint is where the held edge lies when the book is *centred* on the target (its
  far long-edge midpoint moved in by half the width difference of the two books); for
  books of equal width it is the target's far long-edge midpoint. ``result_scene`` puts
  the book exactly centred on the target with the target's yaw.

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
from desk_tamp.errors import DeskTampError, InputError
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
    wrist_turn_rad,
)
from desk_tamp.scene.model import Kind, Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep

PRY_FINGERTIP_SPAN_M = 0.095
"""The original's prying-angle constant: α = asin(thickness / 0.095 m).

Its meaning: the span between the two open fingertips (W0 + 2·Hmax = 0.030 + 2·0.033
≈ 0.096 m). Tilting the open gripper by α = asin(t / span) about the book's edge puts
one fingertip on the cover, t above the support, while the other rests on the support.
"""
PRY_WAYPOINTS = 3
"""Straight segments approximating the prying rotation about the edge."""


@dataclass(frozen=True)
class PryParams:
    """Parameters of the pry-and-stack (m, rad), defaults the original's.

    ``fingertip_span_m``: the prying-angle constant, α = asin(thickness / span) (0.095 m);
    ``prying_angle_rad``: a fixed prying angle instead of that formula (None: the formula;
    the pry study sets it); ``pull_near_clearance_m`` / ``pull_far_clearance_m``: TCP
    height above the target's top at its near long-edge midpoint (0.01 m) and at the end
    of the pull (0.02 m); ``approach_height_m``: approach and withdraw distance above the
    contact and release poses (0.10 m).
    """

    fingertip_span_m: float = PRY_FINGERTIP_SPAN_M
    prying_angle_rad: float | None = None
    pull_near_clearance_m: float = 0.01
    pull_far_clearance_m: float = 0.02
    approach_height_m: float = PAPER_APPROACH_HEIGHT_M

    def __post_init__(self) -> None:
        if self.prying_angle_rad is not None and not 0.0 <= self.prying_angle_rad < math.pi / 4:
            raise InputError("PryParams.prying_angle_rad",
                             f"{self.prying_angle_rad}; valid: None or 0 to pi/4 rad")
        for name in ("fingertip_span_m", "approach_height_m"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"PryParams.{name}", f"{getattr(self, name)}; valid: > 0")

    def angle_rad(self, thickness_m: float) -> float:
        """The prying angle (rad) for a book ``thickness_m`` thick."""
        if self.prying_angle_rad is not None:
            return self.prying_angle_rad
        return prying_angle_rad(thickness_m, span_m=self.fingertip_span_m)


DEFAULT_PRY_PARAMS = PryParams()


class PryGraspError(DeskTampError):
    """A pry-and-stack step names objects that are not a book and a book in the scene."""


@dataclass(frozen=True)
class PryGeometry:
    """The geometry of one pry: angle, pried edge, and the target's edges.

    All points are in the base frame (m); normals are horizontal unit vectors.
    """

    angle_rad: float
    edge_midpoint_xy_m: NDArray[np.float64]
    edge_normal_xy: NDArray[np.float64]
    target_near_midpoint_xy_m: NDArray[np.float64]
    target_far_normal_xy: NDArray[np.float64]


def prying_angle_rad(thickness_m: float, *, span_m: float = PRY_FINGERTIP_SPAN_M) -> float:
    """The prying angle α = asin(thickness / 0.095 m) (rad); 9.08° for a 15 mm book.

    Raises PryGraspError when the book is at least as thick as the fingertip span.
    """
    if not 0.0 < thickness_m < span_m:
        raise PryGraspError(f"a book {thickness_m * 1000:.1f} mm thick cannot be pried: the "
                            f"open fingertips span {span_m * 1000:.0f} mm")
    return math.asin(thickness_m / span_m)


def long_edge_normals(obj: SceneObject) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Outward unit normals (base frame) of ``obj``'s two long edges: +y then -y of its pose."""
    c, s = math.cos(obj.pose.yaw_rad), math.sin(obj.pose.yaw_rad)
    normal = np.array([-s, c])
    return normal, -normal


def long_edge_midpoint(obj: SceneObject, normal_xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Midpoint (base frame, m) of ``obj``'s long edge with outward normal ``normal_xy``."""
    return obj.pose.xy + 0.5 * obj.size.width_m * np.asarray(normal_xy, dtype=np.float64)


def pry_geometries(book: SceneObject, target: SceneObject, *,
                   params: PryParams = DEFAULT_PRY_PARAMS) -> list[PryGeometry]:
    """Both ways to pry ``book`` toward ``target``: its long edge nearest the target first."""
    angle = params.angle_rad(book.size.height_m)
    out: list[PryGeometry] = []
    for normal in long_edge_normals(book):
        edge = long_edge_midpoint(book, normal)
        near = min(long_edge_normals(target),
                   key=lambda n: float(np.linalg.norm(long_edge_midpoint(target, n) - edge)))
        out.append(PryGeometry(angle, edge, normal, long_edge_midpoint(target, near), -near))
    out.sort(key=lambda g: float(np.linalg.norm(g.edge_midpoint_xy_m - target.pose.xy)))
    return out


def pry_and_stack(step: PlanStep, scene: Scene, grounding: Grounding, *,
                  params: PryParams = DEFAULT_PRY_PARAMS) -> Iterator[Sketch]:
    """Sketches for ``pry-and-stack ?b ?from ?to ?n ?m``: pry book ?b, pull it onto book ?to.

    Alternatives, best first: the long edge nearest the target (then the other), each
    with the wrist as built and turned 180° about the TCP axis (less wrist turn first).
    """
    del grounding  # the geometry is all in the scene
    book = object_named(scene, step.args[0])
    target = object_named(scene, step.args[2])
    for obj in (book, target):
        if obj.kind is not Kind.BOOK:
            raise PryGraspError(f"pry-and-stack needs books; {obj.id!r} is a {obj.kind}")
    result = moved_object(scene, book.id, pose=Pose2D(target.pose.x_m, target.pose.y_m,
                                                      target.pose.yaw_rad),
                          support=target.id, z_m=target.top_z_m)
    for rank, geometry in enumerate(pry_geometries(book, target, params=params)):
        yaw = math.atan2(geometry.edge_normal_xy[1], geometry.edge_normal_xy[0])
        wrists = sorted((1.0, -1.0), key=lambda w: wrist_turn_rad(
            geometry.edge_midpoint_xy_m, yaw if w > 0 else yaw + math.pi))
        for wrist in wrists:
            yield Sketch(
                action=step,
                variant=(f"pry the long edge {'nearest' if rank == 0 else 'farther from'} "
                         "the target "
                         f"(α = {math.degrees(geometry.angle_rad):.2f}°), "
                         f"wrist {'as built' if wrist > 0 else 'turned 180°'}"),
                steps=_pry_steps(book, target, geometry, wrist=wrist, params=params),
                result_scene=result,
                carried=book.id,
            )


def tilted_pose(*, position_m: NDArray[np.float64], normal_xy: NDArray[np.float64],
                tilt_rad: float, wrist: float) -> NDArray[np.float64]:
    """A TCP pose closing across an edge with outward normal ``normal_xy``, tilted by ``tilt_rad``.

    The fingertip line (TCP y, times ``wrist`` = ±1) points outward and down by
    ``tilt_rad``; the fingers (TCP z) point down and inward, perpendicular to it.
    """
    n = np.array([normal_xy[0], normal_xy[1], 0.0])
    up = np.array([0.0, 0.0, 1.0])
    y_axis = wrist * (math.cos(tilt_rad) * n - math.sin(tilt_rad) * up)
    z_axis = -(math.sin(tilt_rad) * n + math.cos(tilt_rad) * up)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis])
    T[:3, 3] = position_m
    return T


def _rotation(axis: NDArray[np.float64], angle_rad: float) -> NDArray[np.float64]:
    """Rodrigues rotation matrix about the unit ``axis`` by ``angle_rad``."""
    k = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle_rad) * K + (1.0 - math.cos(angle_rad)) * (K @ K)


def _pry_steps(book: SceneObject, target: SceneObject, g: PryGeometry, *,
               wrist: float, params: PryParams) -> tuple[SketchStep, ...]:
    """Contact, close, pry, pull, release and withdraw, as sketch steps."""
    support_z = book.z_m
    n3 = np.array([g.edge_normal_xy[0], g.edge_normal_xy[1], 0.0])
    edge_bottom = np.array([g.edge_midpoint_xy_m[0], g.edge_midpoint_xy_m[1], support_z])
    # Fingertips: outer one on the support just outside the edge, inner one on the cover.
    contact_m = edge_bottom + np.array([0.0, 0.0, 0.5 * book.size.height_m])
    T_contact = tilted_pose(position_m=contact_m, normal_xy=g.edge_normal_xy,
                            tilt_rad=g.angle_rad, wrist=wrist)
    T_above = T_contact.copy()
    T_above[2, 3] += params.approach_height_m
    # Prying: rotate about the bottom of the edge (axis n × z) by α, levelling the gripper.
    axis = np.cross(n3, [0.0, 0.0, 1.0])
    pry_poses = []
    for k in range(1, PRY_WAYPOINTS + 1):
        R = _rotation(axis, g.angle_rad * k / PRY_WAYPOINTS)
        T = np.eye(4)
        T[:3, :3] = R @ T_contact[:3, :3]
        T[:3, 3] = edge_bottom + R @ (T_contact[:3, 3] - edge_bottom)
        pry_poses.append(T)
    T_pried = pry_poses[-1]
    # Pulling: the wrist turns by dyaw so the held edge ends parallel to the target's.
    dyaw = wrap_angle(math.atan2(g.target_far_normal_xy[1], g.target_far_normal_xy[0])
                      - math.atan2(g.edge_normal_xy[1], g.edge_normal_xy[0]))
    Rz = _rotation(np.array([0.0, 0.0, 1.0]), dyaw)
    grip_offset = T_pried[:3, 3] - np.array([book.pose.x_m, book.pose.y_m, 0.0])
    end_xy = target.pose.xy + (Rz @ grip_offset)[:2]
    T_near = np.eye(4)
    T_near[:3, :3] = Rz @ T_pried[:3, :3]
    T_near[:3, 3] = (*g.target_near_midpoint_xy_m, target.top_z_m + params.pull_near_clearance_m)
    T_end = T_near.copy()
    T_end[:3, 3] = (*end_xy, target.top_z_m + params.pull_far_clearance_m)
    T_up = T_end.copy()
    T_up[2, 3] += params.approach_height_m

    fingers = "finger_*"
    on_support = AllowedContacts.of((fingers, book.id), (fingers, book.support))
    pulling = AllowedContacts.of((fingers, book.id), (fingers, target.id))
    steps: list[SketchStep] = [
        Grip("open", label="open for the pry contact"),
        MoveTo(T_above, label="above the pried edge, tilted by the prying angle"),
        MoveLinear(T_contact, label="contact: a fingertip on the cover and one at the "
                                    "bottom of the edge", allowed=on_support),
        Grip("close", label="close on the book's edge"),
    ]
    steps += [MoveLinear(T, label=f"pry the edge up ({k + 1}/{PRY_WAYPOINTS})",
                         allowed=on_support) for k, T in enumerate(pry_poses)]
    steps += [
        MoveLinear(T_near, label="pull to the target's near long edge",
                   allowed=on_support | pulling),
        MoveLinear(T_end, label="pull across the target until the book is centred on it",
                   allowed=pulling),
        Grip("open", label="release the book on the target"),
        MoveLinear(T_up, label="withdraw up", allowed=pulling),
    ]
    return tuple(steps)
