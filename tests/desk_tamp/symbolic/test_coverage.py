"""Domain coverage: every configuration class the scene format allows gets a plan (or a
one-line reason). One test per row of the table in ``docs/coverage.md``."""

from __future__ import annotations

import pytest

from desk_tamp.geometry import Pose2D
from desk_tamp.primitives.base import moved_object
from desk_tamp.scene import scene_from_dict, scene_to_dict
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.planner import PlanStatus
from desk_tamp.symbolic.push_paths import (
    NoBookPath,
    NoPathChoice,
    book_push_path,
    choose_push_path,
    push_paths,
)
from desk_tamp.symbolic.solve import plan_scene

from .helpers import desk, index_of, obj

A3 = {"length_m": 0.42, "width_m": 0.297}
BIG_BOOK = {"length_m": 0.26, "width_m": 0.185, "height_m": 0.02}


def _plan(scene):
    result = plan_scene(scene)
    assert result.result.solved, (result.result.reason, result.grounding.notes)
    assert result.replay is not None and result.replay.goal_reached, result.replay.reason
    return result.result.plan


def _actions(plan) -> list[str]:
    return [s.action for s in plan]


def test_ruler_on_a_paper_on_a_book_slides_off_the_stack():
    # The desk: "only a paper on the table can have a ruler slid off it".
    scene = desk(obj("book1", "book", 0.55, 0.0, 0.1),
                 obj("paper1", "paper", 0.55, 0.0, 0.1, on="book1"),
                 obj("ruler1", "ruler", 0.55, 0.0, 0.1, on="paper1"))
    plan = _plan(scene)
    slide = index_of(plan, "slide-off-paper", "ruler1", "paper1")
    assert slide < index_of(plan, "push-grasp-table-edge", "ruler1")


def test_triangle_and_small_items_on_a_paper_on_a_book():
    scene = desk(obj("book1", "book", 0.5, -0.1, 0.0, size=BIG_BOOK),
                 obj("paper1", "paper", 0.5, -0.1, 0.0, on="book1"),
                 obj("tri1", "triangle_ruler", 0.45, -0.12, 0.3, on="paper1"),
                 obj("pen1", "pen", 0.57, -0.02, 0.0, on="paper1"),
                 obj("eraser1", "eraser", 0.6, -0.15, 1.5, on="paper1"))
    plan = _plan(scene)
    assert index_of(plan, "contact-grasp", "pen1", "paper1") >= 0
    assert index_of(plan, "contact-grasp", "eraser1", "paper1") >= 0
    assert index_of(plan, "slide-off-paper", "tri1") < index_of(plan, "push-grasp-table-edge",
                                                                "tri1")


def test_paper_on_paper_without_a_book():
    scene = desk(obj("paper1", "paper", 0.5, 0.0, 0.0),
                 obj("paper2", "paper", 0.5, 0.0, 0.3, on="paper1"),
                 obj("paper3", "paper", 0.45, -0.3, 0.0))
    plan = _plan(scene)
    assert "place-paper" in _actions(plan)


def test_a_book_on_a_book_at_the_start_stays_stacked_and_is_squared():
    neat = desk(obj("book1", "book", 0.5, 0.0, 0.0, size=BIG_BOOK),
                obj("book2", "book", 0.5, 0.0, 0.0, on="book1"))
    assert _plan(neat) == ()
    turned = desk(obj("book1", "book", 0.5, 0.0, 0.0, size=BIG_BOOK),
                  obj("book2", "book", 0.5, 0.0, 0.3, on="book1"))
    assert _actions(_plan(turned)) == ["reorient"]


def test_a_crooked_sheet_inside_a_stack_turns_with_the_sheets_above():
    scene = desk(obj("book1", "book", 0.5, 0.0, 0.0, size=BIG_BOOK),
                 obj("book2", "book", 0.5, 0.0, 0.3, size=BIG_BOOK, on="book1"),
                 obj("book3", "book", 0.5, 0.0, 0.3, on="book2"))
    plan = _plan(scene)
    assert _actions(plan) == ["reorient-stack"] and plan[0].args == ("book2", "book3")


