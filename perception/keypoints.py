"""The paper's object geometry: minAreaRect for small objects, convex hull + approxPolyDP
keypoints for rulers, triangles, paper and books, all on 3-D points from depth.

Every region's pixels are back-projected with their measured depth into the base
frame; the geometry is computed on their (x, y). A pixel centre lies half a pixel
inside the true outline, so lengths and widths get one pixel footprint
(``depth / fx``) added. Keypoints come from approxPolyDP with epsilon = 0.02 x the
hull's perimeter, as in the paper; each side is then refitted to the outline points
along it (Huber line fit) and the corners re-intersected, which makes the yaw of a
long, thin ruler or a triangle's legs accurate to a fraction of a degree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

APPROX_EPS_FRACTION = 0.02
"""approxPolyDP epsilon as a fraction of the hull perimeter (the paper's value)."""


REFIT_MAX_SHIFT = 3.0
"""A refitted corner may move at most this many side tolerances from its approxPolyDP
place (a pixel's rounding moves it about one)."""


@dataclass(frozen=True)
class RegionGeometry:
    """A region's footprint in the base frame.

    ``centre_xy_m``/``yaw_rad``/``length_m``/``width_m``: the minimum-area rectangle
    (length along yaw, yaw in (-pi/2, pi/2]); ``keypoints_xy_m``: the refined
    approxPolyDP corners (CCW); ``hull_area_m2``; ``fill``: hull area over rectangle
    area (1 for a rectangle, 0.5 for a right triangle); ``pixel_m``: pixel footprint.
    """

    centre_xy_m: tuple[float, float]
    yaw_rad: float
    length_m: float
    width_m: float
    keypoints_xy_m: tuple[tuple[float, float], ...]
    hull_xy_m: tuple[tuple[float, float], ...]
    hull_area_m2: float
    fill: float
    pixel_m: float

    @property
    def aspect(self) -> float:
        """Length over width of the minimum-area rectangle."""
        return self.length_m / max(self.width_m, 1e-9)


def _rect_pose(rect: tuple[tuple[float, float], tuple[float, float], float]
               ) -> tuple[tuple[float, float], float, float, float]:
    (cx, cy), (w, h), angle_deg = rect
    yaw = math.radians(angle_deg)
    length, width = w, h
    if h > w:
        yaw += math.pi / 2.0
        length, width = h, w
    yaw = (yaw + math.pi / 2.0) % math.pi - math.pi / 2.0
    return (float(cx), float(cy)), yaw, float(length), float(width)


def refit_polygon(vertices: NDArray[np.float64], points: NDArray[np.float64], *,
                  tol_m: float) -> NDArray[np.float64]:
    """Refit each side of a polygon to the outline ``points`` near it and re-intersect.

    Only the middle 80 % of each side's points are used (corners are rounded by pixel
    sampling). A side with fewer than 5 points keeps its original line, and a corner the
    refitted sides would move by more than REFIT_MAX_SHIFT x ``tol_m`` keeps its place
    (points of an inner outline, such as the rim of a book around a sheet, can pull a
    side askew).
    """
    k = len(vertices)
    lines = []
    for i in range(k):
        a, b = vertices[i], vertices[(i + 1) % k]
        ab = b - a
        length = float(np.linalg.norm(ab))
        u = ab / max(length, 1e-12)
        rel = points - a
        along = rel @ u
        across = rel @ np.array([-u[1], u[0]])
        sel = (np.abs(across) < tol_m) & (along > 0.1 * length) & (along < 0.9 * length)
        if np.count_nonzero(sel) >= 5:
            f = cv2.fitLine(points[sel].astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01)
            d = np.array([f[0, 0], f[1, 0]], dtype=float)
            p = np.array([f[2, 0], f[3, 0]], dtype=float)
            lines.append((p, d if d @ u >= 0 else -d))
        else:
            lines.append((a, u))
    out = []
    for i in range(k):
        (p1, d1), (p2, d2) = lines[i - 1], lines[i]
        m = np.array([[d1[0], -d2[0]], [d1[1], -d2[1]]])
        if abs(np.linalg.det(m)) < 1e-6:
            out.append(vertices[i])
            continue
        s = np.linalg.solve(m, p2 - p1)
        corner = p1 + s[0] * d1
        far = float(np.linalg.norm(corner - vertices[i])) > REFIT_MAX_SHIFT * tol_m
        out.append(vertices[i] if far else corner)
    return np.asarray(out)


def _offset_outward(poly: NDArray[np.float64], dist_m: float) -> NDArray[np.float64]:
    """Move every side of a CCW convex polygon outward by ``dist_m``."""
    k = len(poly)
    lines = []
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        u = (b - a) / max(float(np.linalg.norm(b - a)), 1e-12)
        normal = np.array([u[1], -u[0]])
        lines.append((a + dist_m * normal, u))
    out = []
    for i in range(k):
        (p1, d1), (p2, d2) = lines[i - 1], lines[i]
        m = np.array([[d1[0], -d2[0]], [d1[1], -d2[1]]])
        if abs(np.linalg.det(m)) < 1e-9:
            out.append(poly[i])
        else:
            s = np.linalg.solve(m, p2 - p1)
            out.append(p1 + s[0] * d1)
    return np.asarray(out)


def _ccw(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    x, y = poly[:, 0], poly[:, 1]
    area = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return poly if area >= 0.0 else poly[::-1]


def region_geometry(mask: NDArray[np.bool_], points_base_m: NDArray[np.float64],
                    depth_m: NDArray[np.floating], fx_px: float) -> RegionGeometry | None:
    """The footprint of one region from its pixels' 3-D points; None if too few points."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    outline_px = np.concatenate([c[:, 0, :] for c in contours], axis=0)
    pts = points_base_m[outline_px[:, 1], outline_px[:, 0], :2]
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 8:
        return None
    depth = float(np.median(depth_m[mask][depth_m[mask] > 0]))
    pixel_m = depth / fx_px
    hull = cv2.convexHull(pts.astype(np.float32))[:, 0, :].astype(float)
    rect = cv2.minAreaRect(hull.astype(np.float32))
    centre, yaw, length, width = _rect_pose(rect)
    length += pixel_m
    width += pixel_m
    perimeter = cv2.arcLength(hull.astype(np.float32).reshape(-1, 1, 2), closed=True)
    approx = cv2.approxPolyDP(hull.astype(np.float32).reshape(-1, 1, 2),
                              APPROX_EPS_FRACTION * perimeter, closed=True)[:, 0, :]
    keypoints = _ccw(approx.astype(float))
    if len(keypoints) >= 3:
        keypoints = refit_polygon(keypoints, pts, tol_m=3.0 * pixel_m)
        keypoints = _offset_outward(_ccw(keypoints), 0.5 * pixel_m)
    hull_area = float(cv2.contourArea(_offset_outward(_ccw(hull), 0.5 * pixel_m)
                                      .astype(np.float32)))
    fill = hull_area / max(length * width, 1e-12)
    return RegionGeometry(centre_xy_m=centre, yaw_rad=yaw, length_m=length, width_m=width,
                          keypoints_xy_m=tuple((float(x), float(y)) for x, y in keypoints),
                          hull_xy_m=tuple((float(x), float(y)) for x, y in hull),
                          hull_area_m2=hull_area, fill=fill, pixel_m=pixel_m)


def quad_pose(corners: NDArray[np.float64]) -> tuple[tuple[float, float], float, float, float]:
    """Centre, yaw (of the long sides, in (-pi/2, pi/2]), length and width of a quadrilateral
    from its four corners (CCW), averaging opposite sides."""
    c = np.asarray(corners, dtype=float)
    sides = [c[(i + 1) % 4] - c[i] for i in range(4)]
    lens = [float(np.linalg.norm(s)) for s in sides]
    long_pair = (0, 2) if lens[0] + lens[2] >= lens[1] + lens[3] else (1, 3)
    short_pair = (1, 3) if long_pair == (0, 2) else (0, 2)
    d = sides[long_pair[0]] - sides[long_pair[1]]  # opposite sides point opposite ways
    yaw = math.atan2(d[1], d[0])
    yaw = (yaw + math.pi / 2.0) % math.pi - math.pi / 2.0
    length = 0.5 * (lens[long_pair[0]] + lens[long_pair[1]])
    width = 0.5 * (lens[short_pair[0]] + lens[short_pair[1]])
    centre = c.mean(axis=0)
    return (float(centre[0]), float(centre[1])), yaw, length, width


def triangle_pose(corners: NDArray[np.float64]
                  ) -> tuple[tuple[float, float], float, float, float]:
    """Pose of a right triangle from its three corners, in the scene's convention
    (``desk_tamp.geometry.right_triangle``: right angle at local (-L/2, -W/2), the
    length leg along +x, the width leg along +y): centre of the bounding box, yaw,
    length (longer leg) and width (shorter leg)."""
    c = np.asarray(corners, dtype=float)
    best, right = -1.0, 0
    for i in range(3):
        a, b = c[(i + 1) % 3] - c[i], c[(i + 2) % 3] - c[i]
        cos = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-12)
        if best < 0 or cos < best:
            best, right = cos, i
    p0 = c[right]
    legs = [c[(right + 1) % 3] - p0, c[(right + 2) % 3] - p0]
    lens = [float(np.linalg.norm(v)) for v in legs]
    order = (0, 1) if lens[0] >= lens[1] else (1, 0)
    x_leg, y_leg = legs[order[0]], legs[order[1]]
    x_axis = x_leg / lens[order[0]]
    left_handed = x_axis[0] * y_leg[1] - x_axis[1] * y_leg[0] < 0.0
    if left_handed and abs(lens[0] - lens[1]) < 0.1 * max(lens):
        # A 45-degree triangle: the legs are interchangeable; take the one that puts the
        # other leg on +y (a mirrored 30-degree triangle cannot be fixed this way).
        x_leg, y_leg = y_leg, x_leg
        order = (order[1], order[0])
        x_axis = x_leg / lens[order[0]]
    y_axis = np.array([-x_axis[1], x_axis[0]])
    length, width = lens[order[0]], lens[order[1]]
    centre = p0 + 0.5 * length * x_axis + 0.5 * width * y_axis
    yaw = math.atan2(x_axis[1], x_axis[0])
    return (float(centre[0]), float(centre[1])), yaw, length, width
