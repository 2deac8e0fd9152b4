"""Books as rigid bodies whose underside rises at both long edges: the pry's gap.

A used book does not lie flat along its long edges: the rounded spine and the cupped
fore-edge leave a wedge-shaped gap under the cover (the paper measures 5 ± 2 mm at the
spine). The scene does not say which long edge is the spine, and the pry primitive
pries the long edge nearest the target book, so we model BOTH long edges the same way:
over the outer :data:`EDGE_BAND_M` of each long edge the underside is raised to the
book's gap height (a step, not a wedge: one box each). The gap is drawn per book from
the world's seeded rng, uniform in [3, 7] mm, and capped so that at least
:data:`MIN_COVER_M` of cover board remains above it (a 6.5 mm A5 book gets <= 5 mm).

The collision solid is one compound body: a full-length centre block of the book's full
thickness and two edge strips of thickness ``height - gap``, top-aligned. Its mass is
the material's density times the solid's volume.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.scene.model import Kind, SceneObject
from desk_tamp.sim.materials import apply_friction, material_of
from desk_tamp.viz.colours import COLOUR_OF_KIND

GAP_RANGE_M = (0.003, 0.007)
"""Spine-side gap under a book's long edges (the paper: 5 ± 2 mm), drawn uniformly."""
EDGE_BAND_M = 0.0175
"""Width of each raised band along a long edge (a rounded spine / cupped fore-edge, 15-20 mm)."""
MIN_COVER_M = 0.0015
"""Thinnest cover left above the gap (board plus a few pages)."""


@dataclass(frozen=True)
class BookGeometry:
    """A book's collision layout (m): edge-band width and the gap under each long edge."""

    band_m: float
    gap_m: float


def draw_gap_m(obj: SceneObject, rng: np.random.Generator) -> float:
    """One book's gap height (m): uniform in GAP_RANGE_M, capped by MIN_COVER_M."""
    gap = float(rng.uniform(*GAP_RANGE_M))
    return min(gap, obj.size.height_m - MIN_COVER_M)


def book_geometry(obj: SceneObject, gap_m: float) -> BookGeometry:
    """The band width (at most a quarter of the book's width) and the given gap."""
    return BookGeometry(band_m=min(EDGE_BAND_M, obj.size.width_m / 4.0), gap_m=max(0.0, gap_m))


def build_book(bc: BulletClient, obj: SceneObject, *, position_m: tuple[float, float, float],
               orientation: tuple[float, float, float, float], gap_m: float,
               friction_scale: float) -> tuple[int, tuple[float, float, float]]:
    """Create a book with its object frame (footprint centre, mid-height) at ``position_m``.

    ``orientation`` is the world quaternion (x, y, z, w); ``gap_m`` the raised height of
    both long edges' undersides. Returns the body id and the object-frame origin in the
    body (centre-of-mass) frame (m).
    """
    if obj.kind is not Kind.BOOK:
        raise ValueError(f"{obj.id}: a {obj.kind} is not a book")
    s = obj.size
    geo = book_geometry(obj, gap_m)
    h = s.height_m
    centre_w = s.width_m - 2.0 * geo.band_m
    band_h = h - geo.gap_m
    band_y = 0.5 * (s.width_m - geo.band_m)
    band_z = 0.5 * h - 0.5 * band_h
    boxes = [((s.length_m / 2, centre_w / 2, h / 2), (0.0, 0.0, 0.0))]
    boxes += [((s.length_m / 2, geo.band_m / 2, band_h / 2), (0.0, sign * band_y, band_z))
              for sign in (-1.0, 1.0)]
    volumes = [8.0 * hx * hy * hz for (hx, hy, hz), _ in boxes]
    com_z = sum(v * pos[2] for v, (_, pos) in zip(volumes, boxes, strict=True)) / sum(volumes)
    col = bc.createCollisionShapeArray(
        shapeTypes=[pybullet.GEOM_BOX] * 3,
        halfExtents=[list(half) for half, _ in boxes],
        collisionFramePositions=[[x, y, z - com_z] for _, (x, y, z) in boxes],
    )
    vis = bc.createVisualShapeArray(
        shapeTypes=[pybullet.GEOM_BOX] * 3,
        halfExtents=[list(half) for half, _ in boxes],
        visualFramePositions=[[x, y, z - com_z] for _, (x, y, z) in boxes],
        rgbaColors=[COLOUR_OF_KIND[Kind.BOOK]] * 3,
    )
    material = material_of(obj)
    com_world, _ = bc.multiplyTransforms(position_m, orientation, (0.0, 0.0, com_z),
                                         (0.0, 0.0, 0.0, 1.0))
    body = bc.createMultiBody(
        baseMass=material.density_kg_m3 * sum(volumes),
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=com_world,
        baseOrientation=orientation,
    )
    apply_friction(bc, body, -1, material, scale=friction_scale)
    return body, (0.0, 0.0, -com_z)
