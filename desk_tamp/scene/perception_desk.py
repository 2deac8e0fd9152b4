"""Seeded random desks for perception: ``random_desk`` with sheets stacked on books.

Each desk draws its object count, then a ``random_desk`` of that many objects (its seed
drawn from the same stream), then lays a sheet on most books that carry nothing: an A5
sheet (ISO 216) where it fits, else an A6, turned from the book by an independent yaw
and offset from its centre, wholly on the book (a sheet hanging over an edge drapes,
which no scene can describe). Sheets on sheets are left out: in the simulation the
upper sheet falls through the lower one's collision strips while the world settles
(measured with 0.5 mm strips).

Poses are in the UR5e base frame (metres, radians, z up); the result goes through
:func:`desk_tamp.scene.io.scene_from_dict`, so it passes every check a scene file does.
"""

from __future__ import annotations

import math
import re

import numpy as np

from desk_tamp.errors import SceneError
from desk_tamp.geometry import Pose2D, contains_polygon, rectangle
from desk_tamp.scene.io import scene_from_dict, scene_to_dict
from desk_tamp.scene.model import TABLE, Kind, Scene
from desk_tamp.scene.random_desk import random_desk

OBJECTS_RANGE = (3, 10)
"""Objects per desk before stacking (inclusive; drawn uniformly)."""
STACK_PROBABILITY = 1.0
"""Chance that a book carrying nothing gets a sheet laid on it (a third of the desks
have such a book)."""
STACK_TURN_RAD = math.radians(35.0)
"""A stacked sheet is turned from its book by up to this much either way (uniform)."""
STACK_OFFSET_SHARE = 0.15
"""... and its centre moved from the book's by up to this share of the book's sides."""
STACK_OVERHANG_M = 0.001
"""How far a stacked sheet's corner may reach past its book's edge (m): a sheet that
touches the edge lies flat; the scene check's touching tolerance is the same 1 mm."""
STACK_TRIES = 60
"""Poses drawn per book before it is left bare."""
A5_M = (0.210, 0.148)
A6_M = (0.148, 0.105)
"""ISO 216 sheet sizes (m), largest first in STACK_SHEETS."""
STACK_SHEETS = (A5_M, A6_M)
STACK_GSM = (60.0, 70.0, 80.0, 80.0, 90.0, 100.0, 120.0)
"""Grammages drawn for a stacked sheet (office papers; as random_desk draws)."""


def _next_index(ids: list[str], stem: str) -> int:
    found = [int(m.group(1)) for i in ids if (m := re.fullmatch(rf"{stem}(\d+)", i))]
    return max(found, default=0) + 1


def _stack_on(book: dict, rng: np.random.Generator) -> dict | None:
    """A sheet's pose and size on ``book`` (scene-file dicts), or None if none was found."""
    b = book["pose"]
    bl, bw = book["size"]["length_m"], book["size"]["width_m"]
    outline = Pose2D(b["x_m"], b["y_m"], b["yaw_rad"]).to_world(rectangle(bl, bw))
    for length, width in STACK_SHEETS:
        if length > bl or width > bw:
            continue
        for _ in range(STACK_TRIES):
            turn = float(rng.uniform(-STACK_TURN_RAD, STACK_TURN_RAD))
            du, dv = rng.uniform(-STACK_OFFSET_SHARE, STACK_OFFSET_SHARE, 2) * (bl, bw)
            c, s = math.cos(b["yaw_rad"]), math.sin(b["yaw_rad"])
            pose = Pose2D(round(b["x_m"] + c * du - s * dv, 4),
                          round(b["y_m"] + s * du + c * dv, 4),
                          round(math.atan2(math.sin(b["yaw_rad"] + turn),
                                           math.cos(b["yaw_rad"] + turn)), 4))
            if contains_polygon(outline, pose.to_world(rectangle(length, width)),
                                tol_m=STACK_OVERHANG_M):
                return {"pose": {"x_m": pose.x_m, "y_m": pose.y_m, "yaw_rad": pose.yaw_rad},
                        "size": {"length_m": length, "width_m": width}}
    return None


def perception_desk(seed: int) -> Scene:
    """A random desk for scoring perception, deterministic for ``seed`` (see the module).

    Raises SceneError for a seed that is not a non-negative integer.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SceneError("seed", f"{seed!r} is not valid; valid: a non-negative integer")
    rng = np.random.default_rng(int(seed))
    n = int(rng.integers(OBJECTS_RANGE[0], OBJECTS_RANGE[1] + 1))
    base = random_desk(n, seed=int(rng.integers(2**31)))
    data = scene_to_dict(base)
    ids = [o["id"] for o in data["objects"]]
    for book in [o for o in data["objects"] if o["kind"] == Kind.BOOK.value
                 and o["on"] == TABLE and not base.resting_on(o["id"])]:
        if rng.random() >= STACK_PROBABILITY:
            continue
        sheet = _stack_on(book, rng)
        if sheet is None:
            continue
        sheet_id = f"paper{_next_index(ids, 'paper')}"
        ids.append(sheet_id)
        data["objects"].append({"id": sheet_id, "kind": Kind.PAPER.value,
                                "gsm": float(rng.choice(STACK_GSM)), **sheet,
                                "on": book["id"]})
    data["name"] = f"perception-desk-{seed}"
    data["description"] = f"random desk for perception: seed {seed}, {len(ids)} objects"
    return scene_from_dict(data, source=f"perception desk (seed={seed})")
