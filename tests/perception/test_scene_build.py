"""Perceived footprints that overlap by a few millimetres of noise are moved apart."""

from __future__ import annotations

import copy
import math

from desk_tamp.geometry import penetration_depth
from desk_tamp.perception.scene_build import MAX_NUDGE_M, nudge_apart
from desk_tamp.scene.builtin import builtin_scene_dict
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import PenHolder

HOLDER = PenHolder(**builtin_scene_dict("C211")["pen_holder"])


def _eraser(oid: str, x_m: float, y_m: float, yaw_rad: float = 0.0) -> dict:
    return {"id": oid, "kind": "eraser", "pose": {"x_m": x_m, "y_m": y_m, "yaw_rad": yaw_rad},
            "size": {"length_m": 0.04, "width_m": 0.02, "height_m": 0.012}, "on": "table"}


def _scene(objects: list[dict]):
    data = builtin_scene_dict("C211")
    data["objects"] = objects
    return scene_from_dict(data)


def test_two_objects_overlapping_by_noise_are_moved_to_touching():
    a, b = _eraser("eraser1", 0.5, 0.0), _eraser("eraser2", 0.538, 0.001, 0.05)
    raws = [a, copy.deepcopy(b)]
    before = penetration_depth(_scene_footprint(raws, 0), _scene_footprint(raws, 1))
    assert 0.0 < before <= MAX_NUDGE_M
    nudge_apart(raws, holder=HOLDER)
    scene = _scene(raws)  # valid now: the scene check accepts it
    assert penetration_depth(scene.get("eraser1").footprint,
                             scene.get("eraser2").footprint) <= 0.001
    moved = math.dist((raws[1]["pose"]["x_m"], raws[1]["pose"]["y_m"]), (0.538, 0.001))
    assert moved <= MAX_NUDGE_M + 0.001
    assert raws[0]["pose"] == a["pose"]  # equal areas: the later one moves


def test_a_deep_overlap_is_left_for_the_scene_check():
    raws = [_eraser("eraser1", 0.5, 0.0), _eraser("eraser2", 0.52, 0.0)]
    kept = copy.deepcopy(raws)
    nudge_apart(raws, holder=HOLDER)
    assert raws == kept


def test_an_object_grazing_the_holder_moves_out_of_its_footprint():
    x_m = HOLDER.x_m + HOLDER.radius_m + 0.02 - 0.002  # 2 mm into the cup's footprint
    raws = [_eraser("eraser1", x_m, HOLDER.y_m)]
    assert penetration_depth(HOLDER.footprint, _scene_footprint(raws, 0)) > 0.001
    nudge_apart(raws, holder=HOLDER)
    scene = _scene(raws)
    assert penetration_depth(scene.holder.footprint, scene.get("eraser1").footprint) <= 0.001
    assert raws[0]["pose"]["x_m"] > x_m


def _scene_footprint(raws: list[dict], i: int):
    from desk_tamp.perception.scene_build import _footprint

    return _footprint(raws[i])


def _sheet(x_m: float) -> dict:
    return {"id": "paper1", "kind": "paper", "gsm": 80, "on": "table",
            "pose": {"x_m": x_m, "y_m": 0.0, "yaw_rad": 0.0},
            "size": {"length_m": 0.297, "width_m": 0.21}}


def test_a_sheet_reaching_past_the_table_edge_by_noise_is_moved_onto_it():
    from desk_tamp.perception.scene_build import nudge_onto_table

    outline = [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]
    raws = [_sheet(0.8 - 0.1485 + 0.002)]  # 2 mm past the +x edge
    nudge_onto_table(raws, outline_xy_m=outline[::-1])  # either winding
    right = raws[0]["pose"]["x_m"] + 0.1485
    assert 0.7990 <= right <= 0.8
    far = [_sheet(0.8 - 0.1485 + 0.01)]
    nudge_onto_table(far, outline_xy_m=outline)
    assert far[0]["pose"]["x_m"] == 0.8 - 0.1485 + 0.01  # left for the scene check
