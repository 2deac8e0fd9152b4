"""Stacks: a sheet on a larger book turned from it, and a sheet on a sheet of one colour.

The A5-on-book desk is rendered through the pybullet world with D415 noise (issue 17:
the book used to come out with the sheet's outline and its rim as unknown fragments).
A sheet cannot rest on a sheet in the simulation (the upper one falls through the
lower's 0.5 mm strips while the world settles), so the sheet-on-sheet desk is ray-cast
analytically (``synthetic``) with the same noise and quantisation.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from desk_tamp.perception.detector import FrameGeometry, GeometricDetector
from desk_tamp.perception.evaluate import score_scene
from desk_tamp.perception.noise import DepthNoiseModel
from desk_tamp.perception.pipeline import PerceptionResult, perceive_scene
from desk_tamp.perception.table import estimate_table
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import Scene
from desk_tamp.sim.desk_snapshot import render_snapshot

from .synthetic import Box, synthetic_snapshot

TABLE = {"top_z_m": 0.0, "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]}
HOLDER = {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1}
WHITE = (240, 240, 236)
NOISE_M = float(DepthNoiseModel().sigma_m(0.93))


def _a5_on_book(turn_deg: float) -> Scene:
    book_yaw = 0.1
    return scene_from_dict({
        "format": "desk-tamp-scene", "version": 1, "name": f"a5-on-book-{turn_deg:g}",
        "table": TABLE, "pen_holder": HOLDER,
        "objects": [
            {"id": "book1", "kind": "book", "pose": {"x_m": 0.5, "y_m": -0.1,
                                                     "yaw_rad": book_yaw},
             "size": {"length_m": 0.26, "width_m": 0.185, "height_m": 0.015}},
            {"id": "paper1", "kind": "paper", "gsm": 80,
             "pose": {"x_m": 0.5, "y_m": -0.1,
                      "yaw_rad": book_yaw + math.radians(turn_deg)},
             "size": {"length_m": 0.21, "width_m": 0.148}, "on": "book1"},
            {"id": "pen1", "kind": "pen", "pose": {"x_m": 0.45, "y_m": 0.2, "yaw_rad": 0.5},
             "size": {"length_m": 0.14, "width_m": 0.01, "height_m": 0.01}}]})


@cache
def _perceived(turn_deg: float, seed: int) -> tuple[Scene, PerceptionResult]:
    truth = _a5_on_book(turn_deg)
    return truth, perceive_scene(render_snapshot(truth, seed=seed))


@pytest.mark.parametrize(("turn_deg", "seed"), [(11.0, 0), (11.0, 1), (-25.0, 2), (0.0, 3)])
def test_a5_sheet_on_a_larger_book_is_two_objects(turn_deg: float, seed: int) -> None:
    truth, result = _perceived(turn_deg, seed)
    score = score_scene(result.scene, truth)
    assert not score.spurious, score.spurious
    for o in score.objects:
        assert o.class_ok, f"{o.true_id} seen as {o.perceived_kind}"
        assert o.position_error_m <= 0.005, f"{o.true_id}: {1000 * o.position_error_m:.1f} mm"
        assert o.yaw_error_deg <= 3.0, f"{o.true_id}: {o.yaw_error_deg:.1f} deg"
        assert o.support_ok, f"{o.true_id}: wrong support"
    back = {t: p for p, t in score.id_map.items()}
    book = result.scene.get(back["book1"])
    assert abs(book.size.length_m - 0.26) <= 0.005 and abs(book.size.width_m - 0.185) <= 0.005
    assert result.scene.get(back["paper1"]).support == back["book1"]
    assert not [d for d in result.output.detections if d.kind is None], \
        "the book's rim came out as unknown fragments"


def _sheets(seed: int, *, upper: bool = True) -> tuple[list, FrameGeometry]:
    a4 = Box((0.37, 0.667), (-0.205, 0.005), 0.0005, WHITE, yaw_rad=0.05)
    a5 = Box((0.43, 0.64), (-0.17, -0.022), 0.001, WHITE, yaw_rad=0.3)
    snap = synthetic_snapshot(boxes=(a4, a5) if upper else (a4,), noise_m=NOISE_M, seed=seed)
    points = snap.camera.back_project(snap.depth_m)
    table, heights = estimate_table(points, snap.depth_m, snap.camera)
    frame = FrameGeometry(points_base_m=points, heights_m=heights, table=table)
    return list(GeometricDetector().detect(snap, frame).detections), frame


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sheet_on_a_sheet_of_one_colour_is_two_sheets(seed: int) -> None:
    dets, _ = _sheets(seed)
    assert sorted(d.label for d in dets) == ["paper", "paper"], [d.reason for d in dets]
    upper, lower = sorted(dets, key=lambda d: d.geometry.hull_area_m2)
    g = upper.geometry
    assert math.dist(g.centre_xy_m, (0.535, -0.096)) <= 0.005
    assert abs(math.degrees((g.yaw_rad - 0.3 + math.pi / 2) % math.pi - math.pi / 2)) <= 3.0
    assert abs(g.length_m - 0.21) <= 0.006 and abs(g.width_m - 0.148) <= 0.006
    lg = lower.geometry
    assert math.dist(lg.centre_xy_m, (0.5185, -0.1)) <= 0.005
    assert abs(lg.length_m - 0.297) <= 0.006 and abs(lg.width_m - 0.21) <= 0.006
    assert next(k for k, d in enumerate(dets) if d is lower) in upper.over


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_a_single_sheet_is_not_split_by_noise(seed: int) -> None:
    dets, _ = _sheets(seed, upper=False)
    assert [d.label for d in dets] == ["paper"]
    assert np.isclose(dets[0].geometry.length_m, 0.297, atol=0.006)
