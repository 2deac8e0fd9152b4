"""The table from the point cloud (Open3D): plane, height map, outline and edges.

As in the paper's code: a depth pass band, a 5 mm voxel grid, statistical outlier
removal (20 neighbours, std ratio 2.0), a RANSAC plane (1 cm threshold, 3 points,
1000 iterations). Unlike the original it needs no ruler in view: the outline comes
from the image region of the plane's inliers itself. That region (largest connected
component of pixels within :data:`TABLE_BAND_M` of the plane, holes filled by what
stands on it) gives a contour whose base-frame points are hulled and reduced with
approxPolyDP to the table's corners; each edge is then refitted to the contour pixels
along it (Huber line fit). An edge whose supporting contour pixels lie on the image
border is NOT a seen table edge but where the view ends: it is reported with
``observed=False`` and the outline there is only a lower bound of the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
import open3d as o3d
from numpy.typing import NDArray

from desk_tamp.errors import TableNotFoundError
from desk_tamp.geometry import as_ccw
from desk_tamp.perception.camera import CameraModel

VOXEL_M = 0.005
SOR_NEIGHBOURS = 20
SOR_STD_RATIO = 2.0
RANSAC_THRESHOLD_M = 0.01
RANSAC_ITERATIONS = 1000
DEPTH_PASS_M = (0.3, 1.3)
"""Depth pass band (m along the optical axis) for the plane fit: a camera over a desk."""
TABLE_BAND_M = 0.004
"""Pixels within this height of the plane belong to the table region (paper included)."""
REFINE_BAND_M = 0.004
"""Points within this distance of the plane refine it by least squares (3 sigma of the
D415's noise at 0.93 m; a 6.5 mm book stays out)."""
REFINE_ROUNDS = 12
BORDER_PX = 2
"""Contour pixels this close to the image border mark where the view ends."""
PIXEL_STRIDE = 2
"""The plane is fitted to every PIXEL_STRIDE-th pixel in each direction."""
RANSAC_SEED = 0
"""Seed of the RANSAC's own generator (:func:`ransac_plane`): the same frame gives the
same plane on every run. Open3D's ``segment_plane`` is not repeatable even when seeded
(its threads draw their own samples), and its ~2e-5 rad differences were enough to flip
a closed-loop run (C423 at 7116227: "no pen holder" once, tidy on the rerun)."""
RANSAC_CHUNK = 250
"""Candidate planes scored at once (bounds the memory of the inlier count)."""
RANSAC_SCORE_POINTS = 3000
"""Candidates are scored on at most this many of the points (an even stride through
them): enough to tell the table from anything on it; the band refinement below then
fits the plane to all points."""


@dataclass(frozen=True)
class TableEdge:
    """One outline edge in the base frame (m); ``observed`` is False where the image ends."""

    start_xy_m: tuple[float, float]
    end_xy_m: tuple[float, float]
    observed: bool

    @property
    def length_m(self) -> float:
        """The edge's length (m)."""
        return math.dist(self.start_xy_m, self.end_xy_m)


@dataclass(frozen=True)
class TableEstimate:
    """The fitted table: plane ``normal . p + offset_m = 0`` (base frame, unit normal toward
    the camera), top height at the outline's centre, CCW outline and its edges, the
    image region (H, W bool) of the table with what stands on it, and the inlier count."""

    normal: tuple[float, float, float]
    offset_m: float
    top_z_m: float
    outline_xy_m: tuple[tuple[float, float], ...]
    edges: tuple[TableEdge, ...]
    region: NDArray[np.bool_] = field(repr=False)
    inliers: int = 0


def ransac_plane(points_m: NDArray[np.float64], *, threshold_m: float, iterations: int,
                 seed: int) -> tuple[NDArray[np.float64], float, int]:
    """The plane through 3 of ``points_m`` (N, 3) with the most points within
    ``threshold_m`` of it, over ``iterations`` triplets drawn from a generator seeded with
    ``seed``: ``(unit normal, offset, inlier count)``, ``n @ p + d = 0``; the count is
    taken on RANSAC_SCORE_POINTS of the points and scaled to all. Deterministic."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(points_m), size=(iterations, 3))
    a, b, c = points_m[idx[:, 0]], points_m[idx[:, 1]], points_m[idx[:, 2]]
    normals = np.cross(b - a, c - a)
    norm = np.linalg.norm(normals, axis=1)
    ok = norm > 1e-12
    normals = normals[ok] / norm[ok, None]
    offsets = -np.einsum("ij,ij->i", normals, a[ok])
    pts = points_m[::max(1, len(points_m) // RANSAC_SCORE_POINTS)].astype(np.float32)
    best, best_count = 0, -1
    for start in range(0, len(normals), RANSAC_CHUNK):
        nn = normals[start:start + RANSAC_CHUNK].astype(np.float32)
        dist = np.abs(pts @ nn.T + offsets[start:start + RANSAC_CHUNK].astype(np.float32))
        counts = np.count_nonzero(dist < threshold_m, axis=0)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best, best_count = start + k, int(counts[k])
    if best_count < 0:
        raise TableNotFoundError("no plane through the points (all triplets degenerate)")
    return (normals[best].astype(float), float(offsets[best]),
            round(best_count * len(points_m) / len(pts)))


def fit_plane(points_base_m: NDArray[np.float64], depth_m: NDArray[np.floating],
              camera: CameraModel) -> tuple[NDArray[np.float64], float]:
    """RANSAC table plane of the snapshot's points (H, W, 3): ``(unit normal, offset)``,
    refined by least squares on the points within REFINE_BAND_M, normal toward the camera."""
    lo, hi = DEPTH_PASS_M
    # Every other pixel: at a desk camera's range (~1 mm per pixel at 0.6-1 m) that is
    # still finer than the 5 mm voxel grid, so the grid is as full, at a third the cost.
    grid = points_base_m[::PIXEL_STRIDE, ::PIXEL_STRIDE]
    depth = depth_m[::PIXEL_STRIDE, ::PIXEL_STRIDE]
    sel = (depth > lo) & (depth < hi)
    pts = grid[sel]
    if len(pts) < 250:
        raise TableNotFoundError(f"only {len(pts)} depth pixels in {lo}-{hi} m")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    cloud = cloud.voxel_down_sample(VOXEL_M)
    cloud, _ = cloud.remove_statistical_outlier(nb_neighbors=SOR_NEIGHBOURS,
                                                std_ratio=SOR_STD_RATIO)
    if len(cloud.points) < 100:
        raise TableNotFoundError("too few points after outlier removal")
    n, d, inliers = ransac_plane(np.asarray(cloud.points), threshold_m=RANSAC_THRESHOLD_M,
                                 iterations=RANSAC_ITERATIONS, seed=RANSAC_SEED)
    if inliers < 0.1 * len(cloud.points):
        raise TableNotFoundError(f"the best plane holds only {inliers} of "
                                 f"{len(cloud.points)} points")
    # A band around a tilted RANSAC plane cuts the noise asymmetrically and keeps the
    # tilt; re-selecting the band around each refined plane removes it in a few rounds.
    # Iterating until the band's point set stops changing makes the result nearly
    # independent of the RANSAC plane.
    previous = None
    for _ in range(REFINE_ROUNDS):
        sel = np.abs(pts @ n + d) < REFINE_BAND_M
        if previous is not None and np.array_equal(sel, previous):
            break
        previous = sel
        near = pts[sel]
        if len(near) < 100:
            break
        centre = near.mean(axis=0)
        _, _, vt = np.linalg.svd(near[:: max(1, len(near) // 20000)] - centre,
                                 full_matrices=False)
        n_new = vt[2] / np.linalg.norm(vt[2])
        n = n_new if n_new @ n >= 0 else -n_new
        d = -float(n @ centre)
    cam = camera.T_base_camera[:3, 3]
    if n @ cam + d < 0.0:
        n, d = -n, -d
    return n, d


def height_map(points_base_m: NDArray[np.float64], normal: NDArray[np.float64],
               offset_m: float) -> NDArray[np.float32]:
    """Signed height (m) of every pixel's point above the plane (NaN where no depth)."""
    h = points_base_m @ normal + offset_m
    return h.astype(np.float32)


def _largest_component(mask: NDArray[np.uint8]) -> NDArray[np.uint8]:
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
    if count <= 1:
        return np.zeros_like(mask)
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return (labels == best).astype(np.uint8)


def _refit_edge(pts_xy: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64],
                tol_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """A Huber line fit (point, direction) to the contour points near segment a-b."""
    ab = b - a
    length = float(np.linalg.norm(ab))
    if length < 1e-6:
        return None
    u = ab / length
    rel = pts_xy - a
    along = rel @ u
    across = rel @ np.array([-u[1], u[0]])
    sel = (np.abs(across) < tol_m) & (along > 0.1 * length) & (along < 0.9 * length)
    if np.count_nonzero(sel) < 5:
        return None
    line = cv2.fitLine(pts_xy[sel].astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01)
    direction = np.array([line[0, 0], line[1, 0]], dtype=float)
    point = np.array([line[2, 0], line[3, 0]], dtype=float)
    return point, direction


def _intersect(p1: NDArray[np.float64], d1: NDArray[np.float64], p2: NDArray[np.float64],
               d2: NDArray[np.float64]) -> NDArray[np.float64] | None:
    m = np.array([[d1[0], -d2[0]], [d1[1], -d2[1]]])
    if abs(np.linalg.det(m)) < 1e-6:
        return None
    s = np.linalg.solve(m, p2 - p1)
    return p1 + s[0] * d1


def estimate_table(points_base_m: NDArray[np.float64], depth_m: NDArray[np.floating],
                   camera: CameraModel) -> tuple[TableEstimate, NDArray[np.float32]]:
    """Fit the table and return it with the height map (m above the plane, NaN invalid)."""
    n, d = fit_plane(points_base_m, depth_m, camera)
    heights = height_map(points_base_m, n, d)
    with np.errstate(invalid="ignore"):
        band = (np.abs(heights) < TABLE_BAND_M).astype(np.uint8)
    band = cv2.morphologyEx(band, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    region = _largest_component(band)
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise TableNotFoundError("the plane has no image region")
    contour = max(contours, key=cv2.contourArea)
    # The table's image region: the hull of its contour, so that an object whose image
    # crosses the table's silhouette (a tall cup near an edge) still lies inside it.
    filled = np.zeros_like(region)
    cv2.fillConvexPoly(filled, cv2.convexHull(contour), 1)
    cpx = contour[:, 0, :]
    pts = points_base_m[cpx[:, 1], cpx[:, 0]]
    ok = np.all(np.isfinite(pts), axis=1)
    cpx, pts = cpx[ok], pts[ok]
    # Points on the plane, expressed in base x, y (the plane is near-horizontal).
    pts = pts - np.outer(pts @ n + d, n)
    xy = pts[:, :2]
    hull = cv2.convexHull(xy.astype(np.float32))
    perimeter = cv2.arcLength(hull, closed=True)
    poly = cv2.approxPolyDP(hull, 0.02 * perimeter, closed=True)[:, 0, :].astype(float)
    h_img, w_img = depth_m.shape
    on_border = ((cpx[:, 0] < BORDER_PX) | (cpx[:, 0] >= w_img - BORDER_PX)
                 | (cpx[:, 1] < BORDER_PX) | (cpx[:, 1] >= h_img - BORDER_PX))
    depth_med = float(np.median(depth_m[region > 0]))
    pixel_m = depth_med / camera.intrinsics.fx_px
    k = len(poly)
    lines = []
    observed = []
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        fit = _refit_edge(xy, a, b, tol_m=4.0 * pixel_m)
        ab = b - a
        u = ab / max(float(np.linalg.norm(ab)), 1e-9)
        rel = xy - a
        near = (np.abs(rel @ np.array([-u[1], u[0]])) < 4.0 * pixel_m)
        border_share = float(np.mean(on_border[near])) if np.any(near) else 1.0
        seen = border_share < 0.5
        if fit is None:
            point, direction = a, u
        else:
            point, direction = fit
            if direction @ u < 0:
                direction = -direction
        if seen:
            # Contour pixels are the last table pixels: the edge lies half a pixel beyond.
            outward = np.array([u[1], -u[0]]) if _ccw(poly) else np.array([-u[1], u[0]])
            point = point + 0.5 * pixel_m * outward
        lines.append((point, direction))
        observed.append(seen)
    corners = []
    for i in range(k):
        p = _intersect(*lines[i - 1], *lines[i])
        corners.append(poly[i] if p is None else p)
    corners_arr = np.asarray(corners)
    edges = tuple(TableEdge(tuple(map(float, corners_arr[i])),
                            tuple(map(float, corners_arr[(i + 1) % k])), observed[i])
                  for i in range(k))
    outline = as_ccw(corners_arr)
    if not _ccw(corners_arr):
        # as_ccw reversed the order; keep each edge's flag with the same segment.
        edges = tuple(TableEdge(e.end_xy_m, e.start_xy_m, e.observed) for e in reversed(edges))
    centre = outline.mean(axis=0)
    top_z = float(-(d + n[0] * centre[0] + n[1] * centre[1]) / n[2])
    estimate = TableEstimate(normal=tuple(map(float, n)), offset_m=d, top_z_m=top_z,
                             outline_xy_m=tuple((float(x), float(y)) for x, y in outline),
                             edges=edges, region=filled.astype(bool),
                             inliers=int(np.count_nonzero(region)))
    return estimate, heights


def _ccw(poly: NDArray[np.float64]) -> bool:
    x, y = poly[:, 0], poly[:, 1]
    return float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) > 0.0