def test_several_rulers_and_items_on_one_book():
    # Two rulers on one book deadlocked on (load ?b l1) before counters.
    scene = desk(obj("book1", "book", 0.5, 0.0, 0.0, size=BIG_BOOK),
                 obj("ruler1", "ruler", 0.5, 0.06, 0.0, on="book1",
                     size={"length_m": 0.15, "width_m": 0.025, "height_m": 0.002}),
                 obj("ruler2", "ruler", 0.5, -0.06, 0.0, on="book1",
                     size={"length_m": 0.15, "width_m": 0.025, "height_m": 0.002}),
                 obj("pen1", "pen", 0.52, 0.0, 0.1, on="book1"))
    plan = _plan(scene)
    assert _actions(plan).count("push-grasp-book-edge") == 2


def test_several_rulers_on_one_paper():
    scene = desk(obj("paper1", "paper", 0.5, 0.0, 0.0),
                 obj("ruler1", "ruler", 0.5, 0.05, 0.0, on="paper1",
                     size={"length_m": 0.2, "width_m": 0.03, "height_m": 0.002}),
                 obj("ruler2", "ruler", 0.5, -0.05, 0.0, on="paper1",
                     size={"length_m": 0.2, "width_m": 0.03, "height_m": 0.002}))
    assert _actions(_plan(scene)).count("slide-off-paper") == 2


def test_objects_already_in_the_holder_need_nothing():
    scene = desk(obj("pen1", "pen", 0.3, 0.36, 0.0, on="holder"),
                 obj("ruler1", "ruler", 0.3, 0.36, 0.0, on="holder"),
                 obj("pen2", "pen", 0.5, 0.0, 0.0))
    assert _actions(_plan(scene)) == ["contact-grasp"]
    only_held = desk(obj("pen1", "pen", 0.3, 0.36, 0.0, on="holder"))
    assert _plan(only_held) == ()


def test_things_touching_the_holder_and_the_table_edge():
    scene = desk(obj("pen1", "pen", 0.3, 0.4148, 0.0),  # 2 mm from the cup's far wall
                 obj("eraser1", "eraser", 0.77, -0.2, 0.0),  # 5 mm from the far edge
                 obj("ruler1", "ruler", 0.5, -0.4335, 0.0))  # 1.5 mm from the side edge
    plan = _plan(scene)
    assert sorted(_actions(plan)) == ["contact-grasp", "contact-grasp", "push-grasp-table-edge"]


def test_a_ruler_whose_paths_a_staying_book_blocks_has_it_pushed_aside():
    # Three edges out of reach; the lone book lies in the way to the fourth.
    scene = desk(obj("book1", "book", 0.33, 0.0, 0.0, size={"length_m": 0.21, "width_m": 0.15,
                                                             "height_m": 0.02}),
                 obj("ruler1", "ruler", 0.6, 0.0, 0.0),
                 outline=[[0.2, -0.9], [1.1, -0.9], [1.1, 0.9], [0.2, 0.9]])
    plan = _plan(scene)
    assert index_of(plan, "push-apart") < index_of(plan, "push-grasp-table-edge", "ruler1")


def test_the_stack_base_is_chosen_so_that_it_blocks_no_ruler():
    # paper1 carries the taller stack, but lies in the ruler's only path to a table edge
    # (a sheet of paper cannot be pushed aside): paper2 becomes the base instead.
    scene = desk(obj("paper1", "paper", 0.37, 0.0, 1.5708),
                 obj("paper3", "paper", 0.37, 0.0, 1.5708, on="paper1"),
                 obj("paper2", "paper", 0.5, 0.55, 0.0),
                 obj("ruler1", "ruler", 0.65, 0.0, 0.0),
                 outline=[[0.2, -0.9], [1.1, -0.9], [1.1, 0.9], [0.2, 0.9]])
    grounding = ground(scene)
    assert grounding.stack.base == "paper2"
    plan = _plan(scene)
    assert index_of(plan, "place-paper", "paper1") < index_of(plan, "push-grasp-table-edge")


