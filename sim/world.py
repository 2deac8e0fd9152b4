"""The desk world in pybullet, built from a Scene: table, floor, pen holder, objects.

The robot is not part of the world (``desk_tamp.sim.robot`` loads it into the same
``Simulation``). Frames: the pybullet world frame is the UR5e base frame (z up, m).

The table is a static slab whose top face is ``scene.table.top_z_m`` over EXACTLY the
table outline, so an object pushed past an edge falls; a floor plane
:data:`FLOOR_DROP_M` below the top catches it (readback reports it off the table).
Every object is created :data:`BUILD_LIFT_M` above its support (supports first), and
the world then settles for :data:`SETTLE_S` inside :func:`build_world`. That settling is
physics; no pose is ever set after it.

Objects whose scene support is the holder are stood upright in the cup (their length
axis vertical, tilted by :data:`HOLDER_LEAN_RAD` towards the wall) and fall against the
wall while the world settles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.geometry import is_convex, signed_area
from desk_tamp.scene.model import HOLDER, TABLE, TABLE_THICKNESS_M, Kind, Scene, SceneObject
from desk_tamp.sim.book import DEFAULT_SPINE, BookHinges, BuiltBook, build_book, draw_gap_m
from desk_tamp.sim.holder import build_holder, holder_floor_z_m, holder_inner_radius_m
from desk_tamp.sim.materials import FLOOR_MATERIAL, TABLE_MATERIAL, apply_friction
from desk_tamp.sim.objects import build_rigid, yaw_quaternion
from desk_tamp.sim.paper import COLLISION_THICKNESS_M, build_paper
from desk_tamp.sim.simulation import Simulation
from desk_tamp.viz.colours import TABLE_RGBA

BUILD_LIFT_M = 0.0005
"""Gap left under every object at build time (m); it drops onto its support."""
SETTLE_S = 0.5
"""Physics time the world settles for inside build_world (s)."""
FLOOR_DROP_M = 0.75
"""Floor plane height below the table top (m)."""
HOLDER_LEAN_RAD = math.radians(10.0)
"""Initial tilt of an object stood in the holder (rad)."""
REST_MOTION_THRESHOLD = 1e-6
"""Bullet's sleep threshold for a desk object: the sum of the squares of its base's
linear (m/s) and angular (rad/s) velocity components and its joint rates. Below it for
Bullet's 2 s timeout, a body (with everything it touches) is at rest and is deactivated
until an active body touches it: about 1 mm/s or 1 mrad/s, where Bullet's default (0.05,
~0.2 m/s) would freeze a sliding object."""


@dataclass(frozen=True)
class SimObject:
    """One desk object in pybullet.

    ``body_id`` is the pybullet body; ``link_indices`` the strips of a paper from its
    -y edge to its +y edge (-1 is the base), ``(-1,)`` for a rigid body;
    ``origin_in_body_m`` the object frame's origin (footprint bounding-box centre at
    mid-height) in the base link's centre-of-mass frame (m).
    """

    id: str
    kind: Kind
    body_id: int
    link_indices: tuple[int, ...] = (-1,)
    origin_in_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SimWorld:
    """A built desk: the simulation, fixture bodies, objects by id and the scene it came
    from (its template: sizes, kinds, grammage), each book's drawn gap (m) and the long
    edge its spine was built on ("+y" or "-y" of its frame)."""

    sim: Simulation
    table_body: int
    holder_body: int
    floor_body: int
    objects: Mapping[str, SimObject]
    scene: Scene
    book_gaps_m: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    book_spines: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))


def sim_height_m(obj: SceneObject) -> float:
    """An object's collision height in the simulation (m): a paper's strips are thicker
    than the sheet, a pen is a cylinder of diameter min(width, height)."""
    if obj.kind is Kind.PAPER:
        return COLLISION_THICKNESS_M
    if obj.kind is Kind.PEN:
        return min(obj.size.width_m, obj.size.height_m)
    return obj.size.height_m


def enable_sleeping(bc, body_id: int) -> None:
    """Let ``body_id`` be deactivated while it rests (:data:`REST_MOTION_THRESHOLD`).

    A resting body costs the solver nothing while asleep; a sheet's ten strips on the
    table are most of a desk's contact points. Bullet wakes a sleeping body as soon as
    an active body touches it (the robot, a falling or pushed object).
    """
    bc.changeDynamics(body_id, -1, activationState=pybullet.ACTIVATION_STATE_ENABLE_SLEEPING,
                      sleepThreshold=REST_MOTION_THRESHOLD)


def _is_rectangle(outline: np.ndarray) -> bool:
    if len(outline) != 4:
        return False
    d = np.roll(outline, -1, axis=0) - outline
    dots = np.abs(np.sum(d * np.roll(d, -1, axis=0), axis=1))
    return bool(np.all(dots <= 1e-9 * np.sum(d * d, axis=1)))


def _slab_visual(bc: BulletClient, outline: np.ndarray, *, thickness_m: float) -> int:
    """The visual of a convex slab whose top face is ``outline`` (CCW, body frame, m) at
    z = 0: a triangle mesh with one set of vertices and normals per face.

    pybullet's renderers skip a mesh given as bare vertices (a convex hull, what the
    collision shape is); a mesh with its triangles listed is drawn, and per-face normals
    light it like the box slab of a rectangular table.
    """
    n = len(outline)
    vertices: list[list[float]] = []
    normals: list[list[float]] = []
    indices: list[int] = []
    for z, up in ((0.0, 1.0), (-thickness_m, -1.0)):
        base = len(vertices)
        vertices += [[float(x), float(y), z] for x, y in outline]
        normals += [[0.0, 0.0, up]] * n
        for i in range(1, n - 1):
            indices += [base, base + i, base + i + 1] if up > 0 else [base, base + i + 1, base + i]
    for i in range(n):
        (ax, ay), (bx, by) = map(float, outline[i]), map(float, outline[(i + 1) % n])
        length = math.hypot(bx - ax, by - ay)
        base = len(vertices)
        vertices += [[ax, ay, -thickness_m], [bx, by, -thickness_m], [bx, by, 0.0],
                     [ax, ay, 0.0]]
        normals += [[(by - ay) / length, (ax - bx) / length, 0.0]] * 4
        indices += [base, base + 1, base + 2, base, base + 2, base + 3]
    return bc.createVisualShape(pybullet.GEOM_MESH, vertices=vertices, indices=indices,
                                normals=normals, rgbaColor=TABLE_RGBA)


def build_table(sim: Simulation, scene: Scene) -> int:
    """A static slab whose top face is the table outline at ``table.top_z_m``."""
    bc = sim.bc
    outline = np.asarray(scene.table.outline_m)
    top = scene.table.top_z_m
    if _is_rectangle(outline):
        d = outline[1] - outline[0]
        e = outline[2] - outline[1]
        centre = outline.mean(axis=0)
        half = [float(np.hypot(*d)) / 2.0, float(np.hypot(*e)) / 2.0, TABLE_THICKNESS_M / 2.0]
        col = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        vis = bc.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                   rgbaColor=TABLE_RGBA)
        body = bc.createMultiBody(0.0, col, vis,
                                  basePosition=[float(centre[0]), float(centre[1]),
                                                top - TABLE_THICKNESS_M / 2.0],
                                  baseOrientation=yaw_quaternion(math.atan2(d[1], d[0])))
    else:
        if not is_convex(outline) or signed_area(outline) <= 0.0:
            raise ValueError("the table outline must be convex and counter-clockwise")
        vertices = [[float(x), float(y), z] for z in (-TABLE_THICKNESS_M, 0.0)
                    for x, y in outline]
        col = bc.createCollisionShape(pybullet.GEOM_MESH, vertices=vertices)
        vis = _slab_visual(bc, outline, thickness_m=TABLE_THICKNESS_M)
        body = bc.createMultiBody(0.0, col, vis, basePosition=[0.0, 0.0, top])
        bc.changeDynamics(body, -1, collisionMargin=0.0)
    apply_friction(bc, body, -1, TABLE_MATERIAL, scale=1.0)
    return body


def _build_order(scene: Scene) -> list[SceneObject]:
    """Objects with every support before what rests on it."""
    done: set[str] = set()
    order: list[SceneObject] = []
    pending = list(scene.objects)
    while pending:
        rest = []
        for obj in pending:
            if obj.support in (TABLE, HOLDER) or obj.support in done:
                order.append(obj)
                done.add(obj.id)
            else:
                rest.append(obj)
        if len(rest) == len(pending):
            raise ValueError(f"support cycle among {[o.id for o in rest]}")
        pending = rest
    return order


def _holder_slot(scene: Scene, obj: SceneObject, k: int, count: int
                 ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """Upright pose in the cup for the k-th of ``count`` holder objects."""
    h = scene.holder
    inner = holder_inner_radius_m(h)
    direction = 2.0 * math.pi * k / max(1, count) + obj.pose.yaw_rad
    ring = 0.0 if count == 1 else 0.4 * inner
    cx = h.x_m + ring * math.cos(direction)
    cy = h.y_m + ring * math.sin(direction)
    # Object x axis up, then leaned towards ``direction`` by HOLDER_LEAN_RAD.
    pitch = -(math.pi / 2.0 - HOLDER_LEAN_RAD)
    orientation = pybullet.getQuaternionFromEuler((0.0, pitch, direction))
    half_len = obj.size.length_m / 2.0
    half_thick = sim_height_m(obj) / 2.0
    z = (holder_floor_z_m(h, scene.table.top_z_m) + BUILD_LIFT_M
         + half_len * math.cos(HOLDER_LEAN_RAD) + half_thick)
    return (cx, cy, z), orientation


def build_world(scene: Scene, *, sim: Simulation, seed: int) -> SimWorld:
    """Build ``scene`` into ``sim`` and let it settle for SETTLE_S seconds.

    ``seed`` draws each book's spine gap (``desk_tamp.sim.book``) in scene order; a book
    whose spine is unknown gets it at ``DEFAULT_SPINE``.
    Frictions of the desk objects are scaled by ``sim.config.object_friction_scale``.
    Returns the SimWorld; never moves a body by hand afterwards.
    """
    bc = sim.bc
    rng = np.random.default_rng(seed)
    gaps = {o.id: draw_gap_m(o, rng) for o in scene.objects if o.kind is Kind.BOOK}
    scale = sim.config.object_friction_scale
    table = build_table(sim, scene)
    floor_col = bc.createCollisionShape(pybullet.GEOM_PLANE)
    floor = bc.createMultiBody(0.0, floor_col, -1,
                               basePosition=[0.0, 0.0, scene.table.top_z_m - FLOOR_DROP_M])
    apply_friction(bc, floor, -1, FLOOR_MATERIAL, scale=1.0)
    holder = build_holder(bc, scene.holder, table_top_z_m=scene.table.top_z_m)

    in_holder = [o for o in scene.objects if o.support == HOLDER]
    bottom: dict[str, float] = {}
    objects: dict[str, SimObject] = {}
    books: list[BuiltBook] = []
    for obj in _build_order(scene):
        if obj.support == HOLDER:
            position, orientation = _holder_slot(scene, obj, in_holder.index(obj),
                                                 len(in_holder))
        else:
            if obj.support == TABLE:
                below = scene.table.top_z_m
            else:
                below = bottom[obj.support] + sim_height_m(scene.get(obj.support))
            bottom[obj.id] = below + BUILD_LIFT_M
            position = (obj.pose.x_m, obj.pose.y_m, bottom[obj.id] + sim_height_m(obj) / 2.0)
            orientation = yaw_quaternion(obj.pose.yaw_rad)
        if obj.kind is Kind.PAPER:
            body, links = build_paper(sim, obj, position_m=position, yaw_rad=obj.pose.yaw_rad,
                                      friction_scale=scale)
            objects[obj.id] = SimObject(obj.id, obj.kind, body, links)
        elif obj.kind is Kind.BOOK:
            book = build_book(bc, obj, position_m=position, orientation=orientation,
                              gap_m=gaps[obj.id], friction_scale=scale)
            books.append(book)
            objects[obj.id] = SimObject(obj.id, obj.kind, book.body_id, (-1,),
                                        book.origin_in_body_m)
        else:
            body, origin = build_rigid(bc, obj, position_m=position, orientation=orientation,
                                       friction_scale=scale)
            objects[obj.id] = SimObject(obj.id, obj.kind, body, (-1,), origin)
    if books:
        sim.add_hook(BookHinges(bc, books).apply)
    for so in objects.values():
        enable_sleeping(bc, so.body_id)
    sim.settle(SETTLE_S)
    ordered = {o.id: objects[o.id] for o in scene.objects}
    return SimWorld(sim=sim, table_body=table, holder_body=holder, floor_body=floor,
                    objects=MappingProxyType(ordered), scene=scene,
                    book_gaps_m=MappingProxyType(gaps),
                    book_spines=MappingProxyType({o.id: o.spine or DEFAULT_SPINE
                                                  for o in scene.objects
                                                  if o.kind is Kind.BOOK}))
