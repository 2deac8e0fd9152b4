"""Planar geometry in the robot base frame: footprint poses and convex polygons.

Polygons are read-only ``(N, 2)`` float arrays of vertices in metres, counter-
clockwise. Everything here is convex-only, which is all desk footprints need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Polygon = NDArray[np.float64]


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def frozen_array(values: ArrayLike) -> NDArray[np.float64]:
    """Copy ``values`` into a new read-only float64 array."""
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Pose2D:
    """A footprint pose on a horizontal plane: position (m) and yaw (rad) about +z."""

    x_m: float
    y_m: float
    yaw_rad: float

    @property
    def xy(self) -> NDArray[np.float64]:
        """The position as a length-2 array (m)."""
        return np.array([self.x_m, self.y_m])

    def to_world(self, points_local: ArrayLike) -> Polygon:
        """Map ``(N, 2)`` points from this pose's local frame to the parent frame."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        rotation = np.array([[c, -s], [s, c]])
        points = np.asarray(points_local, dtype=np.float64)
        return frozen_array(points @ rotation.T + self.xy)


def rectangle(length_m: float, width_m: float) -> Polygon:
    """Corners of a length×width rectangle centred on the origin, long side along x."""
    hx, hy = length_m / 2.0, width_m / 2.0
    return frozen_array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])


def right_triangle(length_m: float, width_m: float) -> Polygon:
    """A right triangle with legs along x (length) and y (width), its bounding box centred."""
    hx, hy = length_m / 2.0, width_m / 2.0
    return frozen_array([[-hx, -hy], [hx, -hy], [-hx, hy]])


def regular_polygon(radius_m: float, centre_xy: ArrayLike, sides: int = 16) -> Polygon:
    """A regular polygon inscribed in a circle, e.g. the pen holder's footprint."""
    angles = np.arange(sides) * (2.0 * math.pi / sides)
    centre = np.asarray(centre_xy, dtype=np.float64)
    return frozen_array(centre + radius_m * np.column_stack([np.cos(angles), np.sin(angles)]))


