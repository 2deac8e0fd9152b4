"""Scenes for the collision tests: the shared fixture desk and one with every object kind."""

from __future__ import annotations

import copy
from typing import Any

import pytest

from desk_tamp.scene import Scene, scene_from_dict

EXTRA_OBJECTS: tuple[dict[str, Any], ...] = (
    {"id": "tri1", "kind": "triangle_ruler", "angle_deg": 30,
     "pose": {"x_m": 0.30, "y_m": -0.36, "yaw_rad": 0.1},
     "size": {"length_m": 0.18, "height_m": 0.002}},
    {"id": "ruler1", "kind": "ruler", "pose": {"x_m": 0.60, "y_m": 0.36, "yaw_rad": 0.05},
     "size": {"length_m": 0.20, "width_m": 0.03, "height_m": 0.002}},
    {"id": "lead1", "kind": "lead_case", "pose": {"x_m": 0.72, "y_m": -0.36, "yaw_rad": 0.5},
     "size": {"length_m": 0.08, "width_m": 0.016, "height_m": 0.008}},
    {"id": "pen2", "kind": "pen", "pose": {"x_m": 0.42, "y_m": 0.36, "yaw_rad": 1.2},
     "size": {"length_m": 0.14, "width_m": 0.01, "height_m": 0.01}},
    {"id": "pen3", "kind": "pen", "on": "holder",
     "pose": {"x_m": 0.30, "y_m": 0.36, "yaw_rad": 0.0},
     "size": {"length_m": 0.14, "width_m": 0.01, "height_m": 0.01}},
)


@pytest.fixture
def desk(scene_dict: dict[str, Any]) -> Scene:
    """The shared fixture desk (tests/conftest.py): book, paper, a pen on the book, eraser."""
    return scene_from_dict(scene_dict)


@pytest.fixture
def every_kind_desk(scene_dict: dict[str, Any]) -> Scene:
    """The fixture desk plus a triangle ruler, a ruler, a lead case, a pen on the table and
    a pen standing in the holder: every object kind and every collision shape."""
    data = copy.deepcopy(scene_dict)
    data["name"] = "every-kind"
    data["objects"] = [*data["objects"], *copy.deepcopy(EXTRA_OBJECTS)]
    return scene_from_dict(data)
