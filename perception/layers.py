"""Layered structure: which region is seen lying over which, from the image alone.

A sheet on a book is 0.5 mm above it (0.1 mm on a real desk), below what the D415's
depth resolves per region, so the height step cannot say that the sheet rests on the
book. The layering can: the sheet touches the book's visible part, and the book's
rectangle (fitted to what is visible of it, its rim around the sheet) holds the sheet.
``lying_over`` finds these pairs; ``perception.support`` then lets the upper object rest
on the lower one without a measurable step. ``split_flat_layers`` finds a sheet on a
sheet of the same colour from the averaged depth step.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from desk_tamp.perception.keypoints import APPROX_EPS_FRACTION, RegionGeometry, refit_polygon

OVER_MIN_INSIDE = 0.85
"""Share of the upper footprint's area that must lie in the lower one's fitted rectangle:
a sheet may hang over a book's edge a little, and the rectangle of a rim seen in thin
slivers is a few millimetres short."""
OVER_HEIGHT_TOL_M = 0.0015
"""The lower region may stand at most this much (m) higher than the upper one (noise of
the per-region median height; the same tolerance as segmentation's merge)."""
TOUCH_PX = 2
"""Regions whose masks come within this many pixels touch (watershed lines between
regions are one pixel wide)."""
LAYER_WINDOW_PX = 15
"""Side of the window (px) over which heights are averaged to find a sheet on a sheet:
the D415's 1.25 mm per-pixel noise at 0.93 m averages to 0.08 mm."""
LAYER_MIN_STEP_M = 0.0003
"""Least step (m) between the two levels of a sheet on a sheet: more than half the
simulated sheet's 0.5 mm collision thickness, over three times the averaged noise."""
LAYER_MIN_CONTRAST = 5.0
"""Least step over the levels' spread: a uniform tilt cut in two halves gives 3.5, noise
alone about 2.7, a sheet's edge about 6 (all with the window above)."""
LAYER_EDGE_TOL_PX = 6.0
"""Outline points within this many pixels of a side refit it: the averaged edge wanders
about 2.5 px (noise 0.08 mm against a 0.5 mm step ramped over the window)."""
LAYER_OPEN_PX = 9
"""Opening (px) that cuts the threads the noise leaves along the cut before the fit."""
LAYER_MIN_AREA_M2 = 0.9 * 0.148 * 0.105
"""Least area (m²) of the upper sheet: an A6 sheet (ISO 216, the smallest the classifier
calls paper) less a tenth for the pixels the averaging window blurs at its edge."""


def _window(a: tuple[int, int, int, int], b: tuple[int, int, int, int],
            pad: int) -> tuple[slice, slice] | None:
    """The image window holding both boxes (x, y, w, h) grown by ``pad``; None if apart."""
    x0, y0 = max(a[0], b[0]) - pad, max(a[1], b[1]) - pad
    x1, y1 = min(a[0] + a[2], b[0] + b[2]) + pad, min(a[1] + a[3], b[1] + b[3]) + pad
    if x0 >= x1 or y0 >= y1:
        return None
    x0, y0 = min(a[0], b[0]) - pad, min(a[1], b[1]) - pad
    x1, y1 = max(a[0] + a[2], b[0] + b[2]) + pad, max(a[1] + a[3], b[1] + b[3]) + pad
    return slice(max(y0, 0), y1), slice(max(x0, 0), x1)


def _share_inside(upper: RegionGeometry, lower: RegionGeometry) -> float:
    """Share of ``upper``'s footprint hull area inside ``lower``'s minimum-area rectangle."""
    c, s = np.cos(lower.yaw_rad), np.sin(lower.yaw_rad)
    half = 0.5 * np.array([[lower.length_m, lower.width_m], [-lower.length_m, lower.width_m],
                           [-lower.length_m, -lower.width_m], [lower.length_m, -lower.width_m]])
    rect = np.asarray(lower.centre_xy_m) + half @ np.array([[c, s], [-s, c]])
    hull = np.asarray(upper.hull_xy_m)
    # OpenCV's convex clipping in millimetres (float32 keeps 0.1 mm there).
    area, _ = cv2.intersectConvexConvex((1000 * rect).astype(np.float32),
                                        (1000 * hull).astype(np.float32))
    own = cv2.contourArea((1000 * hull).astype(np.float32))
    return float(area) / own if own > 0.0 else 0.0


def lying_over(masks: Sequence[NDArray[np.bool_]], bboxes_px: Sequence[tuple[int, int, int, int]],
               heights_m: Sequence[float], geometries: Sequence[RegionGeometry]
               ) -> list[tuple[int, ...]]:
    """For each region, the indices of the regions it is seen lying over.

    ``masks`` are image masks (H, W) with their bounding boxes (x, y, w, h, px),
    ``heights_m`` their median heights over the table (m), ``geometries`` their
    footprints. Region ``i`` lies over ``j`` when ``j``'s footprint is larger, the two
    touch in the image, ``j`` stands no higher than ``i`` (within
    :data:`OVER_HEIGHT_TOL_M`), and :data:`OVER_MIN_INSIDE` of ``i``'s footprint hull
    lies in ``j``'s rectangle (fitted to what is visible of ``j``, its rim around ``i``
    included).
    """
    kernel = np.ones((2 * TOUCH_PX + 1, 2 * TOUCH_PX + 1), np.uint8)
    out: list[tuple[int, ...]] = []
    for i, upper in enumerate(masks):
        below = []
        for j, lower in enumerate(masks):
            if j == i or geometries[j].hull_area_m2 <= geometries[i].hull_area_m2 \
                    or heights_m[j] > heights_m[i] + OVER_HEIGHT_TOL_M:
                continue
            if _share_inside(geometries[i], geometries[j]) < OVER_MIN_INSIDE:
                continue
            win = _window(bboxes_px[i], bboxes_px[j], TOUCH_PX)
            if win is None:
                continue
            if np.any((cv2.dilate(upper[win].astype(np.uint8), kernel) > 0) & lower[win]):
                below.append(j)
        out.append(tuple(below))
    return out


def _masked_mean(values: NDArray[np.float32], mask: NDArray[np.bool_], k: int
                 ) -> NDArray[np.float32]:
    """Mean of ``values`` over the ``mask`` pixels in each k x k window (NaN where none)."""
    m = mask.astype(np.float32)
    total = cv2.boxFilter(np.where(mask, values, 0.0).astype(np.float32), -1, (k, k),
                          normalize=False, borderType=cv2.BORDER_CONSTANT)
    count = cv2.boxFilter(m, -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0.5 * k * k, total / count, np.nan).astype(np.float32)


def _straightened(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The polygon of a thresholded sheet, its sides fitted to the ragged outline.

    The averaged height crosses the cut a few pixels either side of the true edge (the
    noise left after averaging); the hull's approxPolyDP corners (the paper's epsilon)
    with each side refitted to the outline (Huber, ``keypoints.refit_polygon``) average
    that out, and the filled polygon is the sheet.
    """
    opened = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN,
                              np.ones((LAYER_OPEN_PX, LAYER_OPEN_PX), np.uint8))
    if not np.any(opened):
        return mask
    contours, _ = cv2.findContours(opened, cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    outline = max(contours, key=len)[:, 0, :].astype(np.float64)
    hull = cv2.convexHull(outline.astype(np.float32))
    approx = cv2.approxPolyDP(hull, APPROX_EPS_FRACTION * cv2.arcLength(hull, True), True)
    corners = approx[:, 0, :].astype(np.float64)
    if len(corners) >= 3:
        corners = refit_polygon(corners, outline, tol_m=LAYER_EDGE_TOL_PX)
    filled = np.zeros(mask.shape, np.uint8)
    cv2.fillPoly(filled, [np.round(corners).astype(np.int32)], 1)
    return filled > 0


def split_flat_layers(mask: NDArray[np.bool_], heights_m: NDArray[np.float32], *,
                      pixel_m: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]] | None:
    """Split a flat region of one colour into the sheet lying on top and the sheet below.

    Two sheets of one colour show no colour edge; only the upper sheet's thickness
    (0.5 mm in the simulation) tells them apart, a third of the D415's per-pixel noise
    at 0.93 m. Averaged over :data:`LAYER_WINDOW_PX` squared pixels the noise drops
    below a fifth of the step. The region is cut at the height halfway between its low
    and high levels; the cut is a stack when the two levels differ by at least
    :data:`LAYER_MIN_STEP_M` and by :data:`LAYER_MIN_CONTRAST` times their spread (a
    tilt or noise gives a gradual ramp, a sheet an edge), and both parts are at least
    a sheet's size (:data:`LAYER_MIN_AREA_M2`). Returns (upper, lower) masks, or None.
    """
    ys, xs = np.nonzero(mask)
    if ys.size == 0:
        return None
    k = LAYER_WINDOW_PX
    y0, y1 = max(int(ys.min()) - k, 0), int(ys.max()) + k + 1
    x0, x1 = max(int(xs.min()) - k, 0), int(xs.max()) + k + 1
    sub = mask[y0:y1, x0:x1] & np.isfinite(heights_m[y0:y1, x0:x1])
    min_px = LAYER_MIN_AREA_M2 / (pixel_m * pixel_m)
    if np.count_nonzero(sub) < 2 * min_px:
        return None
    smooth = _masked_mean(heights_m[y0:y1, x0:x1], sub, k)
    inner = cv2.erode(sub.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
    inner &= np.isfinite(smooth)
    values = smooth[inner]
    if values.size < min_px:
        return None
    lo, hi = np.percentile(values, (5, 95))
    cut = 0.5 * (lo + hi)
    high = np.zeros(sub.shape, bool)
    high[inner] = smooth[inner] > cut
    count, comp, stats, _ = cv2.connectedComponentsWithStats(high.astype(np.uint8), 4)
    if count < 2:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    upper = comp == best
    band = np.ones((k, k), np.uint8)
    core_hi = (cv2.erode(upper.astype(np.uint8), band) > 0) & inner
    core_lo = (cv2.erode((inner & ~upper).astype(np.uint8), band) > 0) & inner
    if np.count_nonzero(core_hi) < 0.3 * min_px or np.count_nonzero(core_lo) < 0.1 * min_px:
        return None
    a, b = smooth[core_hi], smooth[core_lo]
    step = float(a.mean() - b.mean())
    spread = float(np.sqrt(0.5 * (a.var() + b.var())))
    if step < LAYER_MIN_STEP_M or step < LAYER_MIN_CONTRAST * spread:
        return None
    upper_full = sub & _straightened(upper)
    lower = sub & ~upper_full
    if np.count_nonzero(upper_full) < min_px or np.count_nonzero(lower) < 0.2 * min_px:
        return None
    out_u = np.zeros(mask.shape, bool)
    out_l = np.zeros(mask.shape, bool)
    out_u[y0:y1, x0:x1] = upper_full
    out_l[y0:y1, x0:x1] = lower & mask[y0:y1, x0:x1]
    return out_u, out_l
