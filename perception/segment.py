"""Segmentation of what stands on the table: depth layering plus colour edges.

No trained weights. Per pixel we know its height above the table plane (``table``) and
its colour. The steps, all on the image grid:

1. A median-filtered height map (5 x 5 keeps steps sharp and cuts the D415 noise to a
   third) and a table colour model: the median chromaticity and brightness of the
   pixels lying ON the plane (the table dominates them). Shadows change brightness more
   than chromaticity, so the model allows a wide brightness range.
2. Object evidence: pixels raised above the plane (:data:`RAISED_M`) or whose colour is
   not the table's (a sheet of paper is flat on the table and only its colour shows it).
   Nothing here looks a colour up: a pixel only differs, or does not, from the table.
3. Markers: the evidence is cut along colour edges (Canny on L, a, b) and depth steps
   (a 3 x 3 height range over :data:`DEPTH_STEP_M`) into cores, one per candidate
   object; the table and the off-table area get their own markers.
4. A watershed on the colour image grows the markers to the object boundaries.
5. Regions split by shading are merged with their neighbours when height and colour
   agree; a region split by an object lying across it (a sheet under a ruler) is merged
   when its pieces match and the gap between them is covered by higher objects, or by
   one object touching both pieces that stands no lower than they do: the visible rim
   of a book around a sheet lying on it (the sheet's 0.5 mm cannot be told from depth)
   is the book's, whatever the sheet's yaw. Two raised pieces of one colour are joined
   when the gap between them stands at their height (a highlight across a pen).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

RAISED_M = 0.0012
"""Median height above the plane (m) that counts as standing on it: a 2 mm ruler is
found, a sheet (0.1-0.5 mm) is not (it is found by colour)."""
DEPTH_STEP_M = 0.003
"""Height range within 3 x 3 pixels (m) that marks a depth edge between layers."""
CHROMA_MIN_DIFF = 0.03
"""Least chromaticity distance from the table that counts as another colour."""
BRIGHTNESS_RANGE = (0.45, 1.45)
"""Brightness relative to the table's median that still counts as table (shadows), at
most; brighter than the table counts from BRIGHTER_MIN_DIFF where the table is even."""
BRIGHTER_MIN_DIFF = 0.15
"""Least relative brightening over the table's median that counts as another surface: a
sheet of paper on a pale desk top (0.8 grey) is 1.25 times as bright. Raised to six times
the table's own spread (its median absolute deviation, relative), as for chromaticity."""
MIN_CORE_PX = 12
"""Marker cores smaller than this (px) are noise."""
MIN_REGION_PX = 40
"""Regions smaller than this (px) are dropped."""
MERGE_HEIGHT_M = 0.0015
"""Neighbouring regions within this median height of each other may merge..."""
GREY_SATURATION = 0.04
"""Chromaticity distance from grey below which a colour counts as grey (hue undefined)."""
MERGE_HUE_DEG = 25.0
"""...when both are grey, or both coloured with hues this close: hue survives shading and
specular highlights (which add white), brightness and saturation do not."""
OCCLUDED_GAP_COVER = 0.85
"""Share of the gap between two pieces that higher objects must cover to join them."""

GAP_MAX_SHARE = 0.35
"""Two pieces are joined across a raised gap only if the gap is at most this share of
their joint area (a highlight across a pen, not the space between two objects)."""
GAP_MIN_RAISED = 0.6
"""Share of that gap's pixels that must stand at half the pieces' height: the hull of two
pieces of one long object adds slivers of table along its sides (a quarter in a pen
split in two), the space between two objects is all table."""

_BACKGROUND, _TABLE = 1, 2


@dataclass(frozen=True)
class Region:
    """One segmented region: its pixel mask (H, W bool), pixel count, median height above the
    plane (m), mean chromaticity (r, g) and brightness, and the bounding box (x, y, w, h)."""

    label: int
    mask: NDArray[np.bool_] = field(repr=False)
    area_px: int
    height_m: float
    chroma: tuple[float, float]
    brightness: float
    bbox: tuple[int, int, int, int]


@dataclass(frozen=True)
class Segmentation:
    """All object regions (the holder included) and the label image (0 none, 1 off-table,
    2 table, >= 3 a region's label)."""

    regions: tuple[Region, ...]
    labels: NDArray[np.int32] = field(repr=False)
    median_height_m: NDArray[np.float32] = field(repr=False)


def _median_heights(heights: NDArray[np.float32]) -> NDArray[np.float32]:
    filled = np.where(np.isfinite(heights), heights, 0.0).astype(np.float32)
    return cv2.medianBlur(filled, 5)