def test_a_ruler_no_primitive_can_reach_is_explained_in_one_line():
    data = scene_to_dict(desk(obj("ruler1", "ruler", 0.6, 0.0, 0.0),
                              outline=[[0.2, -0.9], [1.1, -0.9], [1.1, 0.9], [0.2, 0.9]]))
    data["pen_holder"].update({"x_m": 0.3, "y_m": 0.0})
    result = plan_scene(scene_from_dict(data))
    assert result.result.status is PlanStatus.UNSOLVABLE
    assert result.result.reason.startswith("ruler1: no usable push path")
    assert "\n" not in result.result.reason
    scene = scene_from_dict(data)
    no_path = choose_push_path(scene, push_paths(scene, scene.get("ruler1")), frozenset())
    assert isinstance(no_path, NoPathChoice) and no_path.problems
    assert f"({no_path.reason})" in result.result.reason  # each edge's problem, typed


def test_a_ruler_whose_centre_is_off_its_book_has_no_book_path_and_says_why():
    # A validated scene puts the centre over the book (then every edge has the foot);
    # moved past the book's end, the ruler's centre has no foot on a long edge.
    scene = desk(obj("book1", "book", 0.5, 0.0, 0.0),
                 obj("ruler1", "ruler", 0.5, 0.0, 0.0, on="book1"))
    moved = moved_object(scene, "ruler1", pose=Pose2D(0.65, 0.0, 0.0))
    assert book_push_path(scene, scene.get("ruler1")).edge_index in range(4)
    no_path = book_push_path(moved, moved.get("ruler1"))
    assert no_path == NoBookPath(ruler_id="ruler1", book_id="book1", long_edges=True)
    assert no_path.reason == ("ruler1: the foot of the perpendicular from its centre lies "
                              "on no long edge of book1")


def test_a_sheet_too_large_for_any_book_is_laid_aside_square():
    on_table = desk(obj("book1", "book", 0.35, -0.25, 0.0),
                    obj("paper1", "paper", 0.58, 0.1, 1.72, size=A3))
    grounding = ground(on_table)
    assert grounding.stack.aside == {"paper1"}
    assert ("in-stack", "paper1") not in grounding.goal and ("neat", "paper1") in grounding.goal
    assert _actions(_plan(on_table)) == ["reorient"]
    on_book = desk(obj("book1", "book", 0.35, -0.25, 0.0),
                   obj("book2", "book", 0.58, 0.1, 1.72, size=BIG_BOOK),
                   obj("paper1", "paper", 0.58, 0.1, 1.72, size=A3, on="book2"))
    plan = _plan(on_book)
    assert index_of(plan, "set-paper-aside", "paper1") < index_of(plan, "pry-and-stack")


def test_a_sheet_too_large_for_the_books_goes_on_a_paper_of_its_size():
    # An A3 sheet fits on a letter sheet (one ISO size up), which fits on the book.
    scene = desk(obj("book1", "book", 0.35, -0.3, 0.0),
                 obj("paper1", "paper", 0.65, -0.25, 1.5708),
                 obj("paper2", "paper", 0.58, 0.15, 1.72, size=A3))
    grounding = ground(scene)
    assert not grounding.stack.aside
    plan = _plan(scene)
    assert index_of(plan, "place-paper", "paper1") < index_of(plan, "place-paper", "paper2")


def test_a_book_on_a_paper_only_book():
    # The only book lies on the only paper: the paper is the stack's bottom.
    scene = desk(obj("paper1", "paper", 0.5, 0.0, 0.0),
                 obj("book1", "book", 0.5, 0.0, 0.0, on="paper1"))
    assert _plan(scene) == ()


