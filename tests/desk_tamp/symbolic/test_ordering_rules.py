"""The paper's ordering rules emerge from preconditions and grounding, not a fixed order."""

from __future__ import annotations

import pytest

from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.solve import plan_scene

from .helpers import desk, index_of, obj


def _plan(scene):
    result = plan_scene(scene)
    assert result.result.solved, result.result.reason
    assert result.replay is not None and result.replay.goal_reached, result.replay.reason
    return result.result.plan


def test_what_lies_on_an_object_is_cleared_before_it_moves():
    # book2 is smaller, so book1 is the base and book2 must move with a pen on it.
    scene = desk(obj("book1", "book", 0.45, -0.25, size={"length_m": 0.26, "width_m": 0.185,
                                                          "height_m": 0.02}),
                 obj("book2", "book", 0.55, 0.15, 0.3),
                 obj("pen1", "pen", 0.55, 0.15, 1.0))
    plan = _plan(scene)
    assert index_of(plan, "contact-grasp", "pen1") < index_of(plan, "pry-and-stack", "book2")


def test_ruler_on_a_book_is_push_grasped_against_its_edge_before_the_book_moves():
    scene = desk(obj("book1", "book", 0.45, -0.25, size={"length_m": 0.26, "width_m": 0.185,
                                                          "height_m": 0.02}),
                 obj("book2", "book", 0.55, 0.15, 0.3),
                 obj("ruler1", "ruler", 0.55, 0.15, 0.2, size={"length_m": 0.15,
                                                                "width_m": 0.03,
                                                                "height_m": 0.002}))
    plan = _plan(scene)
    assert index_of(plan, "push-grasp-book-edge", "ruler1", "book2") < \
        index_of(plan, "pry-and-stack", "book2")


def test_ruler_on_the_table_waits_for_the_paper_in_its_push_path():
    # The ruler at y=0.33 lies along x; its nearest parallel edge is y=0.45, but the
    # pen holder is there at x=0.3, so place it at x=0.6 and put the paper between
    # it and the y=-0.45 edge... simpler: ruler near the middle, paper towards the
    # nearest edge.
    scene = desk(obj("book1", "book", 0.35, -0.3),
                 obj("paper1", "paper", 0.62, 0.26, 0.0),
                 obj("ruler1", "ruler", 0.62, 0.08, 0.0))
    grounding = ground(scene)
    ready = [a for a in grounding.init if a[0] == "push-ready"]
    assert ready == [("push-ready", "ruler1", "paper1", "table", "table")]
    plan = _plan(scene)
    assert index_of(plan, "place-paper", "paper1") < \
        index_of(plan, "push-grasp-table-edge", "ruler1")


def test_ruler_with_a_free_path_does_not_wait():
    scene = desk(obj("book1", "book", 0.35, -0.3),
                 obj("paper1", "paper", 0.62, -0.15, 0.0),
                 obj("ruler1", "ruler", 0.62, 0.2, 0.0))
    ready = [a for a in ground(scene).init if a[0] == "push-ready"]
    assert ready == [("push-ready", "ruler1", "table", "table", "table")]


def test_interfering_neighbours_are_pushed_apart_before_a_grasp():
    scene = desk(obj("pen1", "pen", 0.5, 0.0, 0.0), obj("pen2", "pen", 0.5, 0.025, 0.0))
    plan = _plan(scene)
    push = index_of(plan, "push-apart")
    assert set(plan[push].args[:2]) == {"pen1", "pen2"}
    assert push < index_of(plan, "contact-grasp", "pen1")
    assert push < index_of(plan, "contact-grasp", "pen2")


def test_far_apart_objects_need_no_push():
    scene = desk(obj("pen1", "pen", 0.5, 0.0, 0.0), obj("pen2", "pen", 0.5, 0.1, 0.0))
    assert all(step.action != "push-apart" for step in _plan(scene))


def test_ruler_on_paper_is_slid_off_before_its_push_grasp():
    scene = desk(obj("paper1", "paper", 0.55, 0.0, 0.1),
                 obj("ruler1", "ruler", 0.55, 0.0, 0.1, on="paper1"))
    plan = _plan(scene)
    slide = index_of(plan, "slide-off-paper", "ruler1", "paper1")
    assert slide < index_of(plan, "push-grasp-table-edge", "ruler1")
    assert slide < index_of(plan, "reorient", "paper1")


@pytest.mark.parametrize("planner", ["pyperplan", pytest.param("fd", marks=pytest.mark.fd)])
def test_papers_without_a_book_are_stacked(planner):
    scene = desk(obj("paper1", "paper", 0.4, -0.25, 0.3), obj("paper2", "paper", 0.62, 0.15, 0.0))
    result = plan_scene(scene, planner=planner)
    assert result.result.solved and result.replay.goal_reached
    assert [s.action for s in result.result.plan] == ["place-paper"]


def test_a_lone_sheet_is_squared_with_the_desk():
    plan = _plan(desk(obj("book1", "book", 0.5, 0.0, 0.4)))
    assert [s.action for s in plan] == ["reorient"]
    assert _plan(desk(obj("book1", "book", 0.5, 0.0, 0.0))) == ()


def test_paper_on_a_book_is_set_aside_when_another_book_must_go_below_it():
    scene = desk(obj("book1", "book", 0.4, -0.25, 0.0, size={"length_m": 0.26,
                                                               "width_m": 0.185,
                                                               "height_m": 0.02}),
                 obj("paper1", "paper", 0.4, -0.25, 0.1, on="book1"),
                 obj("book2", "book", 0.6, 0.2, 0.3))
    plan = _plan(scene)
    assert index_of(plan, "set-paper-aside", "paper1") < index_of(plan, "pry-and-stack", "book2")
    assert index_of(plan, "pry-and-stack", "book2") < index_of(plan, "place-paper", "paper1")
