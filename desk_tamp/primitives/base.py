"""What a primitive produces: sketches of motion steps, and the scene they should leave.

A primitive turns one ground action plus the current scene into one or more
*sketches*, best first. A sketch is an abstract motion: TCP poses to reach in free
motion, straight Cartesian moves with the contacts each allows, and gripper commands.
The refiner (``desk_tamp.refine``) turns a sketch into timed joint trajectories (IK,
FCL, OMPL, TOPP-RA); when it cannot, it tries the next sketch (another grasp yaw,
edge or approach). ``result_scene`` is the scene the sketch intends to leave; the
refiner plans the next action against it, and the rollout checks it against physics.

Frames: every pose is ``T_base_tcp``, a 4×4 homogeneous transform of the tool centre
point (between the fingertips, 0.22 m from tool0) in the UR5e base frame, metres. The
fingers close along the TCP's y axis; the TCP's z axis points out of the fingertips
(down, for a top-down grasp).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.collision.allowed import NO_CONTACTS, AllowedContacts
from desk_tamp.errors import InputError, PrimitiveError
from desk_tamp.geometry import Pose2D, frozen_array, wrap_angle
from desk_tamp.scene.model import Scene, SceneObject
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.names import object_of
from desk_tamp.symbolic.planner import PlanStep

GripperCommand = Literal["open", "close", "relax"]

PAPER_APPROACH_HEIGHT_M = 0.10
"""The original's approach (and withdraw) distance above a grasp or push pose (m): every
primitive of the paper's code comes down from, and goes back up to, 0.10 m above."""
SHORT_APPROACH_HEIGHT_M = 0.05
"""The pushes' and the ruler slide's approach (m): their free motion ends this far above
the pose a straight descent then leads to (half :data:`PAPER_APPROACH_HEIGHT_M`, so the
descent stays short beside neighbouring objects)."""
SLOW_DESCENT_M = 0.01
"""The pushes' and the ruler slide's descent stops this far above the pushing height (m)
and finishes in a short second move: a long fast descent makes the sprung fingertips
overshoot ~1 mm on stopping, enough to catch a sheet of paper below a 2 mm ruler."""


@dataclass(frozen=True)
class _MoveToPose:
    """A motion that ends at a TCP pose (a read-only copy), with the contacts it may make."""

    T_base_tcp: NDArray[np.float64]
    label: str
    allowed: AllowedContacts = NO_CONTACTS

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_base_tcp", frozen_array(self.T_base_tcp))


@dataclass(frozen=True)
class MoveTo(_MoveToPose):
    """Free motion (joint space, collision-free) to a TCP pose; ``allowed`` applies at the goal."""


@dataclass(frozen=True)
class MoveLinear(_MoveToPose):
    """A straight Cartesian move of the TCP to a pose, touching only what ``allowed`` names;
    ``speed_fraction`` (0 < f <= 1) scales its timing (on top of the carry's)."""

    speed_fraction: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 < self.speed_fraction <= 1.0:
            raise InputError("MoveLinear.speed_fraction",
                             f"{self.speed_fraction}; valid: 0 < f <= 1")


@dataclass(frozen=True)
class MoveToJoints:
    """Free motion (joint space, collision-free) to a joint configuration ``q_goal_rad``
    (rad, a read-only copy), touching only what ``allowed`` names along the whole motion:
    unlike :class:`MoveTo` it does not carry over the previous step's contacts, so it
    starts free of everything else (the arm's retreat to the observation pose)."""

    q_goal_rad: NDArray[np.float64]
    label: str
    allowed: AllowedContacts = NO_CONTACTS

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_goal_rad", frozen_array(self.q_goal_rad))


@dataclass(frozen=True)
class Grip:
    """A gripper command, then a pause (s) while the soft fingers settle."""

    command: GripperCommand
    label: str
    dwell_s: float = 0.5


SketchStep = MoveTo | MoveToJoints | MoveLinear | Grip


@dataclass(frozen=True)
class Sketch:
    """One way to carry out a ground action.

    ``variant`` says which alternative this is (e.g. "edge 2, grasp yaw +90°");
    ``carried`` is the id of the object held between the first "close" and the next
    "open" (None if nothing is lifted); ``result_scene`` is the intended scene after it;
    ``carry_speed_fraction`` (0 < f <= 1) scales the speed of every motion while the
    object is held (a grasp that can swing loose asks for less).
    """

    action: PlanStep
    variant: str
    steps: tuple[SketchStep, ...]
    result_scene: Scene
    carried: str | None = None
    carry_speed_fraction: float = 1.0


