"""The ``Detector`` interface and the default, weights-free geometric detector.

A detector turns one snapshot (with the table already fitted) into detections: a mask,
a class label and the footprint geometry per object, plus the pen holder. Everything
after it (support relations, the Scene) is shared by every backend.

The default :class:`GeometricDetector` segments by depth layering and colour edges
(``perception.segment``), measures each region from its 3-D points
(``perception.keypoints``), infers what it rests on (``perception.support``) and
classifies it by geometry alone (``perception.classify``). The pen holder is the tall,
round region (a cup): a circle is fitted to its wall and rim points; whatever lies
inside that circle (its floor, pens standing in it) belongs to the holder and is not
reported as a desk object. What protrudes above the rim is reported separately, as the
holder's contents (``perception.holder_contents``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from desk_tamp.perception.classify import THIN_M, classify
from desk_tamp.perception.holder_contents import HolderItem, holder_contents
from desk_tamp.perception.keypoints import RegionGeometry, region_geometry
from desk_tamp.perception.layers import lying_over, split_flat_layers
from desk_tamp.perception.segment import Region, region_stats, segment
from desk_tamp.perception.snapshot import Snapshot
from desk_tamp.perception.support import Footprint, infer_supports, support_top_m
from desk_tamp.perception.table import TableEstimate
from desk_tamp.scene.model import Kind

HOLDER_LABEL = "pen_holder"
UNKNOWN_LABEL = "unknown"
HOLDER_MIN_HEIGHT_M = 0.03
"""A cup stands at least this tall (its 90th-percentile height over the table)."""
SOLID_MIN_HEIGHT_M = 0.004
"""Regions at least this tall are measured on their solid part only (see _solid_part)."""
SOLID_FRACTION = 0.4
"""Share of a region's median height a pixel must reach to count as its solid part."""
HOLDER_MIN_ROUNDNESS = 0.6
"""Hull area over the fitted circle's area for a round cup."""
RIM_SECTORS = 24
"""Angular sectors (15 degrees each) the cup's rim is measured in (see _rim)."""
RIM_SECTOR_MIN_PX = 3
"""Wall pixels a sector needs to count."""
RIM_RANSAC_ITERATIONS = 300
"""Three-point circle hypotheses tried on the wall points (see _ransac_centre)."""
RIM_INLIER_M = 0.002
"""Distance from a hypothesis circle (m) within which a wall point supports it: the
cup's rim and outer wall, seen from above, lie on one circle in xy, whatever stands in it."""
RIM_RANSAC_SEED = 0
"""Seed of the circle RANSAC's own generator (same frame, same cup)."""
HOLDER_MIN_RADIUS_M = 0.03
"""A pen holder is at least this wide in radius (m): office pen cups are 60-100 mm across.
A pen standing upright in it, tall and round too, is at most 8 mm; one leaning on its
wall spreads its points 20 mm about their circle (C321)."""


@dataclass(frozen=True)
class _MaskOnly:
    """A pixel set standing in for a segmented region (only its mask is read)."""

    mask: NDArray[np.bool_]


@dataclass(frozen=True)
class FrameGeometry:
    """What every detector gets besides the snapshot: base-frame points (H, W, 3, m), the
    height above the table plane (H, W, m, NaN where no depth), and the fitted table."""

    points_base_m: NDArray[np.float64] = field(repr=False)
    heights_m: NDArray[np.float32] = field(repr=False)
    table: TableEstimate


@dataclass(frozen=True)
class Detection:
    """One detected object: ``label`` (a Kind value, "pen_holder" or "unknown"), its image
    mask, footprint geometry, top height above the table (m), the classifier's reason,
    and the detections (indices into the same ``DetectorOutput.detections``) it is seen
    lying over (``perception.layers``)."""

    label: str
    mask: NDArray[np.bool_] = field(repr=False)
    geometry: RegionGeometry
    top_m: float
    reason: str
    over: tuple[int, ...] = ()

    @property
    def kind(self) -> Kind | None:
        """The object class, or None for the holder and unknown regions."""
        return Kind(self.label) if self.label in Kind.__members__.values() else None


@dataclass(frozen=True)
class HolderDetection:
    """The pen holder: centre (base xy, m), outer radius (m), rim height (m), image mask."""

    x_m: float
    y_m: float
    radius_m: float
    height_m: float
    mask: NDArray[np.bool_] = field(repr=False)


