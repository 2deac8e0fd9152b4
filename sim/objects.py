"""Rigid desk objects as pybullet bodies: pens, erasers, lead cases, rulers, triangles.

An object's frame sits at the footprint's bounding-box centre at mid-height, with its
x axis along the object's length (the scene's ``SceneObject`` frame lifted into 3-D).
pybullet reports a body's pose at its centre of mass, so each body's shapes are offset
by ``-com`` and :func:`build_rigid` returns the object-frame origin in the body frame.
Pens are cylinders lying along x (rolling resisted, see ``materials``), erasers, lead
cases and straight rulers boxes, triangle rulers thin prisms from the footprint
triangle (``desk_tamp.geometry.right_triangle``), a convex hull with its collision
margin set to 0 so that it rests at its true height (Bullet pads hulls by 1 mm).

A triangle's hull alone sinks into the table while it slides: Bullet's GJK/EPA contacts
between a 2 mm hull and a box keep only one or two points, which flicker, and a pushed
triangle sank 2.5 mm into the table and the pusher rode over it (measured; a box ruler
pushed the same way stays at its height, and Bullet's SAT contact clipping, which fixes
it, is only reachable through URDF loading). So its compound also holds a box strip
:data:`TRIANGLE_STRIP_WIDTH_M` wide inside each edge, flush with its faces and sides
and trimmed to stay inside it: box-box contacts give the full face manifold. The strips
add no mass (the mass is the prism's).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.geometry import as_ccw, right_triangle
from desk_tamp.scene.model import Kind, SceneObject
from desk_tamp.sim.materials import apply_friction, material_of, rigid_volume_m3
from desk_tamp.viz.colours import COLOUR_OF_KIND

TRIANGLE_STRIP_WIDTH_M = 0.004
"""Width of the box strips inside a triangle ruler's edges (m); see the module note."""

RIGID_KINDS = frozenset({Kind.PEN, Kind.ERASER, Kind.LEAD_CASE, Kind.RULER,
                         Kind.TRIANGLE_RULER})
"""Kinds built as one rigid body by this module."""