@dataclass(frozen=True)
class Rejection:
    """A primitive's account of the alternatives it could not offer: why, and which
    objects were in the way, as (object the primitive moves, object in its way) pairs.

    A primitive may yield one after (or instead of) its sketches; the refiner records
    the reason, and the TAMP loop may push an object in the way aside and try again.
    """

    action: PlanStep
    reason: str
    in_the_way: tuple[tuple[str, str], ...] = ()


class Primitive(Protocol):
    """Turns a ground action into candidate sketches, best first (may yield none, or a
    Rejection saying why not)."""

    def __call__(self, step: PlanStep, scene: Scene,
                 grounding: Grounding) -> Iterator[Sketch | Rejection]:
        """Sketches for ``step`` in ``scene``; ``grounding`` is the scene's grounding."""
        ...


def object_named(scene: Scene, pddl_name: str) -> SceneObject:
    """The scene object a PDDL argument names (:func:`desk_tamp.symbolic.names.object_of`);
    PrimitiveError when there is none."""
    obj = object_of(scene, pddl_name)
    if obj is not None:
        return obj
    valid = ", ".join(o.id for o in scene.objects)
    raise PrimitiveError(f"no object {pddl_name!r} in scene {scene.name!r}; objects: {valid}")


def wrist_turn_rad(xy_m: ArrayLike, yaw_rad: float) -> float:
    """How far a top-down closing yaw is from the arm's natural one at ``xy_m`` (rad).

    At the home posture the fingers close toward the base axis; turning the shoulder to
    face ``xy_m`` keeps that, so the natural closing yaw there is the inward radial one.
    """
    xy = np.asarray(xy_m, dtype=np.float64)
    natural = math.atan2(float(xy[1]), float(xy[0])) + math.pi
    return abs(wrap_angle(yaw_rad - natural))


def top_down(*, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> NDArray[np.float64]:
    """A TCP pose pointing straight down, fingers closing along the horizontal ``yaw_rad``.

    The TCP's y axis (closing direction) is at ``yaw_rad`` in the base frame; z is -z_base.
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    # Columns: x = y_axis × z_axis; y = (c, s, 0); z = (0, 0, -1).
    T[:3, :3] = np.array([[-s, c, 0.0], [c, s, 0.0], [0.0, 0.0, -1.0]])
    T[:3, 3] = (x_m, y_m, z_m)
    return T


def rotate_about_tcp_axis(T_base_tcp: ArrayLike, axis: Literal["x", "y", "z"],
                          angle_rad: float) -> NDArray[np.float64]:
    """``T_base_tcp`` rotated by ``angle_rad`` about one of its own axes (position kept)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    R = {"x": [[1, 0, 0], [0, c, -s], [0, s, c]],
         "y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
         "z": [[c, -s, 0], [s, c, 0], [0, 0, 1]]}[axis]
    T = np.array(T_base_tcp, dtype=np.float64)
    T[:3, :3] = T[:3, :3] @ np.array(R, dtype=np.float64)
    return T


def translated(T_base_tcp: ArrayLike, dxyz_m: ArrayLike) -> NDArray[np.float64]:
    """``T_base_tcp`` moved by ``dxyz_m`` in the base frame (orientation kept)."""
    T = np.array(T_base_tcp, dtype=np.float64)
    T[:3, 3] += np.asarray(dxyz_m, dtype=np.float64)
    return T


def moved_object(scene: Scene, object_id: str, *, pose: Pose2D | None = None,
                 support: str | None = None, z_m: float | None = None) -> Scene:
    """``scene`` with one object's pose, support and underside height replaced.

    Objects resting on it are carried along by the same planar motion (rigidly, as a
    stack moves), keeping their offsets; the result is not re-validated.
    """
    old = scene.get(object_id)
    new = dataclasses.replace(
        old,
        pose=pose if pose is not None else old.pose,
        support=support if support is not None else old.support,
        z_m=z_m if z_m is not None else old.z_m,
    )
    dz = new.z_m - old.z_m
    dyaw = new.pose.yaw_rad - old.pose.yaw_rad
    c, s = math.cos(dyaw), math.sin(dyaw)
    replaced: dict[str, SceneObject] = {object_id: new}
    for obj in scene.objects:
        chain = scene.supports_chain(obj.id) if obj.id != object_id else ()
        if object_id in chain:
            rel = obj.pose.xy - old.pose.xy
            xy = new.pose.xy + np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
            replaced[obj.id] = dataclasses.replace(
                obj, pose=Pose2D(float(xy[0]), float(xy[1]), obj.pose.yaw_rad + dyaw),
                z_m=obj.z_m + dz)
    objects = tuple(replaced.get(o.id, o) for o in scene.objects)
    return dataclasses.replace(scene, objects=objects)
