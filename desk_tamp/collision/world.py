"""The collision world: FCL geometry of a desk and of the UR5e with its gripper.

Build one explicitly with :meth:`CollisionWorld.from_scene`; it holds no module state.
Environment geometry (:mod:`desk_tamp.collision.environment`) is static in the robot base
frame. The robot is one FCL cylinder per link body cylinder
(:mod:`desk_tamp.collision.robot_geometry`; shoulder and upper arm have two each), posed by
forward kinematics for each query configuration ``q`` (6 joint angles, rad).

Checks, for a configuration ``q``:

- every robot link against every environment solid, except the pairs an
  :class:`~desk_tamp.collision.allowed.AllowedContacts` declares and ``base_link`` against
  ``"table"`` (the arm is bolted at the base origin, on or beside the desk's plane);
- robot self-collision between non-adjacent links only
  (:func:`~desk_tamp.collision.robot_geometry.excluded_self_pairs` lists what is skipped).

Objects are not checked against each other or against the table: that is the scene's
own consistency, not the robot's. ``robot_margin_m`` inflates each robot cylinder (radius
+ margin, length + 2 margin) for the environment checks only; self-collision uses the
nominal bodies, because adjacent-but-one links come within 0.4 mm of each other
(shoulder/forearm) in legal configurations.

:meth:`CollisionWorld.joint_clearances` adds, per clearance, bounds on how far the
points involved lie from each joint axis: what conservative advancement
(:mod:`desk_tamp.motion.clearance`) needs to certify whole joint-space segments.

Queries cull pairs by axis-aligned bounds in numpy, then call ``fcl.collide`` /
``fcl.distance`` on the remaining pairs. The robot's FCL objects are scratch state of one
world instance: a world is not safe to query from several threads at once.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.collision.allowed import NO_CONTACTS, AllowedContacts
from desk_tamp.collision.environment import (
    BoxShape,
    CylinderShape,
    PrismShape,
    Shape,
    environment_shapes,
)
from desk_tamp.collision.robot_geometry import (
    ChainKinematics,
    cylinder_poses,
    robot_cylinders,
    self_check_pairs,
)
from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.geometry import Pose2D
from desk_tamp.scene.model import TABLE, Scene

LinkPair = tuple[str, str]
"""``(robot_link, environment_id)`` or, for self-collision, ``(link_a, link_b)`` in chain order."""
ALWAYS_ALLOWED = AllowedContacts.of(("base_link", TABLE))
"""Contacts no query counts: the base is mounted at the table's plane."""
_MAX_CACHED_MASKS = 64
DISTANCE_ERROR_ALLOWANCE_M = 2e-3
"""What to subtract from a :meth:`CollisionWorld.min_distance` / :meth:`~CollisionWorld.
joint_clearances` distance before trusting it as a lower bound (m): FCL's GJK over-estimates
cylinder-side separations by up to ~0.7 mm seen (see :class:`DistanceReport`)."""


class CollisionQueryError(DeskTampError):
    """FCL failed on a pair (its narrowphase raises on rare degenerate contacts)."""


@dataclass(frozen=True)
class CollisionReport:
    """Result of :meth:`CollisionWorld.in_collision`.

    ``environment_pairs``: ``(robot_link, environment_id)`` pairs in contact that no
    allowed contact covers; ``self_pairs``: ``(link_a, link_b)`` non-adjacent robot links in
    contact. Both in robot chain order, without duplicates. With ``stop_at_first`` only the
    first pair found is listed.
    """

    environment_pairs: tuple[LinkPair, ...]
    self_pairs: tuple[LinkPair, ...]

    @property
    def collides(self) -> bool:
        """Whether any pair is in collision."""
        return bool(self.environment_pairs or self.self_pairs)

    @property
    def pairs(self) -> tuple[LinkPair, ...]:
        """All offending pairs: environment pairs, then self pairs."""
        return self.environment_pairs + self.self_pairs


