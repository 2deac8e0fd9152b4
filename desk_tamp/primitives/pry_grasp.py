"""Pry grasp of a book, pulled onto the top of the book stack (``pry-and-stack``).

The paper's pry-grasping primitive (Section III-B, Fig. "Pry-grasping primitive"):

1. *Contact*: the gripper, tilted by the prying angle α about the spine's edge, sets its
   outer ("right") fingertip on the support at the spine's bottom edge and its inner
   ("left") fingertip on the cover; the gripper closes.
2. *Prying*: the gripper rotates by α about the outer fingertip, levelling itself; the
   outer finger, pivoting on its tip, levers the spine up ("the angle at which the spine
   is pried up").
3. *Pulling*: the gripper pulls the book outward over the spine toward the target book,
   through the target's near long-edge midpoint 0.01 m above its top, then to 0.02 m
   above its top; the inner fingers slide along the cover and the book slides into the
   outer fingers until both grasp the spine; the book turns with the wrist until its
   edges are parallel to the target's.
4. *Stacking*: the gripper opens, the book lies on the target, the gripper withdraws.

The fingertips' positions at contact follow from the fingers' state then
(:attr:`PryParams.contact_grip`): the paper's gripper is open, its fingertips
W0 + 2·Hmax ≈ 0.095 m apart, whence α = asin(t / 0.095 m) puts one tip on the support
and the other on a cover t higher. At another angle the wrist goes as low as puts one
tip on its surface (:attr:`PryParams.press_m` in) and the other above its own.

The spine: a book's scene ``spine`` names its long edge, and only that edge is pried.
When the spine is unknown (None) both long edges are tried, the nearest the target first.

Modelling choices, stated because the original leaves them open:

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
    wrist_turn_rad,
)
from desk_tamp.robot.gripper import SOFT_GRIPPER, SoftGripper
from desk_tamp.scene.model import Kind, Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep

PRY_FINGERTIP_SPAN_M = 0.095
"""The original's prying-angle constant: α = asin(thickness / 0.095 m).