def signed_area(polygon: ArrayLike) -> float:
    """Shoelace area (m²); positive for counter-clockwise vertices."""
    p = np.asarray(polygon, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def as_ccw(polygon: ArrayLike) -> Polygon:
    """Return the polygon with counter-clockwise vertex order."""
    p = np.asarray(polygon, dtype=np.float64)
    return frozen_array(p[::-1] if signed_area(p) < 0 else p)


def is_convex(polygon: ArrayLike) -> bool:
    """True when the (non-degenerate) polygon is convex in its vertex order."""
    p = np.asarray(polygon, dtype=np.float64)
    if len(p) < 3 or abs(signed_area(p)) < 1e-12:
        return False
    edges = np.roll(p, -1, axis=0) - p
    cross = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    return bool(np.all(cross >= -1e-12) or np.all(cross <= 1e-12))


def centroid(polygon: ArrayLike) -> NDArray[np.float64]:
    """Area centroid of a simple polygon (m)."""
    p = np.asarray(polygon, dtype=np.float64)
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = 0.5 * cross.sum()
    cx = ((p[:, 0] + q[:, 0]) * cross).sum() / (6.0 * area)
    cy = ((p[:, 1] + q[:, 1]) * cross).sum() / (6.0 * area)
    return np.array([cx, cy])


def edges(polygon: ArrayLike) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The polygon's edges as (start, end) vertex pairs, in vertex order."""
    p = np.asarray(polygon, dtype=np.float64)
    return [(p[i], p[(i + 1) % len(p)]) for i in range(len(p))]


def contains_point(polygon: ArrayLike, point: ArrayLike, tol_m: float = 0.0) -> bool:
    """True when ``point`` lies inside the convex CCW polygon, or within ``tol_m`` of it."""
    p = as_ccw(polygon)
    pt = np.asarray(point, dtype=np.float64)
    for a, b in edges(p):
        edge = b - a
        length = float(np.hypot(*edge))
        # Signed distance to the left of the edge; inside means >= 0 for every edge.
        if (edge[0] * (pt[1] - a[1]) - edge[1] * (pt[0] - a[0])) / length < -tol_m:
            return False
    return True


def contains_polygon(outer: ArrayLike, inner: ArrayLike, tol_m: float = 0.0) -> bool:
    """True when every vertex of ``inner`` lies in the convex ``outer`` (within ``tol_m``)."""
    return all(contains_point(outer, v, tol_m) for v in np.asarray(inner))


def _project(polygon: NDArray[np.float64], axis: NDArray[np.float64]) -> tuple[float, float]:
    values = polygon @ axis
    return float(values.min()), float(values.max())


def penetration_depth(a: ArrayLike, b: ArrayLike) -> float:
    """Minimum translation distance separating two convex polygons (m); 0 if disjoint.

    Separating-axis test over both polygons' edge normals.
    """
    return float(np.hypot(*separating_translation(a, b)))


def separating_translation(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """The shortest xy translation (m) of convex polygon ``b`` that separates it from ``a``.

    Zero when they are disjoint (or only touch). Separating-axis test over both
    polygons' edge normals; the translation lies along the axis of least overlap,
    pointing from ``a`` towards ``b``.
    """
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    normals = np.vstack([_edge_normals(pa), _edge_normals(pb)])
    proj_a, proj_b = pa @ normals.T, pb @ normals.T
    a_min, a_max = proj_a.min(axis=0), proj_a.max(axis=0)
    b_min, b_max = proj_b.min(axis=0), proj_b.max(axis=0)
    overlap = np.minimum(a_max, b_max) - np.maximum(a_min, b_min)
    if np.any(overlap <= 0.0):
        return np.zeros(2)
    k = int(np.argmin(overlap))  # the first axis of least overlap, in edge order
    # Push b out on the side where its centre of projection lies.
    side = 1.0 if (b_min[k] + b_max[k]) >= (a_min[k] + a_max[k]) else -1.0
    return float(overlap[k]) * side * normals[k]


def _edge_normals(polygon: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit left normals of the polygon's edges, in edge order (inward for CCW)."""
    edge = np.concatenate((polygon[1:], polygon[:1])) - polygon
    normal = np.empty_like(edge)
    normal[:, 0], normal[:, 1] = -edge[:, 1], edge[:, 0]
    return normal / np.hypot(edge[:, 0], edge[:, 1])[:, None]


def point_segment_distance(point: ArrayLike, start: ArrayLike, end: ArrayLike) -> float:
    """Euclidean distance from a point to a segment (m)."""
    p, a, b = (np.asarray(v, dtype=np.float64) for v in (point, start, end))
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
    return float(np.hypot(*(p - (a + t * ab))))


def foot_on_segment(point: ArrayLike, start: ArrayLike, end: ArrayLike) -> NDArray[np.float64]:
    """The point of the segment nearest to ``point`` (the foot of the perpendicular, clamped)."""
    p, a, b = (np.asarray(v, dtype=np.float64) for v in (point, start, end))
    ab = b - a
    t = min(1.0, max(0.0, float((p - a) @ ab) / float(ab @ ab)))
    return a + t * ab


def polygon_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Gap between two convex polygons (m): 0 when they touch or overlap."""
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if penetration_depth(pa, pb) > 0.0:
        return 0.0
    return min(_vertex_edge_distance(pa, pb), _vertex_edge_distance(pb, pa))


def _vertex_edge_distance(points: NDArray[np.float64], polygon: NDArray[np.float64]) -> float:
    """Least distance from any of ``points`` to any edge of ``polygon`` (m)."""
    start = polygon
    ab = np.concatenate((polygon[1:], polygon[:1])) - start  # (E, 2)
    rel = points[:, None, :] - start[None, :, :]  # (V, E, 2)
    denom = np.einsum("ek,ek->e", ab, ab)
    t = np.einsum("vek,ek->ve", rel, ab) / np.where(denom == 0.0, 1.0, denom)
    t = np.where(denom == 0.0, 0.0, np.clip(t, 0.0, 1.0))
    off = rel - t[..., None] * ab
    return float(np.sqrt(np.einsum("vek,vek->ve", off, off)).min())


def polygon_gaps(first: list[NDArray[np.float64]], second: list[NDArray[np.float64]]
                 ) -> NDArray[np.float64]:
    """``polygon_distance`` of each pair ``(first[k], second[k])`` of convex polygons (m),
    all at once: 0 where a pair overlaps, else the least vertex-to-edge distance."""
    if not first:
        return np.zeros(0)
    size = max(len(p) for p in (*first, *second))

    def padded(polys: list[NDArray[np.float64]]) -> NDArray[np.float64]:
        # Repeat the first vertex: the extra edges have zero length and no normal.
        return np.array([np.vstack([p, np.repeat(p[:1], size - len(p), axis=0)])
                         for p in polys])

    a, b = padded(first), padded(second)  # (P, V, 2)

    def separated(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.bool_]:
        edge = np.roll(p, -1, axis=1) - p
        normal = np.stack([-edge[..., 1], edge[..., 0]], axis=-1)  # (P, V, 2)
        real = np.hypot(edge[..., 0], edge[..., 1]) > 1e-12
        pp = np.einsum("pkd,pjd->pkj", normal, p)
        qq = np.einsum("pkd,pjd->pkj", normal, q)
        gap = (qq.min(axis=2) >= pp.max(axis=2)) | (qq.max(axis=2) <= pp.min(axis=2))
        return np.any(gap & real, axis=1)

    disjoint = separated(a, b) | separated(b, a)

    def vertex_edge(points: NDArray[np.float64], poly: NDArray[np.float64]) -> NDArray:
        ab = np.roll(poly, -1, axis=1) - poly  # (P, E, 2)
        rel = points[:, :, None, :] - poly[:, None, :, :]  # (P, V, E, 2)
        denom = np.einsum("ped,ped->pe", ab, ab)[:, None, :]
        t = np.einsum("pved,ped->pve", rel, ab) / np.where(denom == 0.0, 1.0, denom)
        t = np.where(denom == 0.0, 0.0, np.clip(t, 0.0, 1.0))
        off = rel - t[..., None] * ab[:, None, :, :]
        return np.sqrt(np.einsum("pved,pved->pve", off, off)).min(axis=(1, 2))

    gaps = np.minimum(vertex_edge(a, b), vertex_edge(b, a))
    return np.where(disjoint, gaps, 0.0)


def convex_hull(points: ArrayLike) -> Polygon:
    """Convex hull of 2-D points as a CCW polygon."""
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=np.float64)
    hull = ConvexHull(pts)
    return as_ccw(pts[hull.vertices])