@dataclass(frozen=True)
class DistanceReport:
    """Result of :meth:`CollisionWorld.min_distance`: signed clearances (m) and their pairs.

    Distances are negative when the pair overlaps (an estimate of penetration depth).
    ``environment_*`` covers robot links against non-allowed environment solids, ``self_*``
    the checked self pairs; ``distance_m``/``pair`` is the smaller of the two. A category
    with nothing to check has distance ``math.inf`` and pair ``None``.

    Accuracy: FCL's GJK distance is exact for flat contacts (a finger over the table) but
    can over-estimate separations involving a cylinder's curved side, by up to ~0.7 mm
    seen (python-fcl 0.7 exposes no GJK tolerance); use a clearance threshold of a few
    millimetres, not a sub-millimetre one. The boolean :meth:`CollisionWorld.in_collision`
    does not share this error.
    """

    environment_distance_m: float
    environment_pair: LinkPair | None
    self_distance_m: float
    self_pair: LinkPair | None

    @property
    def distance_m(self) -> float:
        """The smallest signed clearance over all checked pairs (m)."""
        return min(self.environment_distance_m, self.self_distance_m)

    @property
    def pair(self) -> LinkPair | None:
        """The pair at :attr:`distance_m`."""
        if self.environment_distance_m <= self.self_distance_m:
            return self.environment_pair
        return self.self_pair


def _fcl_geometry(shape: Shape) -> tuple[fcl.CollisionGeometry, tuple[object, ...]]:
    """FCL geometry of a shape, plus arrays FCL reads later and that must stay alive."""
    if isinstance(shape, BoxShape):
        return fcl.Box(*(2.0 * h for h in shape.half_extents_m)), ()
    if isinstance(shape, CylinderShape):
        return fcl.Cylinder(shape.radius_m, shape.length_m), ()
    if isinstance(shape, PrismShape):
        vertices = np.ascontiguousarray(shape.vertices_m())
        faces = shape.faces()
        flat = np.array([v for face in faces for v in (len(face), *face)], dtype=np.int64)
        return fcl.Convex(vertices, len(faces), flat), (vertices, flat)
    valid = "BoxShape, CylinderShape, PrismShape"
    raise InputError("shape", f"{type(shape).__name__} is not a shape; valid: {valid}")


def _shape_transform(shape: Shape) -> fcl.Transform:
    if isinstance(shape, PrismShape):
        return fcl.Transform()
    T = shape.T_base_shape
    return fcl.Transform(T[:3, :3], T[:3, 3])


