"""Footprint sizes from outlines: the median side fit, the watershed lines' pixels given
to the objects they show, and both on rendered frames (issue 17, closed loop: pens were
seen 2 mm too wide, books and rulers 1 mm too small)."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from desk_tamp.perception.evaluate import score_scene
from desk_tamp.perception.keypoints import region_geometry
from desk_tamp.perception.pipeline import PerceptionResult, perceive_scene
from desk_tamp.perception.segment import assign_boundary_lines
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.model import Kind, Scene

PIXEL_M = 0.0015
DEPTH_M = 0.92


def _noisy_rectangle(*, length_m: float, width_m: float, yaw_rad: float, sigma_m: float,
                     seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A rectangle's mask on a 1.5 mm pixel grid (pixel centres inside it), its pixels'
    base points with sideways noise ``sigma_m`` (what depth noise does off-axis), depth."""
    n = 160
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[0:n, 0:n]
    ox, oy = rng.uniform(0.0, 1.0, 2)  # where the rectangle falls on the pixel grid
    px = (xs - n / 2 + ox) * PIXEL_M
    py = (ys - n / 2 + oy) * PIXEL_M
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    along, across = c * px + s * py, -s * px + c * py
    mask = (np.abs(along) < length_m / 2) & (np.abs(across) < width_m / 2)
    points = np.stack([px + rng.normal(0.0, sigma_m, px.shape),
                       py + rng.normal(0.0, sigma_m, py.shape), np.zeros_like(px)], axis=2)
    return mask, points, np.full(px.shape, DEPTH_M, np.float32)


@pytest.mark.parametrize("yaw_deg", [0.0, 17.0, 40.0, 90.0])
def test_rectangle_size_is_not_biased_by_noisy_outline_points(yaw_deg: float) -> None:
    # 0.35 mm is the sideways scatter of 1.25 mm depth noise 0.25 m off the optical axis;
    # the hull of the outline takes the farthest points (about +1 mm on the width).
    errors = []
    for seed in range(12):
        mask, points, depth = _noisy_rectangle(length_m=0.08, width_m=0.016,
                                               yaw_rad=math.radians(yaw_deg),
                                               sigma_m=0.00035, seed=seed)
        geo = region_geometry(mask, points, depth, DEPTH_M / PIXEL_M)
        assert geo is not None
        errors.append((geo.length_m - 0.08, geo.width_m - 0.016))
    mean_length, mean_width = np.mean(errors, axis=0)
    assert abs(mean_width) < 0.0005, f"width off by {1000 * mean_width:+.2f} mm"
    assert abs(mean_length) < 0.0005, f"length off by {1000 * mean_length:+.2f} mm"


def test_boundary_line_pixels_go_to_the_object_they_show() -> None:
    grey, red, blue = (120, 120, 120), (200, 30, 30), (30, 30, 200)
    rgb = np.zeros((20, 30, 3), np.uint8)
    rgb[:] = grey
    rgb[5:15, 5:12] = red    # object A; its last column (x = 11) lies on the line
    rgb[5:15, 12:25] = blue  # object B, touching A on the line (x = 12)
    markers = np.full((20, 30), 2, np.int32)  # the table
    markers[6:14, 6:11] = 3
    markers[6:14, 13:24] = 4
    line = np.zeros((20, 30), bool)
    line[5:15, 5] = line[5:15, 11:13] = line[5:15, 24] = True
    line[5, 5:25] = line[14, 5:25] = True
    markers[line] = 0
    evidence = np.any(rgb != grey, axis=2)
    out = assign_boundary_lines(markers, rgb, evidence)
    assert np.all(out[6:14, 11] == 3)  # red line pixels: A's
    assert np.all(out[6:14, 12] == 4)  # blue, between A and B: B's
    assert np.all(out[6:14, 24] == 4)
    rgb2 = rgb.copy()
    rgb2[5:15, 24] = grey  # B's outer line shows the table: it stays unassigned
    out2 = assign_boundary_lines(markers, rgb2, np.any(rgb2 != grey, axis=2))
    assert np.all(out2[6:14, 24] == 0)


@cache
def _perceived(name: str) -> tuple[Scene, PerceptionResult]:
    from desk_tamp.sim.desk_snapshot import render_snapshot

    truth = builtin_scene(name)
    return truth, perceive_scene(render_snapshot(truth, seed=0))


RENDERED_PEN_EXTRA_M = 0.0016
"""pybullet's TinyRenderer draws a cylinder about 0.8 mm larger in radius than its shape
(measured here: a 5 mm cylinder's top 5.83 mm above its axis seen from above; see also
test_rendered_scenes.PLAN_DIFFERS): the camera sees a pen that much wider."""


@pytest.mark.parametrize("name", ["C341", "C212"])
def test_rendered_sizes_within_a_millimetre(name: str) -> None:
    # Before: pens +2.1 to +3.3 mm wide, an eraser +2.0, books -0.6 to -0.8 mm.
    truth, result = _perceived(name)
    score = score_scene(result.scene, truth)
    for o in score.objects:
        t, p = truth.get(o.true_id), result.scene.get(o.perceived_id)
        extra = RENDERED_PEN_EXTRA_M if t.kind is Kind.PEN else 0.0
        for what, seen, true in (("length", p.size.length_m, t.size.length_m),
                                 ("width", p.size.width_m, t.size.width_m)):
            err = seen - true - extra
            assert abs(err) <= 0.0012, f"{name} {t.id} {what} off by {1000 * err:+.1f} mm"
