"""Paper grasp sketches: grasp point, closing direction, placement, set-aside spots, IK."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from desk_tamp.geometry import contains_polygon, polygon_distance
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, Sketch
from desk_tamp.primitives.paper_grasp import (
    ASIDE_CLEARANCE_M,
    PaperGraspParams,
    aside_spots,
    place_paper,
    set_paper_aside,
)
from desk_tamp.primitives.registry import primitive_for
from desk_tamp.scene import Scene
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.symbolic.grounding import ground, is_neat
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.solve import plan_scene

from .builders import ik_feasible, make_desk, make_obj

PAPER = (0.297, 0.21, None)


@pytest.fixture
def scene() -> Scene:
    """A sheet on the table beside a book (the stack's top)."""
    return make_desk(make_obj("book1", "book", 0.48, 0.17, 0.35, (0.24, 0.17, 0.009)),
                 make_obj("paper1", "paper", 0.56, -0.2, -0.2, PAPER))


PLACE = PlanStep("place-paper", ("paper1", "table", "book1", "many", "many"))


def _moves(sketch: Sketch, text: str) -> list[MoveTo | MoveLinear]:
    return [s for s in sketch.steps if isinstance(s, MoveTo | MoveLinear) and text in s.label]


def test_registry_maps_the_actions_here() -> None:
    assert primitive_for("place-paper") is place_paper
    assert primitive_for("set-paper-aside") is set_paper_aside


def test_grasp_point_is_70_mm_in_from_a_long_edge_midpoint(scene: Scene) -> None:
    paper = scene.get("paper1")
    assert PaperGraspParams().grasp_position_m == 0.070
    c, s = math.cos(paper.pose.yaw_rad), math.sin(paper.pose.yaw_rad)
    short_axis = np.array([-s, c])
    for sketch in place_paper(PLACE, scene, ground(scene)):
        (press,) = _moves(sketch, "press")
        T = press.T_base_tcp
        rel = T[:2, 3] - paper.pose.xy
        along_short = float(rel @ short_axis)
        assert abs(float(rel @ np.array([c, s]))) < 1e-9  # on the long edge's midline
        assert abs(along_short) == pytest.approx(0.5 * paper.size.width_m - 0.070)
        # Fingers close along the sheet's short direction, pointing down, pressing on it.
        assert abs(float(T[:2, 1] @ short_axis)) == pytest.approx(1.0)
        np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)
        assert paper.z_m - 0.005 < T[2, 3] < paper.top_z_m
        assert press.allowed.allows("finger_1", "paper1")
        assert press.allowed.allows("finger_4", "table")
        assert not press.allowed.allows("finger_4", "book1")


def test_first_edge_is_the_one_nearer_the_robot_base(scene: Scene) -> None:
    sketches = list(place_paper(PLACE, scene, ground(scene)))
    assert len(sketches) == 4
    d = [float(np.linalg.norm(_moves(s, "press")[0].T_base_tcp[:2, 3])) for s in sketches]
    assert d[0] == pytest.approx(d[1]) and d[2] == pytest.approx(d[3]) and d[0] < d[2]


def test_place_centred_and_aligned_on_the_target(scene: Scene) -> None:
    paper, book = scene.get("paper1"), scene.get("book1")
    for sketch in place_paper(PLACE, scene, ground(scene)):
        assert sketch.carried == "paper1"
        assert [s.command for s in sketch.steps if isinstance(s, Grip)] == [
            "open", "close", "open"]
        moved = sketch.result_scene.get("paper1")
        assert (moved.pose.x_m, moved.pose.y_m, moved.pose.yaw_rad) == (
            book.pose.x_m, book.pose.y_m, book.pose.yaw_rad)
        assert moved.support == "book1" and moved.z_m == book.top_z_m
        assert is_neat(sketch.result_scene, moved)
        (release,) = _moves(sketch, "lower the sheet")
        T = release.T_base_tcp
        assert T[2, 3] == pytest.approx(book.top_z_m + paper.size.height_m)
        assert release.allowed.allows("finger_2", "book1")
        # The grasp point lands where it sits on the centred sheet: on its short midline,
        # 70 mm in from a long edge, and the closing axis across the book's long edges.
        rel = T[:2, 3] - book.pose.xy
        c, s = math.cos(book.pose.yaw_rad), math.sin(book.pose.yaw_rad)
        assert abs(float(rel @ np.array([c, s]))) < 1e-9
        assert abs(float(rel @ np.array([-s, c]))) == pytest.approx(
            0.5 * paper.size.width_m - PaperGraspParams().grasp_position_m)
        assert abs(float(T[:2, 1] @ np.array([-s, c]))) == pytest.approx(1.0)