def _cylinder_aabbs(
    T_base_cylinder: NDArray[np.float64], half_length_m: NDArray, radius_m: NDArray
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(lo, hi)`` (n, 3) bounds of n cylinders along their local z."""
    axis = T_base_cylinder[:, :3, 2]
    extent = np.abs(axis) * half_length_m[:, None] + radius_m[:, None] * np.sqrt(
        np.clip(1.0 - axis**2, 0.0, 1.0)
    )
    centre = T_base_cylinder[:, :3, 3]
    return centre - extent, centre + extent


def _overlap(lo_a, hi_a, lo_b, hi_b) -> NDArray[np.bool_]:
    return np.all((lo_a <= hi_b) & (lo_b <= hi_a), axis=-1)


def _gap(lo_a, hi_a, lo_b, hi_b) -> NDArray[np.float64]:
    """Euclidean gap between boxes (m): a lower bound on the distance of their contents."""
    return np.linalg.norm(np.maximum(0.0, np.maximum(lo_b - hi_a, lo_a - hi_b)), axis=-1)


def _bounded_out(gap_m: float, best_m: float) -> bool:
    """Whether a pair whose boxes are ``gap_m`` apart cannot beat ``best_m``.

    A positive gap bounds the distance from below; overlapping boxes (gap 0) bound nothing
    once the best is a penetration (negative), so those are always evaluated.
    """
    return gap_m > 0.0 and gap_m >= best_m


class CollisionWorld:
    """FCL collision geometry of one desk scene and the robot (see module docstring).

    Build with :meth:`from_scene`; derive moved copies with :meth:`with_object_pose` or
    :meth:`with_scene`. Queries never change what the world describes.
    """

    def __init__(self, scene: Scene, *, robot_margin_m: float = 0.0) -> None:
        """Prefer :meth:`from_scene`; arguments as there."""
        margin = float(robot_margin_m)
        if not math.isfinite(margin) or margin < 0.0:
            raise InputError("robot_margin_m", f"must be a finite number >= 0, got {margin!r}")
        self._scene = scene
        self._margin_m = margin
        self._shapes = environment_shapes(scene)
        self._env_ids = tuple(s.id for s in self._shapes)
        self._cylinders = robot_cylinders()
        self._link_of = tuple(c.link_name for c in self._cylinders)
        self._link_names = tuple(dict.fromkeys(self._link_of))
        clash = set(self._env_ids) & set(self._link_names)
        if clash:
            raise InputError(
                "scene.objects.id", f"{sorted(clash)} are robot link names; choose other ids"
            )
        self._chain = ChainKinematics.ur5e()
        self._frame_index = np.array([c.frame_index for c in self._cylinders], dtype=np.intp)
        self._T_frame_cylinder = np.stack([c.T_frame_cylinder for c in self._cylinders])
        radius = np.array([c.radius_m for c in self._cylinders])
        half_length = np.array([c.length_m / 2 for c in self._cylinders])
        self._nominal_dims = (half_length, radius)
        self._env_dims = (half_length + margin, radius + margin)
        self._keep_alive: list[object] = []
        self._env_objects = []
        for shape in self._shapes:
            geometry, arrays = _fcl_geometry(shape)
            self._keep_alive.extend((geometry, *arrays))
            self._env_objects.append(fcl.CollisionObject(geometry, _shape_transform(shape)))
        bounds = [s.aabb_m() for s in self._shapes]
        self._env_lo = np.array([lo for lo, _ in bounds])
        self._env_hi = np.array([hi for _, hi in bounds])
        self._self_objects = [
            fcl.CollisionObject(fcl.Cylinder(float(r), 2.0 * float(h)))
            for h, r in zip(half_length, radius, strict=True)
        ]
        if margin > 0.0:
            self._robot_env_objects = [
                fcl.CollisionObject(fcl.Cylinder(float(r), 2.0 * float(h)))
                for h, r in zip(*self._env_dims, strict=True)
            ]
        else:
            self._robot_env_objects = self._self_objects
        pairs = self_check_pairs(self._cylinders)
        self._self_i = np.array([i for i, _ in pairs], dtype=np.intp)
        self._self_j = np.array([j for _, j in pairs], dtype=np.intp)
        # Rows of joint_clearances: the environment (every joint), then each self pair
        # (joint k, 0-based, turns chain frame k + 1 and all after it), whose downstream
        # cylinder is the one that moves in the other's frame.
        f_i, f_j = self._frame_index[self._self_i], self._frame_index[self._self_j]
        joints = np.arange(6)[None]
        self._self_between = (joints >= np.minimum(f_i, f_j)[:, None]) & (
            joints < np.maximum(f_i, f_j)[:, None]
        )
        self._self_moving = np.where(f_j >= f_i, self._self_j, self._self_i)
        # A bounding sphere per cylinder (inflated: covers the environment checks too).
        self._sphere_m = np.hypot(*self._env_dims)
        self._centre_offset_m = np.linalg.norm(self._T_frame_cylinder[:, :3, 3], axis=1)
        self._reach_max_m = self._constant_reach_m()
        self._masks: dict[AllowedContacts, NDArray[np.bool_]] = {}
        self._collision_request = fcl.CollisionRequest()
        self._distance_request = fcl.DistanceRequest(enable_signed_distance=True)

    def _constant_reach_m(self) -> NDArray[np.float64]:
        """(n_cylinders, 6): bound (m), any configuration, on each cylinder's distance from
        each joint axis that moves it (0 elsewhere).

        Joint k's axis passes through chain frame k + 1's origin; frame f's origin is at
        most the fixed DH translations k .. f - 2 (tool0 included) from it; the cylinder
        lies within its bounding sphere around its centre's offset in frame f.
        """
        step_m = np.linalg.norm(self._chain.F_fixed[:, :3, 3], axis=1)
        reach = np.zeros((len(self._cylinders), 6))
        for i, f in enumerate(self._frame_index):
            local = self._centre_offset_m[i] + self._sphere_m[i]
            for k in range(min(int(f), 6)):
                reach[i, k] = float(np.sum(step_m[k : f - 1])) + local
        return reach

    @classmethod
    def from_scene(cls, scene: Scene, *, robot_margin_m: float = 0.0) -> CollisionWorld:
        """A world for ``scene`` (robot base frame, m); robot cylinders inflated by the margin."""
        return cls(scene, robot_margin_m=robot_margin_m)

    @property
    def scene(self) -> Scene:
        """The scene this world was built from."""
        return self._scene

    @property
    def robot_margin_m(self) -> float:
        """Inflation of the robot's cylinders in environment checks (m)."""
        return self._margin_m

    @property
    def environment_ids(self) -> tuple[str, ...]:
        """Ids of the environment solids: "table", "holder", then objects not in the holder."""
        return self._env_ids

    @property
    def environment_shapes(self) -> tuple[Shape, ...]:
        """The environment solids, in :attr:`environment_ids` order."""
        return self._shapes

    @property
    def robot_link_names(self) -> tuple[str, ...]:
        """Robot links with collision geometry, in chain order."""
        return self._link_names

    def with_scene(self, scene: Scene) -> CollisionWorld:
        """A new world for ``scene`` with this world's robot margin."""
        return CollisionWorld(scene, robot_margin_m=self._margin_m)

    def with_object_pose(
        self, object_id: str, pose: Pose2D, *, z_m: float | None = None
    ) -> CollisionWorld:
        """A new world with one object moved to ``pose`` (base frame; underside at ``z_m``).

        ``z_m`` defaults to the object's current underside height. Objects resting on it
        are not carried along: move each object that moved.
        """
        if object_id not in self._scene:
            valid = ", ".join(o.id for o in self._scene.objects)
            raise InputError("object_id", f"{object_id!r} is not in the scene; valid: {valid}")
        old = self._scene.get(object_id)
        new = dataclasses.replace(old, pose=pose, z_m=old.z_m if z_m is None else float(z_m))
        objects = tuple(new if o.id == object_id else o for o in self._scene.objects)
        return self.with_scene(dataclasses.replace(self._scene, objects=objects))

    def _allowed_mask(self, allowed: AllowedContacts) -> NDArray[np.bool_]:
        """(n_cylinders, n_env) booleans: which robot-environment pairs are not checked."""
        mask = self._masks.get(allowed)
        if mask is None:
            combined = allowed | ALWAYS_ALLOWED
            by_link = {
                link: [combined.allows(link, env) for env in self._env_ids]
                for link in self._link_names
            }
            mask = np.array([by_link[link] for link in self._link_of], dtype=bool)
            if len(self._masks) >= _MAX_CACHED_MASKS:
                self._masks.clear()
            self._masks[allowed] = mask
        return mask

    def _pose_robot(self, q_rad: ArrayLike) -> NDArray[np.float64]:
        """Pose every robot FCL object for ``q_rad``; return ``T_base_cylinder`` (n, 4, 4)."""
        T = cylinder_poses(
            self._chain,
            q_rad,
            frame_index=self._frame_index,
            T_frame_cylinder=self._T_frame_cylinder,
        )
        object_sets = [self._self_objects]
        if self._robot_env_objects is not self._self_objects:
            object_sets.append(self._robot_env_objects)
        rotations = np.ascontiguousarray(T[:, :3, :3])
        translations = np.ascontiguousarray(T[:, :3, 3])
        for objects in object_sets:
            for obj, R, t in zip(objects, rotations, translations, strict=True):
                obj.setRotation(R)
                obj.setTranslation(t)
        return T

    def _collide(self, a: fcl.CollisionObject, b: fcl.CollisionObject, pair: LinkPair) -> bool:
        try:
            return fcl.collide(a, b, self._collision_request, fcl.CollisionResult()) > 0
        except RuntimeError as exc:  # FCL's narrowphase raises on rare degenerate contacts
            raise CollisionQueryError(f"fcl.collide failed for {pair}: {exc}") from exc

    def _distance(self, a: fcl.CollisionObject, b: fcl.CollisionObject, pair: LinkPair) -> float:
        try:
            return float(fcl.distance(a, b, self._distance_request, fcl.DistanceResult()))
        except RuntimeError as exc:
            raise CollisionQueryError(f"fcl.distance failed for {pair}: {exc}") from exc

    def in_collision(
        self,
        q_rad: ArrayLike,
        *,
        allowed: AllowedContacts = NO_CONTACTS,
        stop_at_first: bool = False,
    ) -> CollisionReport:
        """Collision check of configuration ``q_rad`` (6 joint angles, rad).

        Robot links against the environment (minus ``allowed`` contacts) and non-adjacent
        robot links against each other. ``stop_at_first`` returns as soon as one pair is
        found (a faster plain validity check).
        """
        T = self._pose_robot(q_rad)
        lo, hi = _cylinder_aabbs(T, *self._env_dims)
        candidates = _overlap(lo[:, None], hi[:, None], self._env_lo[None], self._env_hi[None])
        candidates &= ~self._allowed_mask(allowed)
        env_pairs: dict[LinkPair, None] = {}
        for i, k in zip(*np.nonzero(candidates), strict=True):
            pair = (self._link_of[i], self._env_ids[k])
            if pair not in env_pairs and self._collide(
                self._robot_env_objects[i], self._env_objects[k], pair
            ):
                env_pairs[pair] = None
                if stop_at_first:
                    return CollisionReport(tuple(env_pairs), ())
        self_pairs: dict[LinkPair, None] = {}
        if self._margin_m > 0.0:
            lo, hi = _cylinder_aabbs(T, *self._nominal_dims)
        si, sj = self._self_i, self._self_j
        hits = _overlap(lo[si], hi[si], lo[sj], hi[sj])
        for i, j in zip(si[hits], sj[hits], strict=True):
            pair = (self._link_of[i], self._link_of[j])
            if pair not in self_pairs and self._collide(
                self._self_objects[i], self._self_objects[j], pair
            ):
                self_pairs[pair] = None
                if stop_at_first:
                    break
        return CollisionReport(tuple(env_pairs), tuple(self_pairs))

    def min_distance(
        self, q_rad: ArrayLike, *, allowed: AllowedContacts = NO_CONTACTS
    ) -> DistanceReport:
        """Smallest signed clearances (m) of configuration ``q_rad`` (rad), see DistanceReport.

        Pairs are visited in order of their bounding-box gap and the search stops once that
        gap exceeds the best distance found, so the result is exact but cheap when clear;
        every pair with overlapping boxes is evaluated, so a penetration is the deepest one.
        """
        T = self._pose_robot(q_rad)
        env_best, env_pair = self._environment_min_distance(T, allowed)
        lo, hi = _cylinder_aabbs(T, *self._nominal_dims)
        si, sj = self._self_i, self._self_j
        self_gaps = _gap(lo[si], hi[si], lo[sj], hi[sj])
        self_best, self_pair = math.inf, None
        for n in np.argsort(self_gaps):
            if _bounded_out(float(self_gaps[n]), self_best):
                break
            i, j = int(si[n]), int(sj[n])
            pair = (self._link_of[i], self._link_of[j])
            d = self._distance(self._self_objects[i], self._self_objects[j], pair)
            if d < self_best:
                self_best, self_pair = d, pair
        return DistanceReport(env_best, env_pair, self_best, self_pair)

    def _environment_min_distance(
        self, T: NDArray[np.float64], allowed: AllowedContacts
    ) -> tuple[float, LinkPair | None]:
        """Smallest robot-environment distance (m) and its pair, robot posed at ``T``."""
        lo, hi = _cylinder_aabbs(T, *self._env_dims)
        gaps = _gap(lo[:, None], hi[:, None], self._env_lo[None], self._env_hi[None])
        gaps[self._allowed_mask(allowed)] = math.inf
        env_best, env_pair = math.inf, None
        for flat in np.argsort(gaps, axis=None):
            i, k = divmod(int(flat), len(self._env_ids))
            if _bounded_out(float(gaps[i, k]), env_best):  # allowed pairs have gap inf
                break
            pair = (self._link_of[i], self._env_ids[k])
            d = self._distance(self._robot_env_objects[i], self._env_objects[k], pair)
            if d < env_best:
                env_best, env_pair = d, pair
        return env_best, env_pair

    def joint_clearances(
        self,
        q_rad: ArrayLike,
        *,
        allowed: AllowedContacts = NO_CONTACTS,
        exact_below_m: float = 0.05,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Clearances (m) at ``q_rad`` (rad), each with how fast joint motion can eat it.

        Returns ``(distance_m, reach_m, reach_max_m)``: k signed distances and, per
        distance and joint, (k, 6) bounds (m) on how far the points that move relative to
        each other in that distance lie from the joint's axis, now (``reach_m``) and in
        any configuration (``reach_max_m``); 0 where the joint does not move them. Row 0
        is the environment clearance (as :meth:`min_distance`, ``allowed`` pairs skipped),
        with every cylinder moving. The other rows are the checked self pairs: a lower
        bound on the pair's distance (FCL's when their bounding boxes are less than
        ``exact_below_m`` apart, else the box gap), where only the downstream cylinder
        moves, by the joints between the two links (seen from the upstream link).

        FCL's distances carry the error of :class:`DistanceReport`
        (:data:`DISTANCE_ERROR_ALLOWANCE_M`); box gaps do not. Reaches use each cylinder's
        bounding sphere (inflated by the robot margin).
        """
        frames = self._chain.frames(q_rad)
        T = self._pose_robot(q_rad)
        env, _ = self._environment_min_distance(T, allowed)
        lo, hi = _cylinder_aabbs(T, *self._nominal_dims)
        si, sj = self._self_i, self._self_j
        distance = np.empty(len(si) + 1)
        distance[0] = env
        distance[1:] = _gap(lo[si], hi[si], lo[sj], hi[sj])
        for n in np.nonzero(distance[1:] < float(exact_below_m))[0]:
            i, j = int(si[n]), int(sj[n])
            pair = (self._link_of[i], self._link_of[j])
            distance[n + 1] = self._distance(self._self_objects[i], self._self_objects[j], pair)
        # Distance of each cylinder centre from each joint axis (frame k + 1's z through
        # its origin), plus the bounding sphere; 0 for joints upstream of nothing.
        v = T[:, None, :3, 3] - frames[None, 1:7, :3, 3]
        z = frames[None, 1:7, :3, 2]
        along = np.sum(v * z, axis=-1, keepdims=True)
        off_axis = np.linalg.norm(v - along * z, axis=-1) + self._sphere_m[:, None]
        now = np.where(self._reach_max_m > 0.0, np.minimum(off_axis, self._reach_max_m), 0.0)
        moving = self._self_moving
        reach = np.concatenate([now.max(axis=0)[None], now[moving] * self._self_between])
        reach_max = np.concatenate(
            [self._reach_max_m.max(axis=0)[None], self._reach_max_m[moving] * self._self_between]
        )
        return distance, reach, reach_max

    def environment_distances(
        self, q_rad: ArrayLike, *, environment_ids: Sequence[str] | None = None
    ) -> dict[LinkPair, float]:
        """Signed distance (m) of every ``(robot_link, environment_id)`` pair at ``q_rad``.

        No pair is culled or allowed (``base_link``/``"table"`` included); a link with
        several cylinders reports its nearest one. ``environment_ids`` restricts the
        environment side. Slower than :meth:`min_distance`: meant for tests and diagnosis.
        """
        wanted = self._env_ids if environment_ids is None else tuple(environment_ids)
        unknown = set(wanted) - set(self._env_ids)
        if unknown:
            raise InputError(
                "environment_ids", f"{sorted(unknown)} unknown; valid: {', '.join(self._env_ids)}"
            )
        self._pose_robot(q_rad)
        result: dict[LinkPair, float] = {}
        for i, link in enumerate(self._link_of):
            for k, env in enumerate(self._env_ids):
                if env in wanted:
                    pair = (link, env)
                    d = self._distance(self._robot_env_objects[i], self._env_objects[k], pair)
                    result[pair] = min(d, result.get(pair, math.inf))
        return result
