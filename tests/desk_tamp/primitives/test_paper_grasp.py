"""Paper grasp sketches: grasp point, closing direction, placement, set-aside spots, IK."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.geometry import contains_polygon, polygon_distance
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, Sketch
from desk_tamp.primitives.paper_grasp import (
    ASIDE_CLEARANCE_M,
    PaperGraspParams,
    aside_spots,
    hanging_length_m,
    open_tip,
    place_paper,
    set_paper_aside,
    supports_below,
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


def test_open_fingertip_geometry() -> None:
    # Bent out by asin(33 / 83) = 23.4°: the tip centre 15 + 33 = 48 mm across and
    # 83 (1 - cos) = 6.8 mm up; the end disc dips 8 sin = 3.2 mm at 8 cos = 7.3 mm nearer.
    tip = open_tip()
    assert tip.centre_m == pytest.approx(0.048)
    assert tip.lowest_m == pytest.approx(0.048 - 0.008 * math.cos(math.asin(33 / 83)))
    assert tip.lift_m == pytest.approx(0.083 * (1 - math.cos(math.asin(33 / 83)))
                                       - 0.008 * 33 / 83)
    assert 0.0035 < tip.lift_m < 0.0037


def test_grasp_point_puts_the_inner_open_fingertip_70_mm_in(scene: Scene) -> None:
    paper = scene.get("paper1")
    assert PaperGraspParams().grasp_position_m == 0.070
    tip = open_tip()
    c, s = math.cos(paper.pose.yaw_rad), math.sin(paper.pose.yaw_rad)
    short_axis = np.array([-s, c])
    for sketch in place_paper(PLACE, scene, ground(scene)):
        (press,) = _moves(sketch, "press the open fingertips")
        T = press.T_base_tcp
        rel = T[:2, 3] - paper.pose.xy
        along_short = float(rel @ short_axis)
        assert abs(float(rel @ np.array([c, s]))) < 1e-9  # on the long edge's midline
        # The TCP 70 - 40.7 = 29.3 mm in from the edge: the inner open tip touches down
        # 70 mm in, the outer one 11.4 mm beyond the edge.
        assert abs(along_short) == pytest.approx(0.5 * paper.size.width_m
                                                 - (0.070 - tip.lowest_m))
        # Fingers close along the sheet's short direction, pointing down; the open tips'
        # lowest points 2 mm below the sheet's top.
        assert abs(float(T[:2, 1] @ short_axis)) == pytest.approx(1.0)
        np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)
        assert T[2, 3] == pytest.approx(paper.top_z_m - tip.lift_m - 0.002)
        assert press.allowed.allows("finger_1", "paper1")
        assert press.allowed.allows("finger_4", "table")
        assert not press.allowed.allows("finger_4", "book1")


def test_first_edge_is_the_one_nearer_the_robot_base(scene: Scene) -> None:
    sketches = list(place_paper(PLACE, scene, ground(scene)))
    assert len(sketches) == 4
    d = [float(np.linalg.norm(_moves(s, "press the open fingertips")[0].T_base_tcp[:2, 3]))
         for s in sketches]
    assert d[0] == pytest.approx(d[1]) and d[2] == pytest.approx(d[3]) and d[0] < d[2]


def test_place_centred_and_aligned_on_the_target(scene: Scene) -> None:
    paper, book = scene.get("paper1"), scene.get("book1")
    params = PaperGraspParams()
    tip = open_tip()
    hang = hanging_length_m(paper, params)
    c, s = math.cos(book.pose.yaw_rad), math.sin(book.pose.yaw_rad)
    short_axis = np.array([-s, c])
    for sketch in place_paper(PLACE, scene, ground(scene)):
        assert sketch.carried == "paper1"
        assert [s.command for s in sketch.steps if isinstance(s, Grip)] == [
            "open", "close", "open"]
        moved = sketch.result_scene.get("paper1")
        assert (moved.pose.x_m, moved.pose.y_m, moved.pose.yaw_rad) == (
            book.pose.x_m, book.pose.y_m, book.pose.yaw_rad)
        assert moved.support == "book1" and moved.z_m == book.top_z_m
        assert is_neat(sketch.result_scene, moved)
        (over,) = _moves(sketch, "carry the sheet over")
        (laid,) = _moves(sketch, "lay the sheet down")
        T = laid.T_base_tcp
        assert laid.allowed.allows("finger_2", "book1")
        assert laid.allowed.allows("finger_2", "table")
        # Released with the closed tips lay_end_height_m above the sheet, on the book's
        # short midline, 70 - 40.7 = 29.3 mm in from a long edge of the centred sheet less
        # release_offset_m (the measured lay-out), closing across the book.
        assert T[2, 3] == pytest.approx(book.top_z_m + paper.size.height_m
                                        + params.lay_end_height_m)
        rel = T[:2, 3] - book.pose.xy
        assert abs(float(rel @ np.array([c, s]))) < 1e-9
        inset = params.grasp_position_m - tip.lowest_m - params.release_offset_m
        assert abs(float(rel @ short_axis)) == pytest.approx(0.5 * paper.size.width_m - inset)
        assert abs(float(T[:2, 1] @ short_axis)) == pytest.approx(1.0)
        # The lay-down: one 45° line from the carry height over the far side of the book
        # (where the hanging part's bottom meets the book after the hand has come down the
        # clearance), ending over the release point.
        start = over.T_base_tcp[:3, 3]
        assert start[2] == pytest.approx(book.top_z_m + hang + params.carry_clearance_m)
        run = float(np.linalg.norm(start[:2] - T[:2, 3]))
        assert run == pytest.approx(start[2] - T[2, 3])
        assert float(np.linalg.norm(start[:2] - book.pose.xy)) < float(
            np.linalg.norm(T[:2, 3] - book.pose.xy)) + run  # toward the far side
        assert float((start[:2] - T[:2, 3]) @ (book.pose.xy - T[:2, 3])) > 0.0


def test_the_hanging_length_is_the_sheet_beyond_the_inner_fingertip() -> None:
    sheet = make_desk(make_obj("paper1", "paper", 0.5, 0.0, 0.0, PAPER)).get("paper1")
    # 210 mm wide, the inner tip touching down 70 mm in: 140 mm.
    assert hanging_length_m(sheet, PaperGraspParams()) == pytest.approx(0.14)
    assert hanging_length_m(sheet, PaperGraspParams(grasp_position_m=0.09)) == pytest.approx(
        hanging_length_m(sheet, PaperGraspParams()) - 0.02)


def test_a_sheet_onto_a_sheet_may_touch_the_whole_stack_under_it() -> None:
    desk = make_desk(make_obj("book1", "book", 0.48, 0.17, 0.35, (0.24, 0.17, 0.009)),
                     make_obj("paper2", "paper", 0.48, 0.17, 0.35, PAPER, on="book1"),
                     make_obj("paper1", "paper", 0.56, -0.2, -0.2, PAPER))
    assert supports_below(desk, "paper2") == ("paper2", "book1", "table")
    assert supports_below(desk, "table") == ("table",)
    step = PlanStep("place-paper", ("paper1", "table", "paper2", "many", "many"))
    for sketch in place_paper(step, desk, ground(desk)):
        (laid,) = _moves(sketch, "lay the sheet down")
        for below in ("paper2", "book1", "table"):
            assert laid.allowed.allows("finger_3", below)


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
        (press,) = _moves(sketch, "press the open fingertips")
        assert press.allowed.allows("finger_1", "book1")  # the sheet's support
        (release,) = _moves(sketch, "lay the sheet down")
        assert release.allowed.allows("finger_1", "table")
        assert release.T_base_tcp[2, 3] == pytest.approx(
            moved.top_z_m + PaperGraspParams().lay_end_height_m)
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



def test_only_the_lay_down_is_slowed_to_the_lay_speed(scene: Scene) -> None:
    params = PaperGraspParams(lay_speed_fraction=0.4)
    for sketch in place_paper(PLACE, scene, ground(scene), params=params):
        speeds = {step.label.split(" (")[0]: step.speed_fraction
                  for step in sketch.steps if isinstance(step, MoveLinear)}
        assert speeds.pop("lay the sheet down") == 0.4
        assert set(speeds.values()) == {1.0}
    with pytest.raises(InputError, match="lay_speed_fraction"):
        PaperGraspParams(lay_speed_fraction=0.0)
    with pytest.raises(InputError, match="speed_fraction"):
        MoveLinear(np.eye(4), label="too fast", speed_fraction=1.5)
