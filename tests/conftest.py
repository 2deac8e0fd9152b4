"""Shared fixtures: a small valid scene as a JSON-style dict, and a helper to write it.

Hypothesis profiles: ``ci`` (the default) draws a fixed sequence of examples
(``derandomize``), so CI runs the same generated cases every time; ``thorough``
(``HYPOTHESIS_PROFILE=thorough``) draws fresh random cases, ten times as many.
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

BASE_SCENE: dict[str, Any] = {
    "format": "desk-tamp-scene",
    "version": 1,
    "name": "fixture",
    "table": {"top_z_m": 0.0,
              "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]},
    "pen_holder": {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1},
    "objects": [
        {"id": "book1", "kind": "book", "pose": {"x_m": 0.5, "y_m": -0.2, "yaw_rad": 0.2},
         "size": {"length_m": 0.24, "width_m": 0.17, "height_m": 0.015}},
        {"id": "paper1", "kind": "paper", "gsm": 80,
         "pose": {"x_m": 0.62, "y_m": 0.15, "yaw_rad": 0.1},
         "size": {"length_m": 0.297, "width_m": 0.21}},
        {"id": "pen1", "kind": "pen", "pose": {"x_m": 0.5, "y_m": -0.2, "yaw_rad": 0.5},
         "size": {"length_m": 0.14, "width_m": 0.01, "height_m": 0.01}},
        {"id": "eraser1", "kind": "eraser", "pose": {"x_m": 0.3, "y_m": 0.0, "yaw_rad": 0.1},
         "size": {"length_m": 0.05, "width_m": 0.02, "height_m": 0.01}},
    ],
}


@pytest.fixture
def scene_dict() -> dict[str, Any]:
    """A fresh deep copy of a small valid scene (book, paper, pen on the book, eraser)."""
    return copy.deepcopy(BASE_SCENE)


@pytest.fixture
def write_scene(tmp_path: Path):
    """Write a scene dict (or raw text) to a file in tmp_path and return its path."""

    def write(data: dict[str, Any] | str, name: str = "scene.json") -> Path:
        path = tmp_path / name
        path.write_text(data if isinstance(data, str) else json.dumps(data))
        return path

    return write


@pytest.fixture(scope="session")
def refined():
    """``refined(name)``: the built-in scene's plan, refined at seed 0 (computed once per
    session: the refinement tests and the pre-flight test share it)."""
    from desk_tamp.refine.tamp import plan_and_refine
    from desk_tamp.scene.builtin import builtin_scene

    cache: dict[str, object] = {}

    def get(name: str):
        if name not in cache:
            cache[name] = plan_and_refine(builtin_scene(name), seed=0)
        return cache[name]

    return get