_Y_TO_X = pybullet.getQuaternionFromEuler((0.0, math.pi / 2.0, 0.0))
"""Turns a cylinder's z axis onto the body's x axis."""


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw_rad`` about +z."""
    return (0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0))


def prism_vertices(footprint_local: np.ndarray, height_m: float) -> list[list[float]]:
    """Vertices of a prism over a local footprint polygon, centred in z (m)."""
    h = height_m / 2.0
    return [[float(x), float(y), z] for z in (-h, h) for x, y in footprint_local]


def prism_indices(n: int) -> list[int]:
    """Triangle indices (CCW outward) of a prism with ``n``-gon caps from prism_vertices."""
    out: list[int] = []
    for i in range(1, n - 1):
        out += [0, i + 1, i]              # bottom, facing -z
        out += [n, n + i, n + i + 1]      # top, facing +z
    for i in range(n):
        j = (i + 1) % n
        out += [i, j, n + j, i, n + j, n + i]
    return out


def edge_strips(triangle_xy_m: np.ndarray, *, width_m: float
                ) -> list[tuple[tuple[float, float], float, float]]:
    """Rectangles ``width_m`` wide lying inside a triangle along each of its edges:
    (centre xy, yaw of the edge, length) each (m, rad). Each strip's outer side lies on
    its edge; its length is that of the inner side, so no corner pokes out of the triangle."""
    tri = as_ccw(triangle_xy_m)
    strips = []
    for k in range(3):
        a, b, c = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]
        edge = b - a
        length = float(np.hypot(*edge))
        u = edge / length
        inward = np.array([-u[1], u[0]])  # left of a CCW edge
        angle_a = math.acos(float(np.dot(u, (c - a) / np.linalg.norm(c - a))))
        angle_b = math.acos(float(np.dot(-u, (c - b) / np.linalg.norm(c - b))))
        cut_a, cut_b = width_m / math.tan(angle_a), width_m / math.tan(angle_b)
        inner = length - cut_a - cut_b
        if inner <= 0.0:
            continue
        mid = a + (cut_a + 0.5 * inner) * u + 0.5 * width_m * inward
        strips.append(((float(mid[0]), float(mid[1])), math.atan2(u[1], u[0]), inner))
    return strips


def _triangle_collision(bc: BulletClient, triangle_xy_m: np.ndarray, height_m: float) -> int:
    """A triangle ruler's collision shape: its exact prism (a convex hull, margin 0) and,
    inside it, a box strip along each edge (see the module note on why)."""
    with tempfile.TemporaryDirectory(prefix="desk_tamp_triangle_") as folder:
        path = Path(folder) / "prism.obj"
        h = height_m / 2.0
        lines = [f"v {x!r} {y!r} {z!r}" for z in (-h, h) for x, y in triangle_xy_m]
        lines += ["f 1 3 2", "f 4 5 6", "f 1 2 5 4", "f 2 3 6 5", "f 3 1 4 6"]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        strips = edge_strips(triangle_xy_m, width_m=TRIANGLE_STRIP_WIDTH_M)
        n = 1 + len(strips)
        col = bc.createCollisionShapeArray(
            shapeTypes=[pybullet.GEOM_MESH] + [pybullet.GEOM_BOX] * len(strips),
            fileNames=[str(path)] + [""] * len(strips),
            meshScales=[[1.0, 1.0, 1.0]] * n,
            halfExtents=[[0.0, 0.0, 0.0]] + [[0.5 * length, 0.5 * TRIANGLE_STRIP_WIDTH_M, h]
                                              for _, _, length in strips],
            collisionFramePositions=[[0.0, 0.0, 0.0]] + [[x, y, 0.0] for (x, y), _, _ in strips],
            collisionFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] + [list(yaw_quaternion(yaw))
                                                               for _, yaw, _ in strips])
    return col


def _shapes(bc: BulletClient, obj: SceneObject) -> tuple[int, int, list[float]]:
    """Collision shape, visual shape (both about the centre of mass) and the centre of
    mass in the object frame (m)."""
    s = obj.size
    colour = COLOUR_OF_KIND[obj.kind]
    if obj.kind is Kind.PEN:
        radius = 0.5 * min(s.width_m, s.height_m)
        col = bc.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius, height=s.length_m,
                                      collisionFrameOrientation=_Y_TO_X)
        vis = bc.createVisualShape(pybullet.GEOM_CYLINDER, radius=radius, length=s.length_m,
                                   visualFrameOrientation=_Y_TO_X, rgbaColor=colour)
        return col, vis, [0.0, 0.0, 0.0]
    if obj.kind is Kind.TRIANGLE_RULER:
        tri = np.asarray(right_triangle(s.length_m, s.width_m))
        centroid_xy = tri.mean(axis=0)
        local = tri - centroid_xy
        col = _triangle_collision(bc, local, s.height_m)
        vertices = prism_vertices(local, s.height_m)
        vis = bc.createVisualShape(pybullet.GEOM_MESH, vertices=vertices,
                                   indices=prism_indices(3), rgbaColor=colour)
        return col, vis, [float(centroid_xy[0]), float(centroid_xy[1]), 0.0]
    half = [s.length_m / 2.0, s.width_m / 2.0, s.height_m / 2.0]
    col = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
    vis = bc.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=colour)
    return col, vis, [0.0, 0.0, 0.0]


def build_rigid(bc: BulletClient, obj: SceneObject, *, position_m: tuple[float, float, float],
                orientation: tuple[float, float, float, float],
                friction_scale: float) -> tuple[int, tuple[float, float, float]]:
    """Create ``obj`` as one rigid body with its object frame at ``position_m`` (world, m).

    ``orientation`` is the object's world quaternion (x, y, z, w); mass is the
    material's density times the solid's volume; frictions are scaled by
    ``friction_scale``. Returns the pybullet body id and the object-frame origin in the
    body (centre-of-mass) frame (m).
    """
    if obj.kind not in RIGID_KINDS:
        raise ValueError(f"{obj.id}: a {obj.kind} is not a rigid object")
    material = material_of(obj)
    col, vis, com = _shapes(bc, obj)
    com_world, _ = bc.multiplyTransforms(position_m, orientation, com, (0.0, 0.0, 0.0, 1.0))
    body = bc.createMultiBody(
        baseMass=material.density_kg_m3 * rigid_volume_m3(obj),
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=com_world,
        baseOrientation=orientation,
    )
    if obj.kind is Kind.TRIANGLE_RULER:
        bc.changeDynamics(body, -1, collisionMargin=0.0)
    if obj.kind in (Kind.RULER, Kind.TRIANGLE_RULER):
        # Continuous collision detection: a 2 mm sheet of acrylic moving a few mm per
        # step must not tunnel through the cup's 3 mm wall (numerical, not physical).
        bc.changeDynamics(body, -1, ccdSweptSphereRadius=0.5 * obj.size.height_m)
    apply_friction(bc, body, -1, material, scale=friction_scale)
    return body, (-com[0], -com[1], -com[2])