@pytest.fixture
def covered() -> Scene:
    """A sheet on a book that must go elsewhere, with more objects on the desk."""
    return make_desk(make_obj("book1", "book", 0.40, -0.25, 0.2, (0.24, 0.17, 0.009)),
                 make_obj("paper1", "paper", 0.40, -0.25, 0.3, PAPER, on="book1"),
                 make_obj("book2", "book", 0.65, 0.28, -0.1, (0.26, 0.185, 0.012)),
                 make_obj("pen1", "pen", 0.3, 0.15, 0.4, (0.14, 0.01, 0.01)))


ASIDE = PlanStep("set-paper-aside", ("paper1", "book1", "l1", "l0"))


def test_aside_spots_are_on_the_table_clear_of_everything(covered: Scene) -> None:
    paper = covered.get("paper1")
    spots = aside_spots(covered, paper)
    assert spots
    for spot in spots:
        moved = dataclasses.replace(paper, pose=spot, support="table", z_m=0.0)
        assert contains_polygon(covered.table.outline_m, moved.footprint)
        for other in covered.objects:
            if other.id != "paper1":
                assert polygon_distance(moved.footprint, other.footprint) >= ASIDE_CLEARANCE_M
        assert polygon_distance(moved.footprint, covered.holder.footprint) >= ASIDE_CLEARANCE_M


def test_set_aside_lays_the_sheet_on_the_table_square_with_the_desk(covered: Scene) -> None:
    sketches = list(set_paper_aside(ASIDE, covered, ground(covered)))
    assert sketches
    spots = aside_spots(covered, covered.get("paper1"))
    first_spot = spots[0]
    first = sketches[0].result_scene.get("paper1")
    assert (first.pose.x_m, first.pose.y_m) == (first_spot.x_m, first_spot.y_m)
    for sketch in sketches:
        moved = sketch.result_scene.get("paper1")
        assert moved.support == "table" and moved.z_m == covered.table.top_z_m
        assert is_neat(sketch.result_scene, moved)
        (press,) = _moves(sketch, "press")
        assert press.allowed.allows("finger_1", "book1")  # the sheet's support
        (release,) = _moves(sketch, "lower the sheet")
        assert release.allowed.allows("finger_1", "table")
        assert release.T_base_tcp[2, 3] == pytest.approx(moved.top_z_m)
    # Several spots are on offer within the first few alternatives.
    assert len({(s.result_scene.get("paper1").pose.x_m, s.result_scene.get("paper1").pose.y_m)
                for s in sketches[:8]}) >= 2


def test_set_aside_has_an_ik_feasible_sketch(covered: Scene) -> None:
    assert any(ik_feasible(s) for s in set_paper_aside(ASIDE, covered, ground(covered)))


@pytest.mark.parametrize("name", ["C351", "C352", "C353", "C441", "C513"])
def test_builtin_place_paper_has_an_ik_feasible_sketch(name: str) -> None:
    scene = builtin_scene(name)
    planned = plan_scene(scene)
    steps = [s for s in planned.result.plan if s.action == "place-paper"]
    assert steps, f"{name}: no place-paper in the plan"
    assert any(ik_feasible(s) for s in place_paper(steps[0], scene, planned.grounding))


@pytest.mark.slow
def test_first_sketch_refines_into_a_trajectory(covered: Scene) -> None:
    """Integration: the refiner (IK, FCL with the declared contacts, OMPL, TOPP-RA) accepts it."""
    from desk_tamp.collision.world import CollisionWorld
    from desk_tamp.refine.plan import HOME_Q_RAD, ROBOT_MARGIN_M
    from desk_tamp.refine.sketch import refine_sketch
    from desk_tamp.robot import JointLimits

    sketch = next(set_paper_aside(ASIDE, covered, ground(covered)))
    world = CollisionWorld.from_scene(covered, robot_margin_m=ROBOT_MARGIN_M)
    outcome = refine_sketch(sketch, world=world, q_start_rad=HOME_Q_RAD,
                            limits=JointLimits.ur5e_default(), speed_fraction=1.0, seed=0)
    assert outcome.ok, outcome.reason
