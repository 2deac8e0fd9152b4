"""pry-aside: a book pried off a book is pulled onto a free spot of the table (geometry)."""

from __future__ import annotations

from desk_tamp.geometry import polygon_distance
from desk_tamp.primitives.base import Rejection
from desk_tamp.primitives.paper_grasp import ASIDE_CLEARANCE_M
from desk_tamp.primitives.pry_aside import pry_aside
from desk_tamp.scene.model import TABLE
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.planner import PlanStep

from .builders import make_desk, make_obj


def test_a_book_on_a_book_is_offered_free_table_spots():
    scene = make_desk(
        make_obj("book1", "book", 0.5, 0.0, 0.0, size=(0.26, 0.185, 0.012)),
        make_obj("book2", "book", 0.5, 0.0, 0.0, size=(0.24, 0.17, 0.009), on="book1"),
        make_obj("pen1", "pen", 0.45, -0.3, 0.0, size=(0.14, 0.01, 0.01)))
    step = PlanStep("pry-aside", ("book2", "book1", "many", "many"))
    sketches = list(pry_aside(step, scene, ground(scene)))
    assert sketches
    for sketch in sketches:
        assert sketch.action == step and sketch.carried == "book2" and sketch.steps
        moved = next(o for o in sketch.result_scene.objects if o.id == "book2")
        assert moved.support == TABLE
        for other in sketch.result_scene.objects:
            if other.id != "book2":
                assert polygon_distance(moved.footprint, other.footprint) >= ASIDE_CLEARANCE_M


def test_a_book_with_no_free_table_spot_says_why():
    # A book as large as the table leaves no spot for itself anywhere on it.
    scene = make_desk(
        make_obj("book1", "book", 0.5, 0.0, 0.0, size=(0.26, 0.185, 0.012)),
        make_obj("book2", "book", 0.5, 0.0, 0.0, size=(0.55, 0.5, 0.009), on="book1"))
    step = PlanStep("pry-aside", ("book2", "book1", "many", "many"))
    offered = list(pry_aside(step, scene, ground(scene)))
    assert len(offered) == 1 and isinstance(offered[0], Rejection)
    assert offered[0].action == step
    assert "no free table spot for book2 (550 x 500 mm" in offered[0].reason