@dataclass(frozen=True)
class DetectorOutput:
    """A detector's result: the desk objects (any label), the pen holder if seen, and the
    objects seen standing in it (protruding above its rim)."""

    detections: tuple[Detection, ...]
    holder: HolderDetection | None
    name: str
    in_holder: tuple[HolderItem, ...] = ()


class Detector(Protocol):
    """Turns a snapshot into detections. ``name`` labels every output that used it."""

    name: str

    def detect(self, snapshot: Snapshot, frame: FrameGeometry) -> DetectorOutput:
        """Detect the desk objects and the pen holder in one snapshot."""
        ...


def _fit_circle(xy: NDArray[np.float64]) -> tuple[float, float, float]:
    """Kasa least-squares circle (cx, cy, r) through points (N, 2)."""
    a = np.c_[2.0 * xy, np.ones(len(xy))]
    b = np.sum(xy * xy, axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = sol[0], sol[1]
    r = math.sqrt(max(sol[2] + cx * cx + cy * cy, 0.0))
    return float(cx), float(cy), r


def _cup_mask(region: Region, frame: FrameGeometry, centre_xy_m: tuple[float, float],
              radius_m: float) -> NDArray[np.bool_]:
    """``region``'s mask joined with every pixel within the fitted circle standing a cup's
    height tall: a cup lit from the side shows its rim and walls in shades that colour
    edges cut apart, and the watershed may give part of its wall the table's label. Other
    regions are not joined (a pen leaning in the cup would join the cup's floor)."""
    with np.errstate(invalid="ignore"):
        wall = frame.heights_m > HOLDER_MIN_HEIGHT_M
    xy = frame.points_base_m[:, :, :2]
    return region.mask | (wall & (np.hypot(xy[:, :, 0] - centre_xy_m[0],
                                           xy[:, :, 1] - centre_xy_m[1]) < radius_m))


def _holder(region: Region, frame: FrameGeometry) -> HolderDetection | None:
    """The pen holder if ``region`` is a tall round cup, else None."""
    return _holder_from_mask(region.mask, frame)


def _tall_components(frame: FrameGeometry) -> list[NDArray[np.bool_]]:
    """The 8-connected pixel sets standing at least HOLDER_MIN_HEIGHT_M above the table
    (their median-filtered height), largest first: the cup seen from depth alone, for
    when the colour segmentation lost it (a ruler leaning out of the cup over the table
    edge lets the off-table marker flood the cup's walls, whose depth steps leave them
    almost no marker cores of their own: C423 at 0917a3d)."""
    with np.errstate(invalid="ignore"):
        heights = cv2.medianBlur(np.nan_to_num(frame.heights_m, nan=0.0).astype(np.float32), 5)
        tall = (heights > HOLDER_MIN_HEIGHT_M) & np.isfinite(frame.heights_m)
    _, comp, stats, _ = cv2.connectedComponentsWithStats(tall.astype(np.uint8), connectivity=8)
    order = np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1
    return [comp == k for k in order]


def _ransac_centre(xy_m: NDArray[np.float64]) -> tuple[float, float]:
    """The cup's centre (base xy, m) from its wall points (N, 2): the three-point circle
    of radius HOLDER_MIN_RADIUS_M..2.5x that with the most points within RIM_INLIER_M,
    refitted (Kasa) on those points. A plain least-squares fit over all points is pulled
    towards a triangle leaning out of the cup (7 mm in C432 at 0917a3d); the rim and the
    outer wall are most of the points on any one circle."""
    rng = np.random.default_rng(RIM_RANSAC_SEED)
    best: NDArray[np.bool_] | None = None
    best_count = 0
    for _ in range(RIM_RANSAC_ITERATIONS):
        p = xy_m[rng.choice(len(xy_m), 3, replace=False)]
        a = np.c_[2.0 * p, np.ones(3)]
        if abs(np.linalg.det(a)) < 1e-12:
            continue
        sol = np.linalg.solve(a, np.sum(p * p, axis=1))
        r2 = sol[2] + sol[0] ** 2 + sol[1] ** 2
        if r2 <= 0.0:
            continue
        r = math.sqrt(r2)
        if not HOLDER_MIN_RADIUS_M <= r <= 2.5 * HOLDER_MIN_RADIUS_M:
            continue
        inliers = np.abs(np.hypot(xy_m[:, 0] - sol[0], xy_m[:, 1] - sol[1]) - r) < RIM_INLIER_M
        count = int(np.count_nonzero(inliers))
        if count > best_count:
            best, best_count = inliers, count
    if best is None or best_count < 30:
        cx, cy, _ = _fit_circle(xy_m)
        return cx, cy
    cx, cy, _ = _fit_circle(xy_m[best])
    return cx, cy


def _rim(offsets_m: NDArray[np.float64], heights_m: NDArray[np.floating], *,
         fallback_top_m: float) -> tuple[float, float]:
    """The cup's outer radius (m) and rim height (m) from its wall points: ``offsets_m``
    (N, 2) from the fitted centre, ``heights_m`` (N,) above the table. Per
    RIM_SECTORS angular sector, the 98th-percentile distance and height; the medians
    over the sectors holding points. A ruler or triangle leaning out of the cup covers a
    few sectors only, so it moves neither (read over all points, it gave C423's cup
    51.5 mm radius and 125 mm height, truth 45 and 100). ``fallback_top_m`` is returned
    as the height when fewer than half the sectors hold points (a cup seen in part)."""
    dist = np.hypot(offsets_m[:, 0], offsets_m[:, 1])
    sector = ((np.arctan2(offsets_m[:, 1], offsets_m[:, 0]) + math.pi)
              / (2.0 * math.pi) * RIM_SECTORS).astype(int) % RIM_SECTORS
    radii, tops = [], []
    for k in range(RIM_SECTORS):
        inside = sector == k
        if np.count_nonzero(inside) >= RIM_SECTOR_MIN_PX:
            radii.append(float(np.percentile(dist[inside], 98)))
            tops.append(float(np.percentile(heights_m[inside], 98)))
    if len(radii) < RIM_SECTORS // 2:
        return float(np.percentile(dist, 98)), fallback_top_m
    return float(np.median(radii)), float(np.median(tops))


def _holder_from_mask(mask: NDArray[np.bool_], frame: FrameGeometry) -> HolderDetection | None:
    """The pen holder if the pixels of ``mask`` are a tall round cup, else None."""
    region = _MaskOnly(mask)
    h = frame.heights_m[region.mask]
    h = h[np.isfinite(h)]
    if h.size < 50:
        return None
    top = float(np.percentile(h, 98))
    if float(np.percentile(h, 90)) < HOLDER_MIN_HEIGHT_M:
        return None
    wall = region.mask & (frame.heights_m > 0.5 * top)
    xy = frame.points_base_m[wall][:, :2]
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if len(xy) < 30:
        return None
    wall_h = frame.heights_m[wall]
    wall_h = wall_h[np.all(np.isfinite(frame.points_base_m[wall][:, :2]), axis=1)]
    cx, cy = _ransac_centre(xy)
    radius, top = _rim(xy - np.array([cx, cy]), wall_h, fallback_top_m=top)
    if radius < HOLDER_MIN_RADIUS_M:
        return None
    mask = _cup_mask(region, frame, (cx, cy), radius)
    all_xy = frame.points_base_m[mask][:, :2]
    all_xy = all_xy[np.all(np.isfinite(all_xy), axis=1)]
    hull_area = float(cv2.contourArea(cv2.convexHull(all_xy.astype(np.float32))))
    if hull_area < HOLDER_MIN_ROUNDNESS * math.pi * radius * radius:
        return None
    return HolderDetection(x_m=cx, y_m=cy, radius_m=radius, height_m=top, mask=mask)


def _solid_part(region: Region, heights_m: NDArray[np.float32]) -> NDArray[np.bool_]:
    """The pixels of a raised region that stand at least SOLID_FRACTION of its height above
    the table: boundary pixels the watershed gave it that really show the table go."""
    if region.height_m < SOLID_MIN_HEIGHT_M:
        return region.mask
    with np.errstate(invalid="ignore"):
        solid = region.mask & (heights_m >= SOLID_FRACTION * region.height_m)
    return solid if np.count_nonzero(solid) >= 0.5 * region.area_px else region.mask


class GeometricDetector:
    """The default detector: depth layering + colour edges, classes by geometry only."""

    name = "geometric (no trained weights)"

    def detect(self, snapshot: Snapshot, frame: FrameGeometry) -> DetectorOutput:
        """Segment, measure, infer supports and classify (see the module note)."""
        seg = segment(snapshot.rgb, frame.heights_m, frame.table.region)
        fx = snapshot.camera.intrinsics.fx_px
        regions, stacked = _split_sheet_stacks(seg.regions, snapshot, frame)
        holder = None
        for tall in _tall_components(frame):
            holder = _holder_from_mask(tall, frame)
            if holder is not None:
                break
        if holder is None:
            for region in sorted(regions, key=lambda r: -r.height_m):
                holder = _holder(region, frame)
                if holder is not None:
                    break
        items: list[tuple[Region, RegionGeometry, float]] = []
        for region in regions:
            if holder is not None and not np.any(region.mask & ~holder.mask):
                continue
            geo = region_geometry(_solid_part(region, frame.heights_m), frame.points_base_m,
                                  snapshot.depth_m, fx)
            if geo is None:
                continue
            if holder is not None and math.hypot(geo.centre_xy_m[0] - holder.x_m,
                                                 geo.centre_xy_m[1] - holder.y_m) \
                    < holder.radius_m:
                continue  # the cup's floor, or something standing in the cup
            items.append((region, geo, region.height_m))
        areas = [g.hull_area_m2 for _, g, _ in items]
        over = lying_over([r.mask for r, _, _ in items], [r.bbox for r, _, _ in items],
                          [top for _, _, top in items], [g for _, g, _ in items])
        index = {r.label: k for k, (r, _, _) in enumerate(items)}
        for upper, lower in stacked:
            if upper in index and lower in index:
                k = index[upper]
                over[k] = tuple(sorted({*over[k], index[lower]}))
        # Provisional supports: any larger region below may hold a smaller one.
        feet = [Footprint(g.centre_xy_m, top, g.hull_xy_m, True, over[i])
                for i, (_, g, top) in enumerate(items)]
        provisional = []
        for i in range(len(feet)):
            allowed = [Footprint(f.centre_xy_m, f.top_m, f.hull_xy_m, areas[j] > areas[i],
                                 f.over) for j, f in enumerate(feet)]
            provisional.append(infer_supports(allowed)[i])
        detections = []
        for i, (region, geo, top) in enumerate(items):
            height = top - support_top_m(feet, provisional, i)
            c = classify(geo, height)
            label = c.kind.value if c.kind is not None else UNKNOWN_LABEL
            detections.append(Detection(label=label, mask=region.mask, geometry=geo,
                                        top_m=top, reason=c.reason, over=over[i]))
        return detector_output(detections, holder=holder, frame=frame, name=self.name)


def _split_sheet_stacks(regions: tuple[Region, ...], snapshot: Snapshot,
                        frame: FrameGeometry) -> tuple[list[Region], list[tuple[int, int]]]:
    """Regions with every flat one of one colour split where a sheet lies on a sheet
    (``perception.layers.split_flat_layers``), and the (upper, lower) label pairs."""
    out: list[Region] = []
    pairs: list[tuple[int, int]] = []
    next_label = max((r.label for r in regions), default=2) + 1
    fx = snapshot.camera.intrinsics.fx_px
    for region in regions:
        if region.height_m >= THIN_M:
            out.append(region)
            continue
        depth = snapshot.depth_m[region.mask]
        depth = depth[depth > 0]
        if depth.size == 0:
            out.append(region)
            continue
        split = split_flat_layers(region.mask, frame.heights_m,
                                  pixel_m=float(np.median(depth)) / fx)
        if split is None:
            out.append(region)
            continue
        upper, lower = split
        out.append(region_stats(next_label, upper, frame.heights_m, snapshot.rgb))
        out.append(region_stats(region.label, lower, frame.heights_m, snapshot.rgb))
        pairs.append((next_label, region.label))
        next_label += 1
    return out, pairs


def detector_output(detections: list[Detection], *, holder: HolderDetection | None,
                    frame: FrameGeometry, name: str) -> DetectorOutput:
    """A detector's output: its detections, the holder, and what protrudes from the holder.

    Shared by every detector: what stands in the cup is read from the depth inside the
    detected holder (:mod:`desk_tamp.perception.holder_contents`), whatever found the cup.
    """
    contents: tuple[HolderItem, ...] = ()
    if holder is not None:
        contents = holder_contents(cup_xy_m=(holder.x_m, holder.y_m),
                                   radius_m=holder.radius_m, rim_m=holder.height_m,
                                   points_base_m=frame.points_base_m,
                                   heights_m=frame.heights_m)
    return DetectorOutput(detections=tuple(detections), holder=holder, name=name,
                          in_holder=contents)
