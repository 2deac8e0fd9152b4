"""The independent replay rejects what it should; grounding computes the right facts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desk_tamp.symbolic.grounding import NEIGHBOUR_DISTANCE_M, ground, interfering_pairs, is_neat
from desk_tamp.symbolic.pddl import desk_domain, parse_domain
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.push_paths import push_paths
from desk_tamp.symbolic.solve import plan_scene
from desk_tamp.symbolic.validate import replay

from .helpers import desk, obj


def _scene():
    return desk(obj("book1", "book", 0.45, -0.25, size={"length_m": 0.26, "width_m": 0.185,
                                                         "height_m": 0.02}),
                obj("book2", "book", 0.55, 0.15, 0.3),
                obj("pen1", "pen", 0.55, 0.15, 1.0))


def _replay(grounding, plan):
    return replay(tuple(plan), init=grounding.init, goal=grounding.goal,
                  objects=grounding.objects)


def test_replay_accepts_the_plan_and_rejects_a_reordered_one():
    result = plan_scene(_scene())
    plan = list(result.result.plan)
    assert _replay(result.grounding, plan).goal_reached
    swapped = [plan[-1], *plan[:-1]]
    checked = _replay(result.grounding, swapped)
    assert not checked.valid and checked.failed_step == 0
    assert "does not hold" in checked.reason


def test_replay_rejects_unknown_actions_wrong_types_and_short_plans():
    grounding = ground(_scene())
    bad_action = _replay(grounding, [PlanStep("teleport", ("pen1",))])
    assert not bad_action.valid and "unknown action" in bad_action.reason
    bad_type = _replay(grounding, [PlanStep("contact-grasp", ("book1", "table", "many", "many"))])
    assert not bad_type.valid and "must be small" in bad_type.reason
    short = _replay(grounding, [PlanStep("contact-grasp", ("pen1", "book2", "l1", "l0"))])
    assert short.valid and not short.goal_reached and "goal not reached" in short.reason


def test_problem_text_parses_and_names_every_object():
    grounding = ground(_scene())
    text = grounding.problem_pddl()
    for name, kind in grounding.objects:
        assert f"{name}" in text and kind in text
    assert "(:goal (and" in text


def test_domain_is_strips_with_typing_only():
    domain = desk_domain()
    assert set(domain.actions) >= {"contact-grasp", "push-grasp-table-edge",
                                   "push-grasp-book-edge", "pry-and-stack", "place-paper",
                                   "reorient", "push-apart", "slide-off-paper"}
    with pytest.raises(Exception, match="negative precondition"):
        parse_domain("(define (domain d) (:action a :parameters (?x) "
                     ":precondition (not (p ?x)) :effect (q ?x)))")


def test_interference_uses_polygon_gaps():
    close = desk(obj("pen1", "pen", 0.5, 0.0), obj("pen2", "pen", 0.5, 0.04))
    far = desk(obj("pen1", "pen", 0.5, 0.0), obj("pen2", "pen", 0.5, 0.06))
    assert interfering_pairs(close) == {frozenset({"pen1", "pen2"})}
    assert interfering_pairs(far) == set()
    # Paper is thin enough to ignore; what rests on a book does not interfere with it.
    with_paper = desk(obj("pen1", "pen", 0.4, -0.3), obj("paper1", "paper", 0.6, 0.0))
    assert interfering_pairs(with_paper) == set()
    assert interfering_pairs(_scene()) == set()


@settings(max_examples=40, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi))
def test_neatness_is_yaw_modulo_quarter_turns(yaw):
    scene = desk(obj("book1", "book", 0.5, 0.0, yaw))
    off = abs(math.remainder(yaw, math.pi / 2))
    if abs(off - math.radians(5)) > 1e-6:
        assert is_neat(scene, scene.get("book1")) == (off <= math.radians(5))


@settings(max_examples=40, deadline=None)
@given(x=st.floats(0.45, 0.65), y=st.floats(-0.3, 0.3), yaw=st.floats(-math.pi, math.pi))
def test_push_paths_follow_algorithm_1(x, y, yaw):
    scene = desk(obj("ruler1", "ruler", x, y, yaw, size={"length_m": 0.15, "width_m": 0.03,
                                                          "height_m": 0.002}))
    ruler = scene.get("ruler1")
    paths = push_paths(scene, ruler)
    assert paths, "some table edge is always within 45° of the ruler"
    outline = scene.table.outline_m
    for path in paths:
        a, b = outline[path.edge_index], outline[(path.edge_index + 1) % len(outline)]
        edge_yaw = math.atan2(*(b - a)[::-1])
        diff = abs(math.remainder(yaw - edge_yaw, math.pi))
        # PushDirection's parallel-ish edges come first; the others only as a fallback.
        assert (diff <= math.pi / 4 + 1e-9) != path.lengthwise
        # The grasp point is the foot of the perpendicular: on the edge, and the
        # offset from the ruler's centre is normal to the edge.
        along = (b - a) / np.linalg.norm(b - a)
        offset = path.foot_xy_m - ruler.pose.xy
        assert abs(float(offset @ along)) < 1e-9
        d, f = b - a, path.foot_xy_m - a
        assert abs(float(d[0] * f[1] - d[1] * f[0])) < 1e-9
    assert paths == sorted(paths, key=lambda p: (p.lengthwise, p.distance_m))
    assert not paths[0].lengthwise


def test_neighbour_threshold_matches_the_paper():
    assert pytest.approx(0.04) == NEIGHBOUR_DISTANCE_M