Its meaning: the span between the two open fingertips (W0 + 2·Hmax = 0.030 + 2·0.033
≈ 0.096 m). Tilting the open gripper by α = asin(t / span) about the book's edge puts
one fingertip on the cover, t above the support, while the other rests on the support.
"""
CONTACT_GRIPS = ("open", "relax")
"""Finger states the contact may start from."""


@dataclass(frozen=True)
class PryParams:
    """Parameters of the pry-and-stack (m, rad), defaults the original's or derived.

    ``fingertip_span_m``: the prying-angle constant, α = asin(thickness / span) (0.095 m);
    ``prying_angle_rad``: a fixed prying angle instead of that formula (None: the formula;
    the pry study sets it); ``contact_grip``: the fingers' state at contact, "open" (the
    paper's: "the gripper, in its open state, contacts the book") or "relax";
    ``press_m``: how far the resting fingertip's curled pad is set into its surface
    (2 mm: with the fingers' axial give, ~0.6 N beyond the preload); ``max_press_m``: the
    most a finger's axial give is asked to take at contact (13 mm of its 15 mm travel:
    the outer tip's straight pad takes l_p - t_p + press = 12.5 mm); ``edge_clearance_m``:
    gap between the outer finger and the spine's outer edge at contact (1 mm);
    ``pry_sense``: +1 rotates the gripper about the outer fingertip toward level, -1 away
    from it (the outer finger's curled pad, under the spine, then rises with the turn: the
    spine "pried up" by the angle); ``pry_waypoints``: straight segments of the turn (3);
    ``pull_near_clearance_m`` / ``pull_far_clearance_m``: TCP height above the target's
    top at its near long-edge midpoint (0.01 m) and at the end of the pull (0.02 m);
    ``approach_height_m``: approach and withdraw distance above the contact and release
    poses (0.10 m); ``carry_speed_fraction``: speed scaling from the close to the release
    (1.0, as every carried object but the push-grasp's pinched ruler): the book is held at
    its spine by friction on its cone and slides out of the pinch under its weight, so the
    longer the pull the more books are lost (at 0.5, the original's MoveIt scaling, the
    pry study stacked fewer books: docs/pry.md);
    ``gripper``: the gripper whose fingertips the contact places.
    """

    fingertip_span_m: float = PRY_FINGERTIP_SPAN_M
    prying_angle_rad: float | None = None
    contact_grip: str = "relax"
    press_m: float = 0.002
    max_press_m: float = 0.013
    edge_clearance_m: float = 0.001
    pry_sense: float = 1.0
    pry_waypoints: int = 3
    pull_near_clearance_m: float = 0.01
    pull_far_clearance_m: float = 0.02
    approach_height_m: float = PAPER_APPROACH_HEIGHT_M
    carry_speed_fraction: float = 1.0
    gripper: SoftGripper = SOFT_GRIPPER

    def __post_init__(self) -> None:
        if self.prying_angle_rad is not None and not 0.0 <= self.prying_angle_rad < math.pi / 4:
            raise InputError("PryParams.prying_angle_rad",
                             f"{self.prying_angle_rad}; valid: None or 0 to pi/4 rad")
        for name in ("fingertip_span_m", "approach_height_m"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"PryParams.{name}", f"{getattr(self, name)}; valid: > 0")
        if self.contact_grip not in CONTACT_GRIPS:
            raise InputError("PryParams.contact_grip", f"{self.contact_grip!r}; valid: "
                             + ", ".join(CONTACT_GRIPS))
        if self.pry_sense not in (-1.0, 1.0):
            raise InputError("PryParams.pry_sense", f"{self.pry_sense}; valid: 1 or -1")
        if not 0.0 < self.carry_speed_fraction <= 1.0:
            raise InputError("PryParams.carry_speed_fraction",
                             f"{self.carry_speed_fraction}; valid: 0 < f <= 1")
        if self.pry_waypoints < 1:
            raise InputError("PryParams.pry_waypoints", f"{self.pry_waypoints}; valid: >= 1")

    def angle_rad(self, thickness_m: float) -> float:
        """The prying angle (rad) for a book ``thickness_m`` thick."""
        if self.prying_angle_rad is not None:
            return self.prying_angle_rad
        return prying_angle_rad(thickness_m, span_m=self.fingertip_span_m)


DEFAULT_PRY_PARAMS = PryParams()
"""The paper's pry."""


class PryGraspError(PrimitiveError):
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


def spine_normals(book: SceneObject) -> tuple[NDArray[np.float64], ...]:
    """Outward unit normals of the long edges that may be the spine: the scene's spine
    edge alone, or both long edges when the spine is unknown."""
    plus, minus = long_edge_normals(book)
    if book.spine == "+y":
        return (plus,)
    if book.spine == "-y":
        return (minus,)
    return plus, minus


def pry_geometries(book: SceneObject, target: SceneObject, *,
                   params: PryParams = DEFAULT_PRY_PARAMS) -> list[PryGeometry]:
    """The ways to pry ``book`` toward ``target``: its spine, or (spine unknown) both long
    edges, the one nearest the target first."""
    angle = params.angle_rad(book.size.height_m)
    out: list[PryGeometry] = []
    for normal in spine_normals(book):
        edge = long_edge_midpoint(book, normal)
        near = min(long_edge_normals(target),
                   key=lambda n: float(np.linalg.norm(long_edge_midpoint(target, n) - edge)))
        out.append(PryGeometry(angle, edge, normal, long_edge_midpoint(target, near), -near))
    out.sort(key=lambda g: float(np.linalg.norm(g.edge_midpoint_xy_m - target.pose.xy)))
    return out


def pry_and_stack(step: PlanStep, scene: Scene, grounding: Grounding, *,
                  params: PryParams = DEFAULT_PRY_PARAMS) -> Iterator[Sketch]:
    """Sketches for ``pry-and-stack ?b ?from ?to ?n ?m``: pry book ?b, pull it onto book ?to.

    Alternatives, best first: the spine (unknown: the long edge nearest the target, then
    the other), each with the wrist as built and turned 180° about the TCP axis (less
    wrist turn first).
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
        edge = ("the spine" if book.spine is not None else
                f"the long edge {'nearest' if rank == 0 else 'farther from'} the target "
                "(spine unknown)")
        for wrist in wrists:
            yield Sketch(
                action=step,
                variant=(f"pry {edge} (α = {math.degrees(geometry.angle_rad):.2f}°), "
                         f"wrist {'as built' if wrist > 0 else 'turned 180°'}"),
                steps=_pry_steps(book, target, geometry, wrist=wrist, params=params),
                result_scene=result,
                carried=book.id,
                carry_speed_fraction=params.carry_speed_fraction,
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


def fingertip_offsets_tcp_m(grip: str, gripper: SoftGripper = SOFT_GRIPPER,
                            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centres of the +y and the -y round fingertips' end faces in the TCP frame (m), for
    fingers relaxed (straight) or open (bent out by asin(Hmax / L))."""
    bend = 0.0 if grip == "relax" else -gripper.open_bend_rad
    length = gripper.finger_length_m
    lateral = gripper.finger_spacing_m / 2.0 + length * math.sin(bend)
    along = length * (math.cos(bend) - 1.0)
    return np.array([0.0, lateral, along]), np.array([0.0, -lateral, along])


def leading_corner_tcp_m(grip: str, side: float,
                         gripper: SoftGripper = SOFT_GRIPPER) -> NDArray[np.float64]:
    """The palm-side corner of a finger's far end in the TCP frame (m): of its straight
    pad's end (with pads) or of its round tip's end face; ``side`` +1 for the +y fingers,
    -1 for the -y ones."""
    bend = 0.0 if grip == "relax" else -gripper.open_bend_rad
    tip = fingertip_offsets_tcp_m(grip, gripper)[0 if side > 0 else 1]
    axis = np.array([0.0, side * math.sin(bend), math.cos(bend)])
    palm = np.array([0.0, -side * math.cos(bend), math.sin(bend)])
    reach = gripper.pad_length_m if gripper.has_pads else 0.0
    return tip + reach * axis + gripper.finger_radius_m * palm


def contact_pose(book: SceneObject, g: PryGeometry, *, wrist: float,
                 params: PryParams = DEFAULT_PRY_PARAMS) -> tuple[NDArray[np.float64],
                                                                 NDArray[np.float64]]:
    """``(T_base_tcp, outer fingertip centre)`` at contact (module docstring, step 1).

    The outer finger's leading corner (its straight pad's end, palm side) stands
    ``edge_clearance_m`` outside the spine's outer edge; the wrist is as low as puts the
    outer round tip on the support with its pad, curled, under it pressed ``press_m`` in,
    unless that would press the inner finger into the cover beyond ``max_press_m`` (then
    it is that much higher). Until the fingers close their pads stand straight and the
    fingers' axial give takes them; the inner tip meets the cover where the angle puts it.
    """
    n3 = np.array([g.edge_normal_xy[0], g.edge_normal_xy[1], 0.0])
    T = tilted_pose(position_m=np.zeros(3), normal_xy=g.edge_normal_xy, tilt_rad=g.angle_rad,
                    wrist=wrist)
    gripper = params.gripper
    plus, minus = fingertip_offsets_tcp_m(params.contact_grip, gripper)
    outer = T[:3, :3] @ (plus if wrist > 0 else minus)
    inner = T[:3, :3] @ (minus if wrist > 0 else plus)
    corner = T[:3, :3] @ leading_corner_tcp_m(params.contact_grip, wrist, gripper)
    # A round tip's end face is tilted with the gripper (its lowest rim point r·sin(tilt)
    # down); the curled pad lies under it.
    lift = gripper.finger_radius_m * math.sin(g.angle_rad) + gripper.pad_under_tip_m \
        - params.press_m
    edge = np.array([*g.edge_midpoint_xy_m, 0.0])
    corner_xy = edge + params.edge_clearance_m * n3
    # No finger's straight pad may be pressed into its surface beyond max_press_m.
    reach = gripper.pad_length_m if gripper.has_pads else 0.0
    tcp_z = max(book.z_m + lift - outer[2],
                book.top_z_m + reach - params.max_press_m - inner[2])
    T[:3, 3] = [corner_xy[0] - corner[0], corner_xy[1] - corner[1], tcp_z]
    return T, T[:3, 3] + outer


def _pry_steps(book: SceneObject, target: SceneObject, g: PryGeometry, *,
               wrist: float, params: PryParams) -> tuple[SketchStep, ...]:
    """Contact, close, pry, pull, release and withdraw, as sketch steps."""
    n3 = np.array([g.edge_normal_xy[0], g.edge_normal_xy[1], 0.0])
    T_contact, pivot = contact_pose(book, g, wrist=wrist, params=params)
    T_above = T_contact.copy()
    T_above[2, 3] += params.approach_height_m
    # Prying: rotate about the outer fingertip (axis along the edge) by α, levelling.
    axis = np.cross(n3, [0.0, 0.0, 1.0])
    pry_poses = []
    for k in range(1, params.pry_waypoints + 1):
        R = _rotation(axis, params.pry_sense * g.angle_rad * k / params.pry_waypoints)
        T = np.eye(4)
        T[:3, :3] = R @ T_contact[:3, :3]
        T[:3, 3] = pivot + R @ (T_contact[:3, 3] - pivot)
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
    T_near[:3, 3] = (*g.target_near_midpoint_xy_m,
                     target.top_z_m + params.pull_near_clearance_m)
    T_end = T_near.copy()
    T_end[:3, 3] = (*end_xy, target.top_z_m + params.pull_far_clearance_m)
    T_up = T_end.copy()
    T_up[2, 3] += params.approach_height_m

    fingers = "finger_*"
    on_support = AllowedContacts.of((fingers, book.id), (fingers, book.support))
    pulling = AllowedContacts.of((fingers, book.id), (fingers, target.id))
    steps: list[SketchStep] = [
        Grip(params.contact_grip, label=f"{params.contact_grip} for the pry contact"),
        MoveTo(T_above, label="above the spine, tilted by the prying angle"),
        MoveLinear(T_contact, label="contact: the outer fingertip at the spine's bottom "
                                    "edge, the inner one on the cover", allowed=on_support),
        Grip("close", label="close on the spine"),
    ]
    steps += [MoveLinear(T, label=f"pry the spine up ({k + 1}/{params.pry_waypoints})",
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