def test_a_book_on_a_paper_on_the_stack_base_is_pried_aside_first():
    # book2 must go onto book1, but paper1 lies on book1 and carries book2: the book is
    # pulled aside onto the table, the paper set aside, then both stacked.
    scene = desk(obj("book1", "book", 0.45, -0.05, 0.0, size=BIG_BOOK),
                 obj("paper1", "paper", 0.45, -0.05, 0.0, on="book1"),
                 obj("book2", "book", 0.45, -0.05, 0.0, on="paper1"))
    plan = _plan(scene)
    assert index_of(plan, "pry-aside", "book2") < index_of(plan, "set-paper-aside", "paper1")
    assert index_of(plan, "pry-and-stack", "book2") < index_of(plan, "place-paper", "paper1")


def test_a_desk_with_no_book_and_no_paper():
    scene = desk(obj("pen1", "pen", 0.5, 0.0, 0.0), obj("ruler1", "ruler", 0.6, 0.2, 0.0),
                 obj("tri1", "triangle_ruler", 0.45, -0.25, 0.5),
                 obj("lead_case1", "lead_case", 0.7, -0.1, 2.0))
    assert sorted(_actions(_plan(scene))) == ["contact-grasp", "contact-grasp",
                                               "push-grasp-table-edge", "push-grasp-table-edge"]


def test_a_rotated_table_squares_sheets_with_its_own_edges():
    # A table turned 20°: a book at 20° is square with it; one at 0° is not.
    import math

    c, s = math.cos(math.radians(20)), math.sin(math.radians(20))
    corners = [(-0.3, -0.45), (0.3, -0.45), (0.3, 0.45), (-0.3, 0.45)]
    outline = [[0.5 + c * x - s * y, s * x + c * y] for x, y in corners]
    square = desk(obj("book1", "book", 0.5, 0.0, math.radians(20)), outline=outline)
    assert _plan(square) == ()
    crooked = desk(obj("book1", "book", 0.5, 0.0, 0.0), obj("ruler1", "ruler", 0.55, 0.25, 0.3),
                   outline=outline)
    assert sorted(_actions(_plan(crooked))) == ["push-grasp-table-edge", "reorient"]


@pytest.mark.parametrize("seed", range(50))
def test_random_coverage_desks_plan_symbolically(seed):
    # The CI share of `desk-tamp bench coverage --symbolic-only`: 50 varied desks.
    from desk_tamp.bench.coverage import desk_specs, run_desk

    n, desk_seed = desk_specs(desks=50, objects=(1, 20), seed=0)[seed]
    outcome = run_desk(seed, n, desk_seed, planner="auto", time_limit_s=10.0, refine=False)
    assert outcome.stage == "symbolic", outcome.failure


def test_an_object_found_in_the_way_is_dealt_with_before_the_grasp():
    # Refinement found eraser1 in the way of pen1's grasp (5 cm apart: no interference by
    # the 4 cm rule): the plan deals with it first, by a push or by grasping it first.
    scene = desk(obj("pen1", "pen", 0.5, 0.0, 0.0), obj("eraser1", "eraser", 0.5, 0.056, 0.0))
    result = plan_scene(scene, make_room=frozenset({("pen1", "eraser1")}))
    assert result.result.solved and result.replay.goal_reached
    plan = result.result.plan
    assert index_of(plan, "push-apart-from", "pen1", "eraser1") < index_of(plan, "contact-grasp",
                                                                            "pen1")
    waived = plan_scene(desk(obj("pen1", "pen", 0.5, 0.0, 0.0),
                             obj("pen2", "pen", 0.5, 0.025, 0.0)),
                        waived=frozenset({frozenset({"pen1", "pen2"})}))
    assert "push-apart" not in _actions(waived.result.plan)