def _table_colour(rgb: NDArray[np.uint8], on_plane: NDArray[np.bool_]
                  ) -> tuple[NDArray[np.float32], NDArray[np.float32], float, float]:
    """Chromaticity (H, W, 2), brightness (H, W), the table's chroma (2,) and brightness."""
    f = rgb.astype(np.float32)
    s = f.sum(axis=2) + 1.0
    chroma = np.stack([f[:, :, 0] / s, f[:, :, 1] / s], axis=2)
    bright = s / 3.0
    sample = on_plane[::4, ::4]
    table_c = np.median(chroma[::4, ::4][sample], axis=0)
    table_v = float(np.median(bright[::4, ::4][sample]))
    return chroma, bright, table_c, table_v


def _colour_edges(lab: NDArray[np.uint8]) -> NDArray[np.bool_]:
    blurred = cv2.GaussianBlur(lab, (3, 3), 0)
    edges = cv2.Canny(blurred[:, :, 0], 20, 50) > 0
    for k in (1, 2):
        edges |= cv2.Canny(blurred[:, :, k], 10, 25) > 0
    return edges


def segment(rgb: NDArray[np.uint8], heights: NDArray[np.float32],
            table_region: NDArray[np.bool_]) -> Segmentation:
    """Segment the objects standing on (or lying flat on) the table; see the module note."""
    valid = np.isfinite(heights)
    hm = _median_heights(heights)
    on_plane = table_region & valid & (np.abs(hm) < 0.5 * RAISED_M)
    chroma, bright, table_c, table_v = _table_colour(rgb, on_plane)
    dist = np.linalg.norm(chroma - table_c, axis=2)
    spread = float(np.median(dist[on_plane][::4])) if np.any(on_plane) else 0.0
    lo, hi = BRIGHTNESS_RANGE
    if np.any(on_plane):
        ratio = bright[on_plane][::4] / max(table_v, 1e-6)
        hi = min(hi, 1.0 + max(BRIGHTER_MIN_DIFF, 6.0 * float(np.median(np.abs(ratio - 1.0)))))
    differs = (dist > max(CHROMA_MIN_DIFF, 6.0 * spread)) | (bright < lo * table_v) | (
        bright > hi * table_v)
    raised = hm > RAISED_M
    kernel = np.ones((3, 3), np.uint8)
    evidence = (raised | differs) & table_region & valid
    evidence = cv2.morphologyEx(evidence.astype(np.uint8), cv2.MORPH_OPEN, kernel) > 0

    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab)
    edges = _colour_edges(lab)
    step = (cv2.dilate(hm, kernel) - cv2.erode(hm, kernel)) > DEPTH_STEP_M
    core = evidence & ~edges & ~step
    core = cv2.erode(core.astype(np.uint8), np.ones((2, 2), np.uint8)) > 0
    count, comp, stats, _ = cv2.connectedComponentsWithStats(core.astype(np.uint8), 4)
    markers = np.zeros(heights.shape, np.int32)
    keep = np.nonzero(stats[1:, cv2.CC_STAT_AREA] >= MIN_CORE_PX)[0] + 1
    lut = np.zeros(count, np.int32)
    lut[keep] = np.arange(len(keep), dtype=np.int32) + 3
    markers = lut[comp]
    table_marker = table_region & ~cv2.dilate(evidence.astype(np.uint8), kernel,
                                              iterations=2).astype(bool)
    markers[table_marker] = _TABLE
    outside = ~cv2.dilate(table_region.astype(np.uint8), kernel, iterations=2).astype(bool)
    markers[outside] = _BACKGROUND
    cv2.watershed(np.ascontiguousarray(rgb[:, :, ::-1]), markers)
    # Watershed lines (-1) lie on the boundary, half on either side: left unassigned.
    markers[markers < 0] = 0
    return _regions(markers, hm, rgb, heights)


def region_stats(label: int, mask: NDArray[np.bool_], heights: NDArray[np.float32],
                 rgb: NDArray[np.uint8]) -> Region:
    """The Region of ``mask`` (H, W): its size, median height (m), colour and box."""
    h = heights[mask]
    h = h[np.isfinite(h)]
    ys, xs = np.nonzero(mask)
    x0, y0 = int(xs.min()), int(ys.min())
    bbox = (x0, y0, int(xs.max()) - x0 + 1, int(ys.max()) - y0 + 1)
    colour = rgb[mask].astype(np.float64).mean(axis=0)
    total = float(colour.sum()) + 1e-9
    return Region(label=label, mask=mask, area_px=int(mask.sum()),
                  height_m=float(np.median(h)) if h.size else 0.0,
                  chroma=(float(colour[0]) / total, float(colour[1]) / total),
                  brightness=total / 3.0, bbox=bbox)


def _union_box(a: Region, b: Region, pad: int) -> tuple[slice, slice]:
    x0 = max(0, min(a.bbox[0], b.bbox[0]) - pad)
    y0 = max(0, min(a.bbox[1], b.bbox[1]) - pad)
    x1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2]) + pad
    y1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3]) + pad
    return slice(y0, y1), slice(x0, x1)


