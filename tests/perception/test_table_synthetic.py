"""The table plane, outline and edges on ray-cast desks, with no ruler in view."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.perception.camera import CameraModel, d415_intrinsics, top_down_T_base_camera
from desk_tamp.perception.detector import FrameGeometry, GeometricDetector
from desk_tamp.perception.table import estimate_table

from .synthetic import Box, synthetic_snapshot


def _edge_errors_m(edges, x_m, y_m) -> list[float]:
    """Distance of each observed edge's endpoints to the nearest true table side line."""
    out = []
    for e in edges:
        for x, y in (e.start_xy_m, e.end_xy_m):
            out.append(min(abs(x - x_m[0]), abs(x - x_m[1]), abs(y - y_m[0]), abs(y - y_m[1])))
    return out


def test_whole_desk_in_view_gives_four_observed_edges_within_2_mm() -> None:
    snap = synthetic_snapshot(noise_m=0.00125, seed=1)
    points = snap.camera.back_project(snap.depth_m)
    table, heights = estimate_table(points, snap.depth_m, snap.camera)
    assert len(table.edges) == 4
    assert all(e.observed for e in table.edges)
    assert max(_edge_errors_m(table.edges, (0.2, 0.8), (-0.45, 0.45))) < 0.002
    assert table.top_z_m == pytest.approx(0.0, abs=5e-4)
    assert np.nanmedian(np.abs(heights[snap.depth_m < 1.0])) < 0.002


def test_edges_beyond_the_image_are_reported_as_not_observed() -> None:
    # The paper's 0.74 m mount, shifted so that only the far edge (x = 0.8) is in view.
    cam = CameraModel(intrinsics=d415_intrinsics(),
                      T_base_camera=top_down_T_base_camera(above_xy_m=(0.6, 0.0), height_m=0.74))
    snap = synthetic_snapshot(camera=cam, noise_m=0.0008, seed=2)
    points = snap.camera.back_project(snap.depth_m)
    table, _ = estimate_table(points, snap.depth_m, cam)
    seen = [e for e in table.edges if e.observed]
    assert len(seen) == 1
    (edge,) = seen
    assert abs(edge.start_xy_m[0] - 0.8) < 0.002 and abs(edge.end_xy_m[0] - 0.8) < 0.002
    assert len(table.edges) - len(seen) == 3


def test_boxes_standing_on_the_table_are_segmented_and_measured() -> None:
    book = Box(x_m=(0.40, 0.64), y_m=(-0.30, -0.13), top_m=0.009, rgb=(150, 40, 30))
    eraser = Box(x_m=(0.60, 0.66), y_m=(0.20, 0.222), top_m=0.011, rgb=(240, 240, 230))
    sheet = Box(x_m=(0.30, 0.51), y_m=(0.0, 0.297), top_m=0.0001, rgb=(235, 235, 235))
    snap = synthetic_snapshot(boxes=(book, eraser, sheet), noise_m=0.00125, seed=4)
    points = snap.camera.back_project(snap.depth_m)
    table, heights = estimate_table(points, snap.depth_m, snap.camera)
    out = GeometricDetector().detect(snap, FrameGeometry(points, heights, table))
    labels = sorted(d.label for d in out.detections)
    assert labels == ["book", "eraser", "paper"]
    for d in out.detections:
        truth = {"book": book, "eraser": eraser, "paper": sheet}[d.label]
        cx, cy = np.mean(truth.x_m), np.mean(truth.y_m)
        assert abs(d.geometry.centre_xy_m[0] - cx) < 0.003
        assert abs(d.geometry.centre_xy_m[1] - cy) < 0.003


def test_ransac_plane_is_repeatable_and_finds_the_table() -> None:
    # Open3D's seeded RANSAC was not repeatable (its threads draw their own samples):
    # the same frame gave a different plane on every run, and a closed-loop run flipped.
    from desk_tamp.perception.table import ransac_plane

    rng = np.random.default_rng(3)
    table = np.c_[rng.uniform(0.2, 0.8, 4000), rng.uniform(-0.45, 0.45, 4000),
                  rng.normal(0.0, 0.001, 4000)]
    clutter = np.c_[rng.uniform(0.2, 0.8, 1500), rng.uniform(-0.45, 0.45, 1500),
                    rng.uniform(0.02, 0.1, 1500)]
    points = np.vstack([table, clutter])
    runs = [ransac_plane(points, threshold_m=0.01, iterations=300, seed=0) for _ in range(3)]
    assert all(np.array_equal(r[0], runs[0][0]) and r[1] == runs[0][1] for r in runs)
    n, d, inliers = runs[0]
    assert abs(abs(n[2]) - 1.0) < 1e-3 and abs(d) < 0.01  # within its 1 cm threshold
    assert inliers >= 3500