def _boxes_touch(a: Region, b: Region, pad: int) -> bool:
    ax, ay, aw, ah = a.bbox
    bx, by, bw, bh = b.bbox
    return (ax - pad <= bx + bw and bx - pad <= ax + aw and ay - pad <= by + bh
            and by - pad <= ay + ah)


def _adjacent(a: Region, b: Region) -> bool:
    if not _boxes_touch(a, b, 2):
        return False
    box = _union_box(a, b, 2)
    grown = cv2.dilate(a.mask[box].astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    return bool(np.any(grown & b.mask[box]))


def _similar(a: Region, b: Region) -> bool:
    if abs(a.height_m - b.height_m) >= MERGE_HEIGHT_M:
        return False
    ca = np.subtract(a.chroma, 1.0 / 3.0)
    cb = np.subtract(b.chroma, 1.0 / 3.0)
    grey_a = np.hypot(*ca) < GREY_SATURATION
    grey_b = np.hypot(*cb) < GREY_SATURATION
    if grey_a or grey_b:
        return bool(grey_a and grey_b)
    hue = np.degrees(np.arctan2(ca[1], ca[0]) - np.arctan2(cb[1], cb[0]))
    return abs((hue + 180.0) % 360.0 - 180.0) < MERGE_HUE_DEG


def _gap_covered(a: Region, b: Region, higher: NDArray[np.bool_]) -> bool:
    box = _union_box(a, b, 1)
    both = a.mask[box] | b.mask[box]
    higher = higher[box]
    pts = cv2.findNonZero(both.astype(np.uint8))
    hull = cv2.convexHull(pts)
    filled = np.zeros(both.shape, np.uint8)
    cv2.fillConvexPoly(filled, hull, 1)
    gap = (filled > 0) & ~both
    gap = cv2.erode(gap.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    if not np.any(gap):
        return False
    return float(np.mean(higher[gap])) >= OCCLUDED_GAP_COVER


def _gap_level(a: Region, b: Region, heights: NDArray[np.float32]) -> bool:
    """Whether the gap between two raised pieces (their joint convex hull less both, at
    most GAP_MAX_SHARE of them) is mostly raised to at least half their height: one
    object that a highlight or a shading edge across it cut in two (a pen lit from the
    side), not two objects with the table between them."""
    floor_m = min(a.height_m, b.height_m)
    if floor_m < RAISED_M or not _boxes_touch(a, b, 2):
        return False
    box = _union_box(a, b, 1)
    both = a.mask[box] | b.mask[box]
    filled = np.zeros(both.shape, np.uint8)
    cv2.fillConvexPoly(filled, cv2.convexHull(cv2.findNonZero(both.astype(np.uint8))), 1)
    gap = (filled > 0) & ~both
    if not np.any(gap) or np.count_nonzero(gap) > GAP_MAX_SHARE * np.count_nonzero(both):
        return False
    with np.errstate(invalid="ignore"):
        raised = heights[box][gap] > 0.5 * floor_m
    return float(np.mean(raised)) >= GAP_MIN_RAISED


def _lying_on(a: Region, b: Region, regions: list[Region]) -> list[Region]:
    """Regions other than ``a`` and ``b`` touching both and standing no lower than either
    (within MERGE_HEIGHT_M): what may lie on the object that ``a`` and ``b`` are pieces of."""
    floor_m = max(a.height_m, b.height_m) - MERGE_HEIGHT_M
    return [r for r in regions if r is not a and r is not b and r.height_m >= floor_m
            and _adjacent(r, a) and _adjacent(r, b)]


def _regions(markers: NDArray[np.int32], hm: NDArray[np.float32], rgb: NDArray[np.uint8],
             heights: NDArray[np.float32]) -> Segmentation:
    labels = [int(v) for v in np.unique(markers) if v >= 3]
    regions = [region_stats(v, markers == v, heights, rgb) for v in labels]
    regions = [r for r in regions if r.area_px >= MIN_REGION_PX]
    merged = True
    while merged:
        merged = False
        for i in range(len(regions)):
            for j in range(i + 1, len(regions)):
                a, b = regions[i], regions[j]
                if not _similar(a, b):
                    continue
                join = _adjacent(a, b)
                if not join:
                    higher = np.zeros(a.mask.shape, bool)
                    for r in regions:
                        if r.height_m > max(a.height_m, b.height_m) + RAISED_M:
                            higher |= r.mask
                    join = _gap_covered(a, b, higher)
                if not join:
                    join = any(_gap_covered(a, b, r.mask) for r in _lying_on(a, b, regions))
                if not join:
                    join = _gap_level(a, b, heights)
                if join:
                    union = a.mask | b.mask
                    regions[i] = region_stats(a.label, union, heights, rgb)
                    del regions[j]
                    merged = True
                    break
            if merged:
                break
    out = np.where(markers >= 3, 0, markers).astype(np.int32)
    for r in regions:
        out[r.mask] = r.label
    return Segmentation(regions=tuple(regions), labels=out, median_height_m=hm)
