"""Separating pushes: push-apart and slide-off-paper sketches, their geometry and results."""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import pytest

from desk_tamp.geometry import (
    centroid,
    contains_polygon,
    penetration_depth,
    polygon_distance,
)
from desk_tamp.primitives.base import (
    SHORT_APPROACH_HEIGHT_M,
    Grip,
    MoveLinear,
    MoveTo,
    Rejection,
    Sketch,
)
from desk_tamp.primitives.drag_slide import PRESS_DEPTH_M
from desk_tamp.primitives.push_apart import push_apart
from desk_tamp.primitives.push_grasp_poses import ray_polygon_interval
from desk_tamp.primitives.push_model import DEFAULT_SEPARATING_PUSH_PARAMS as SEPARATING
from desk_tamp.primitives.push_model import (
    PUSH_HEIGHT_FRACTION,
    PUSH_HEIGHT_MAX_FRACTION,
    PUSHER_CLEARANCE_M,
    PUSHER_HALF_DEPTH_M,
    PUSHER_VERTICAL_CLEARANCE_M,
    RETREAT_HEIGHT_M,
    SLOW_DESCENT_M,
    SUPPORT_MARGIN_M,
    SURFACE_CLEARANCE_M,
    TOP_CLEARANCE_M,
    TWO_FINGER_MIN_WIDTH_M,
    NoPush,
    NoPushCause,
    check_push,
    pusher_footprint,
    unit,
)
from desk_tamp.primitives.slide_off_paper import slide_off_paper
from desk_tamp.primitives.tilted_push import PRE_PUSH_CLEARANCE_M
from desk_tamp.refine.plan import refine_plan
from desk_tamp.scene import Scene, scene_from_dict
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.io import scene_to_dict
from desk_tamp.scene.model import TABLE
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.solve import plan_scene

from .builders import ik_feasible, make_desk, make_obj

TOL_M = 1e-9
FINGERS = "finger_*"


def _apart(scene: Scene, x: str, y: str) -> list[Sketch]:
    step = PlanStep("push-apart", (x, y, "d1", "d0", "d1", "d0"))
    return [s for s in push_apart(step, scene, ground(scene)) if isinstance(s, Sketch)]


@cache
def _builtin_apart(name: str, x: str, y: str) -> tuple[Scene, tuple[Sketch, ...]]:
    scene = builtin_scene(name)
    return scene, tuple(_apart(scene, x, y))


def _parts(sketch: Sketch) -> tuple[MoveTo, MoveLinear, MoveLinear, MoveLinear]:
    # Straight fingers: closed ones curl ~10 mm up and pass over a ruler, pen or book.
    relax, above, near, down, push, lift = sketch.steps
    assert isinstance(relax, Grip) and relax.command == "relax"
    assert isinstance(above, MoveTo)
    assert all(isinstance(m, MoveLinear) for m in (near, down, push, lift))
    # The descent ends in a short slow move (no overshoot of the sprung tips).
    np.testing.assert_allclose(near.T_base_tcp[:3, 3],
                               down.T_base_tcp[:3, 3] + [0.0, 0.0, SLOW_DESCENT_M])
    assert near.allowed == down.allowed
    return above, down, push, lift


def _moved_id(scene: Scene, sketch: Sketch, x: str, y: str) -> tuple[str, str]:
    """(pushed, other): which of the pair the sketch moves (push-apart may push either)."""
    moved = [i for i in (x, y) if sketch.result_scene.get(i).pose != scene.get(i).pose]
    assert len(moved) == 1
    return (moved[0], x if moved[0] == y else y)


def _displacement(before: Scene, after: Scene, object_id: str) -> np.ndarray:
    return after.get(object_id).pose.xy - before.get(object_id).pose.xy


APART_CASES = [
    ("C313", "ruler1", "pen1"),   # fingertips raised to pass over the 2 mm ruler
    ("C222", "book1", "book2"),
    ("C222", "book2", "book1"),
    ("C223", "pen1", "book1"),
    ("C342", "book2", "book1"),
    ("demo", "book2", "book1"),   # book1 carries the eraser resting on it
]


@pytest.mark.parametrize(("name", "x", "y"), APART_CASES)
def test_push_apart_leaves_a_5_cm_gap_on_the_same_support(name: str, x: str, y: str) -> None:
    scene, sketches = _builtin_apart(name, x, y)
    assert sketches, f"{name}: no push of {y} away from {x}"
    assert any(ik_feasible(s) for s in sketches)
    for sketch in sketches:
        pushed, other = _moved_id(scene, sketch, x, y)
        before = scene.get(pushed)
        result = sketch.result_scene
        after = result.get(pushed)
        assert polygon_distance(result.get(other).footprint, after.footprint) >= 0.05
        assert result.get(other) == scene.get(other)
        assert (after.support, after.z_m, after.pose.yaw_rad) == \
            (before.support, before.z_m, before.pose.yaw_rad)
        assert contains_polygon(scene.table.outline_m, after.footprint, tol_m=-SUPPORT_MARGIN_M)
        assert sketch.carried is None
        assert ("interferes", x, y) not in ground(result).init
        for third in scene.objects:  # nothing else moves, unless it rides on the pushed one
            if third.id != pushed and third.support != pushed:
                assert result.get(third.id) == third


@pytest.mark.parametrize(("name", "x", "y"), APART_CASES)
def test_push_apart_motion_geometry(name: str, x: str, y: str) -> None:
    scene, sketches = _builtin_apart(name, x, y)
    for sketch in sketches:
        pushed, _ = _moved_id(scene, sketch, x, y)
        obj = scene.get(pushed)
        above, down, push, lift = _parts(sketch)
        shift = _displacement(scene, sketch.result_scene, pushed)
        u = shift / float(np.hypot(*shift))
        start, end = down.T_base_tcp[:3, 3], push.T_base_tcp[:3, 3]
        # Free motion to above the pre-push pose, straight down, push along u, straight up.
        up = np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(above.T_base_tcp[:3, 3], start + SHORT_APPROACH_HEIGHT_M * up)
        np.testing.assert_allclose(lift.T_base_tcp[:3, 3], end + RETREAT_HEIGHT_M * up)
        travel = end - start
        assert abs(travel[2]) < TOL_M
        np.testing.assert_allclose(travel[:2] / float(np.hypot(*travel[:2])), u, atol=1e-9)
        assert float(np.hypot(*travel[:2])) >= float(np.hypot(*shift)) + PRE_PUSH_CLEARANCE_M
        for m in (above, down, push, lift):  # pointing down, the pusher face along the push
            np.testing.assert_allclose(m.T_base_tcp[:3, 2], [0, 0, -1], atol=TOL_M)
            assert abs(abs(float(m.T_base_tcp[:2, 0] @ u)) - 1.0) < 1e-9
        # The pusher starts clear behind the object, ends with its face on its moved back.
        pusher = pusher_footprint(start[:2], u, grow_m=0.0)
        assert polygon_distance(pusher, obj.footprint) >= PUSHER_CLEARANCE_M - TOL_M
        moved = sketch.result_scene.get(pushed).footprint
        face = end[:2] + PUSHER_HALF_DEPTH_M * u
        assert penetration_depth(pusher_footprint(end[:2], u, grow_m=0.001), moved) > 0.0
        assert float(np.min((moved - face) @ u)) > -1e-3 - PUSHER_HALF_DEPTH_M
        # Fingertips at half its height above its support, raised only to clear a low object.
        height = start[2] - obj.z_m
        assert PUSH_HEIGHT_FRACTION * obj.size.height_m - TOL_M <= height
        assert height <= PUSH_HEIGHT_MAX_FRACTION * obj.size.height_m + TOL_M
        # The object spans both leading fingertips across the push.
        n = np.array([-u[1], u[0]])
        across = obj.footprint @ n
        assert float(across.max() - across.min()) >= TWO_FINGER_MIN_WIDTH_M


def test_fingertips_pass_over_a_low_neighbour() -> None:
    scene, sketches = _builtin_apart("C313", "ruler1", "pen1")
    ruler = scene.get("ruler1")
    sketch = sketches[0]
    _, down, _, _ = _parts(sketch)
    assert down.T_base_tcp[2, 3] >= ruler.top_z_m + PUSHER_VERTICAL_CLEARANCE_M - TOL_M
    # Straight away from the ruler: across the pen's long side.
    shift = _displacement(scene, sketch.result_scene, "pen1")
    pen_axis = np.array([math.cos(scene.get("pen1").pose.yaw_rad),
                         math.sin(scene.get("pen1").pose.yaw_rad)])
    assert abs(float(shift @ pen_axis)) < 0.1 * float(np.hypot(*shift))


@pytest.mark.parametrize(("name", "x", "y"), APART_CASES)
def test_push_apart_declares_only_finger_support_and_pushed_object_contacts(
        name: str, x: str, y: str) -> None:
    scene, sketches = _builtin_apart(name, x, y)
    sheets = {(FINGERS, o.id) for o in scene.objects if o.kind.value == "paper"}
    for sketch in sketches:
        pushed, other = _moved_id(scene, sketch, x, y)
        surfaces = {(FINGERS, s) for s in scene.supports_chain(pushed)}
        above, down, push, lift = _parts(sketch)
        assert not above.allowed
        assert surfaces <= down.allowed.pairs <= surfaces | sheets
        assert push.allowed.pairs == down.allowed.pairs | {(FINGERS, pushed)}
        assert lift.allowed == push.allowed
        assert (FINGERS, other) not in push.allowed.pairs


def test_push_apart_clears_a_rulers_push_path() -> None:
    # ruler2 lies across the strip ruler1 sweeps on its way to the edge y = -0.45 m.
    scene = make_desk(make_obj("ruler1", "ruler", 0.45, -0.2, size=(0.20, 0.03, 0.002)),
                  make_obj("ruler2", "ruler", 0.54, -0.35, math.pi / 2, size=(0.15, 0.025, 0.002)))
    swept = ground(scene).push_paths["ruler1"].swept_m
    assert penetration_depth(swept, scene.get("ruler2").footprint) > 0.0
    sketches = _apart(scene, "ruler1", "ruler2")
    assert sketches and any(ik_feasible(s) for s in sketches)
    for sketch in sketches:
        result = sketch.result_scene
        if result.get("ruler2") != scene.get("ruler2"):  # ruler2 pushed clear of the path
            assert polygon_distance(swept, result.get("ruler2").footprint) >= 0.05
        else:  # or ruler1 pushed so that its new path misses ruler2
            assert result.get("ruler1") != scene.get("ruler1")
        assert ("interferes", "ruler1", "ruler2") not in ground(result).init


def test_push_apart_never_pushes_off_the_table() -> None:
    # The pen lies 2.5 cm from the edge with a ruler on its inner side: away is off the desk.
    scene = make_desk(make_obj("ruler1", "ruler", 0.5, -0.36, size=(0.30, 0.035, 0.002)),
                  make_obj("pen1", "pen", 0.5, -0.385, size=(0.14, 0.01, 0.01)))
    for sketch in _apart(scene, "ruler1", "pen1"):
        assert contains_polygon(scene.table.outline_m, sketch.result_scene.get("pen1").footprint,
                                tol_m=-SUPPORT_MARGIN_M)


def test_push_apart_without_a_push_names_what_is_in_the_way() -> None:
    # A pen near an eraser, boxed in by two rulers along both long sides and a book at
    # each end: every push of either meets one of them.
    scene = make_desk(make_obj("pen1", "pen", 0.5, 0.0, size=(0.14, 0.01, 0.01)),
                      make_obj("eraser1", "eraser", 0.5, 0.025, size=(0.05, 0.02, 0.01)),
                      make_obj("ruler1", "ruler", 0.5, 0.06, size=(0.20, 0.035, 0.002)),
                      make_obj("ruler2", "ruler", 0.5, -0.03, size=(0.20, 0.035, 0.002)),
                      make_obj("book1", "book", 0.3, 0.015, size=(0.21, 0.15, 0.02), yaw=1.5708),
                      make_obj("book2", "book", 0.7, 0.015, size=(0.21, 0.15, 0.02), yaw=1.5708))
    step = PlanStep("push-apart", ("pen1", "eraser1", "d1", "d0", "d1", "d0"))
    items = list(push_apart(step, scene, ground(scene)))
    (rejection,) = items
    assert isinstance(rejection, Rejection) and rejection.action == step
    assert rejection.in_the_way and all(p in ("pen1", "eraser1") for p, _ in rejection.in_the_way)
    assert {b for _, b in rejection.in_the_way} <= {"ruler1", "ruler2", "book1", "book2"}
    assert "in the way" in rejection.reason


def _pens_in_a_corner() -> Scene:
    """Two pens side by side in the table's corner, along its near edge."""
    return make_desk(make_obj("pen1", "pen", 0.29, -0.43, size=(0.14, 0.01, 0.01)),
                     make_obj("pen2", "pen", 0.29, -0.415, size=(0.14, 0.01, 0.01)))


def test_an_unfit_push_says_why() -> None:
    scene = _pens_in_a_corner()
    pen1, pen2 = scene.get("pen1"), scene.get("pen2")
    off = check_push(scene, pen1, direction_rad=-math.pi / 2, distance_m=0.05, support=TABLE)
    assert off == NoPush(NoPushCause.OFF_SUPPORT)
    lengthwise = check_push(scene, pen1, direction_rad=0.0, distance_m=0.05, support=TABLE)
    assert lengthwise == NoPush(NoPushCause.NARROW)
    onto = check_push(scene, pen2, direction_rad=-math.pi / 2, distance_m=0.01, support=TABLE)
    assert onto == NoPush(NoPushCause.BLOCKED, ("pen1",))


def test_push_apart_with_nothing_in_the_way_says_why_no_push_fits() -> None:
    scene = _pens_in_a_corner()
    step = PlanStep("push-apart", ("pen1", "pen2", "d1", "d0", "d1", "d0"))
    (rejection,) = push_apart(step, scene, ground(scene))
    assert isinstance(rejection, Rejection) and rejection.in_the_way == ()
    assert "in the way: nothing in particular (upright pushes refused: " in rejection.reason
    assert f" {NoPushCause.OFF_SUPPORT.value}" in rejection.reason  # "N off its support"
    # The tilted fingertip, tried lengthwise, meets the pens (TiltedPushHit), and says so.
    assert " (tilted pushers refused: " in rejection.reason and " meeting pen1" in rejection.reason
    # The lengthwise pushes themselves that leave the table are counted too.
    assert f" (tilted pushes refused: 2 {NoPushCause.OFF_SUPPORT.value})" in rejection.reason
    failure = refine_plan(scene, (step,)).failure
    assert failure is not None and rejection.reason in failure.summary()


def test_an_unfit_tilted_pusher_says_what_it_meets() -> None:
    from desk_tamp.primitives.tilted_push import (
        FINGER_NAMES,
        TiltedPushHit,
        plan_tilted_pushes,
    )

    scene = _pens_in_a_corner()
    pen2 = scene.get("pen2")
    unfit: list[TiltedPushHit] = []
    # Pushed lengthwise, pen2's tilted pushers all put a finger into pen1, 15 mm beside it.
    found = plan_tilted_pushes(scene, pen2, direction_rad=pen2.pose.yaw_rad, distance_m=0.05,
                               yaws_rad=(pen2.pose.yaw_rad - math.pi / 2,), unfit=unfit)
    assert not found and unfit
    assert {h.obstacle for h in unfit} == {"pen1"}
    assert {h.link for h in unfit} <= set(FINGER_NAMES)


def test_an_object_too_low_for_a_tilted_fingertip_says_so() -> None:
    from desk_tamp.primitives.tilted_push import TiltTooLow, plan_tilted_pushes

    scene = make_desk(make_obj("ruler1", "ruler", 0.45, 0.0, size=(0.30, 0.03, 0.002)))
    ruler = scene.get("ruler1")
    unfit: list = []
    found = plan_tilted_pushes(scene, ruler, direction_rad=0.0, distance_m=0.05,
                               yaws_rad=(-math.pi / 2,), unfit=unfit)
    assert found == [] and unfit == [TiltTooLow(obj_id="ruler1", height_m=0.002)]


def test_push_apart_turns_aside_when_straight_away_is_blocked() -> None:
    # Books 2 cm apart: no room for the pusher between them, so the push goes round.
    scene, sketches = _builtin_apart("C222", "book1", "book2")
    assert any(sketch.result_scene.get("book2") != scene.get("book2") for sketch in sketches)
    for sketch in sketches:
        shift = _displacement(scene, sketch.result_scene, "book2")
        if not np.any(shift):
            continue  # book1 pushed instead
        away = centroid(scene.get("book2").footprint) - centroid(scene.get("book1").footprint)
        cos = float(shift @ away) / float(np.hypot(*shift) * np.hypot(*away))
        assert cos < math.cos(math.radians(20.0))


def _slide_step(name: str) -> tuple[Scene, PlanStep, Any]:
    scene = builtin_scene(name)
    planned = plan_scene(scene)
    step = next(s for s in planned.result.plan if s.action == "slide-off-paper")
    return scene, step, planned.grounding


@pytest.mark.parametrize("name", ["C311", "C411"])
def test_slide_off_paper_leaves_the_ruler_on_the_table_toward_its_push_path(name: str) -> None:
    scene, step, grounding = _slide_step(name)
    ruler_id, paper_id = step.args[:2]
    ruler, paper = scene.get(ruler_id), scene.get(paper_id)
    sketches = list(slide_off_paper(step, scene, grounding))
    assert sketches and any(ik_feasible(s) for s in sketches)
    foot = np.asarray(grounding.push_paths[ruler_id].foot_xy_m)
    across = np.array([-math.sin(ruler.pose.yaw_rad), math.cos(ruler.pose.yaw_rad)])
    for index, sketch in enumerate(sketches):
        moved = sketch.result_scene.get(ruler_id)
        assert (moved.support, moved.z_m) == (TABLE, scene.table.top_z_m)
        assert moved.pose.yaw_rad == ruler.pose.yaw_rad
        gap = polygon_distance(paper.footprint, moved.footprint)
        assert gap >= SEPARATING.slide_off_gap_m - TOL_M
        assert contains_polygon(scene.table.outline_m, moved.footprint, tol_m=-SUPPORT_MARGIN_M)
        assert sketch.result_scene.get(paper_id) == paper
        assert sketch.carried is None
        shift = moved.pose.xy - ruler.pose.xy
        # Sideways, or (the wider alternatives) 45° off a side, or along the ruler.
        off_side = math.degrees(math.acos(min(1.0, abs(float(shift @ across))
                                              / float(np.hypot(*shift)))))
        assert min(abs(off_side - a) for a in (0.0, 45.0, 90.0)) < 1e-6
        toward = float(shift @ (foot - ruler.pose.xy)) > 0.0
        if index < 2:  # the preferred slide (two wrists) goes sideways toward the foot
            assert off_side < 1e-6
            assert toward
            assert np.hypot(*(foot - moved.pose.xy)) < np.hypot(*(foot - ruler.pose.xy))
    assert any(float((s.result_scene.get(ruler_id).pose.xy - ruler.pose.xy)
                     @ (foot - ruler.pose.xy)) < 0.0 for s in sketches), "no opposite slide"


@pytest.mark.parametrize("name", ["C311", "C411"])
def test_slide_off_paper_pushes_the_far_long_side_just_above_the_paper(name: str) -> None:
    scene, step, grounding = _slide_step(name)
    ruler_id, paper_id = step.args[:2]
    ruler = scene.get(ruler_id)
    allowed = {(FINGERS, ruler_id), (FINGERS, paper_id), (FINGERS, TABLE)}
    across = np.array([-math.sin(ruler.pose.yaw_rad), math.cos(ruler.pose.yaw_rad)])

    def sideways(sketch) -> bool:  # the first alternatives; the wider ones come after
        shift = sketch.result_scene.get(ruler_id).pose.xy - ruler.pose.xy
        return abs(float(shift @ across)) == pytest.approx(float(np.hypot(*shift)))

    pushes = [s for s in slide_off_paper(step, scene, grounding)
              if s.variant.startswith("slide") and sideways(s)]
    assert pushes
    for sketch in pushes:
        above, down, push, lift = _parts(sketch)
        shift = sketch.result_scene.get(ruler_id).pose.xy - ruler.pose.xy
        u = shift / float(np.hypot(*shift))
        start = down.T_base_tcp[:3, 3]
        # On the line through the ruler's centre, the face PRE_PUSH_CLEARANCE_M behind the
        # midpoint of the long side away from the destination.
        far_mid = ruler.pose.xy - 0.5 * ruler.size.width_m * u
        offset = start[:2] - far_mid
        assert abs(float(offset @ np.array([-u[1], u[0]]))) < 1e-9
        assert float(-(offset @ u)) == pytest.approx(PUSHER_HALF_DEPTH_M + PRE_PUSH_CLEARANCE_M)
        # Low enough to meet the 2 mm ruler's side, high enough to clear the paper.
        assert start[2] == pytest.approx(max(
            ruler.z_m + 0.5 * ruler.size.height_m,
            min(ruler.z_m + SURFACE_CLEARANCE_M, ruler.top_z_m - TOP_CLEARANCE_M)))
        assert not above.allowed
        for m in (down, push, lift):
            assert m.allowed.pairs <= allowed
        assert (FINGERS, ruler_id) in push.allowed.pairs


@pytest.mark.parametrize("name", ["C311", "C411"])
def test_slide_off_paper_first_presses_on_the_ruler_and_drags_it(name: str) -> None:
    scene, step, grounding = _slide_step(name)
    ruler_id, paper_id = step.args[:2]
    ruler = scene.get(ruler_id)
    sketches = list(slide_off_paper(step, scene, grounding))
    drags = [s for s in sketches if s.variant.startswith("press and drag")]
    assert drags and sketches[0] is drags[0]
    allowed = {(FINGERS, ruler_id), (FINGERS, paper_id), (FINGERS, TABLE)}
    for sketch in drags:
        close, above, near, press, drag, lift = sketch.steps
        assert isinstance(above, MoveTo) and not above.allowed
        assert isinstance(close, Grip) and close.command == "close"
        # The bundle comes down on the ruler's centre, closing across it, and presses.
        np.testing.assert_allclose(press.T_base_tcp[:2, 3], ruler.pose.xy, atol=1e-12)
        across = np.array([-np.sin(ruler.pose.yaw_rad), np.cos(ruler.pose.yaw_rad)])
        assert abs(float(press.T_base_tcp[:2, 1] @ across)) == pytest.approx(1.0)
        assert press.T_base_tcp[2, 3] == pytest.approx(ruler.top_z_m - PRESS_DEPTH_M)
        # It drags the ruler by the intended shift at the pressing height, then lifts.
        shift = sketch.result_scene.get(ruler_id).pose.xy - ruler.pose.xy
        np.testing.assert_allclose(drag.T_base_tcp[:2, 3] - press.T_base_tcp[:2, 3], shift,
                                   atol=1e-12)
        assert drag.T_base_tcp[2, 3] == press.T_base_tcp[2, 3] < lift.T_base_tcp[2, 3]
        for m in (near, press, drag, lift):
            assert m.allowed.pairs <= allowed and (FINGERS, ruler_id) in m.allowed.pairs
        assert sketch.result_scene.get(ruler_id).support == TABLE


def test_slide_off_paper_goes_the_other_way_when_an_object_is_in_the_way() -> None:
    data = scene_to_dict(builtin_scene("C311"))
    data["objects"].append(make_obj("eraser1", "eraser", 0.66, -0.20, 0.45,
                                size=(0.05, 0.02, 0.01)))
    scene = scene_from_dict(data)
    grounding = ground(scene)
    ruler = scene.get("ruler1")
    foot = np.asarray(grounding.push_paths["ruler1"].foot_xy_m)
    step = PlanStep("slide-off-paper", ("ruler1", "paper1"))
    sketches = list(slide_off_paper(step, scene, grounding))
    assert sketches
    first = sketches[0].result_scene.get("ruler1")  # the other side, sideways
    assert float((first.pose.xy - ruler.pose.xy) @ (foot - ruler.pose.xy)) < 0.0
    for sketch in sketches:
        moved = sketch.result_scene.get("ruler1")
        swept_end = moved.footprint
        assert penetration_depth(swept_end, scene.get("eraser1").footprint) == 0.0


def test_a_ruler_boxed_in_on_its_paper_is_rejected_with_the_count_of_each_reason() -> None:
    base = builtin_scene("C311")
    ruler, paper = base.get("ruler1"), base.get("paper1")
    data = scene_to_dict(base)
    for i, turn_deg in enumerate(range(0, 360, 45)):  # an eraser just off the sheet each way
        u = unit(ruler.pose.yaw_rad + math.radians(turn_deg))
        xy = ruler.pose.xy + (ray_polygon_interval(ruler.pose.xy, u, paper.footprint)[1]
                              + 0.04) * u
        data["objects"].append(make_obj(f"eraser{i + 1}", "eraser", float(xy[0]),
                                        float(xy[1]), 0.0, size=(0.05, 0.02, 0.01)))
    scene = scene_from_dict(data)
    step = PlanStep("slide-off-paper", ("ruler1", "paper1"))
    (rejection,) = slide_off_paper(step, scene, ground(scene))
    assert isinstance(rejection, Rejection) and rejection.action == step
    assert "no slide of ruler1 off paper1 in 8 directions" in rejection.reason
    assert "8 refused by the push checks" in rejection.reason and "eraser" in rejection.reason
    # Each refusal's typed cause is counted (lengthwise the ruler is narrower than the pusher).
    assert (f"(2 {NoPushCause.NARROW.value}, 1 {NoPushCause.OFF_SUPPORT.value}, "
            f"5 {NoPushCause.BLOCKED.value}; in the way: eraser") in rejection.reason
    failure = refine_plan(scene, (step,)).failure
    assert failure is not None and rejection.reason in failure.summary()


# --- Tilted single-fingertip pushes for tight pairs -------------------------------------

TIGHT = [("C213", "pen1", "pen2"), ("C323", "eraser1", "pen1"), ("C423", "lead_case1", "pen1")]


def _tilted(name: str, x: str, y: str):
    from desk_tamp.primitives.push_apart import tilted_push_apart

    scene = builtin_scene(name)
    step = PlanStep("push-apart", (x, y, "d1", "d0", "d1", "d0"))
    return scene, list(tilted_push_apart(step, scene, ground(scene)))


@pytest.mark.parametrize(("name", "x", "y"), TIGHT)
def test_tight_pair_gets_tilted_pushes_only_after_upright_ones(name, x, y):
    _, sketches = _builtin_apart(name, x, y)
    assert sketches and all(s.variant.startswith("tilted fingertip") for s in sketches)
    assert [s.variant for s in sketches] == [s.variant for s in _tilted(name, x, y)[1]]


@pytest.mark.parametrize(("name", "x", "y"), TIGHT)
def test_tilted_pusher_geometry(name, x, y):
    from desk_tamp.primitives.tilted_push import (
        TILTED_CLEARANCE_M,
        check_tilted_push,
        finger_tips_m,
        object_prism,
        robot_samples_m,
        sweep_hits,
    )
    from desk_tamp.robot.gripper import SOFT_GRIPPER

    scene, sketches = _tilted(name, x, y)
    assert sketches
    for sketch in sketches:
        relax, above, down, push, lift = sketch.steps
        assert isinstance(relax, Grip) and relax.command == "relax"
        moved = next(o for o in sketch.result_scene.objects
                     if not np.allclose(o.pose.xy, scene.get(o.id).pose.xy))
        other = scene.get(y) if moved.id.lower() == x.lower() else scene.get(x)
        obj = scene.get(moved.id)
        tips = finger_tips_m(down.T_base_tcp)
        pusher = min(tips, key=lambda f: tips[f][2])
        tip_z = tips[pusher][2] - obj.z_m
        # The pushing fingertip's centre is at half the object's height or a little
        # above, its lowest rim above the surface.
        assert 0.45 * obj.size.height_m <= tip_z <= 0.75 * obj.size.height_m
        tilt = math.acos(-float(down.T_base_tcp[2, 2]))
        assert tip_z - SOFT_GRIPPER.finger_radius_m * math.sin(tilt) > 0.0
        # The raised fingers are well above the neighbour's top, by more than the margin.
        raised = sorted(p[2] for p in tips.values())[2:]
        lowest_rim = min(raised) - SOFT_GRIPPER.finger_radius_m * math.sin(tilt)
        assert lowest_rim > other.top_z_m + TILTED_CLEARANCE_M
        # Nothing of the grown robot meets the neighbour on the way down, pushing or up.
        vector = push.T_base_tcp[:3, 3] - down.T_base_tcp[:3, 3]
        assert abs(vector[2]) < 1e-12
        prism = object_prism(other)
        for points in robot_samples_m(down.T_base_tcp, grow_m=TILTED_CLEARANCE_M).values():
            assert not sweep_hits(points, above.T_base_tcp[:3, 3] - down.T_base_tcp[:3, 3],
                                  prism)
            assert not sweep_hits(points, vector, prism)
        for points in robot_samples_m(push.T_base_tcp, grow_m=TILTED_CLEARANCE_M).values():
            assert not sweep_hits(points, lift.T_base_tcp[:3, 3] - push.T_base_tcp[:3, 3],
                                  prism)
        checked = check_tilted_push(scene, obj, T_start=down.T_base_tcp, push_m=vector)
        assert isinstance(checked, tuple)  # the sheets brushed, not a TiltedPushHit
        # The push is along the object's long axis and leaves the pair >= 0.05 m apart.
        shift = moved.pose.xy - obj.pose.xy
        along = np.array([math.cos(obj.pose.yaw_rad), math.sin(obj.pose.yaw_rad)])
        assert abs(float(along[0] * shift[1] - along[1] * shift[0])) < 1e-9
        assert polygon_distance(moved.footprint, other.footprint) >= 0.05
        assert contains_polygon(scene.table.outline_m, moved.footprint, tol_m=-SUPPORT_MARGIN_M)
        pair = ("interferes", x.lower(), y.lower())
        assert pair not in ground(sketch.result_scene).init


def test_sweep_hits_a_prism_only_when_the_swept_points_enter_it():
    from desk_tamp.primitives.tilted_push import Prism, sweep_hits

    box = Prism("b", np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]]), 0.0, 0.01)
    point = np.array([[-0.05, 0.05, 0.005]])
    assert sweep_hits(point, np.array([0.1, 0.0, 0.0]), box)
    assert not sweep_hits(point, np.array([0.04, 0.0, 0.0]), box)
    assert not sweep_hits(point + np.array([0.0, 0.0, 0.01]), np.array([0.2, 0.0, 0.0]), box)
    assert sweep_hits(np.array([[0.05, 0.05, -0.02]]), np.array([0.0, 0.0, 0.05]), box)


def test_push_apart_from_an_object_gone_to_the_holder_moves_nothing() -> None:
    from desk_tamp.primitives.push_apart import push_apart_from

    scene = make_desk(make_obj("pen1", "pen", 0.5, 0.0, size=(0.14, 0.01, 0.01)),
                      make_obj("pen2", "pen", 0.3, 0.36, size=(0.14, 0.01, 0.01), on="holder"))
    step = PlanStep("push-apart-from", ("pen1", "pen2", "d1", "d0"))
    (sketch,) = list(push_apart_from(step, scene, ground(scene)))
    assert sketch.steps == () and sketch.result_scene == scene


def test_push_directions_that_never_clear_are_counted() -> None:
    from desk_tamp.primitives.push_apart import (
        MAX_PUSH_M,
        PushApartSkip,
        _upright_pushes_apart,
    )

    # Two 0.30 m books side by side 1 cm apart: pushed lengthwise (±90° off straight away)
    # neither clears the other within MAX_PUSH_M (0.20 m).
    scene = make_desk(make_obj("book1", "book", 0.5, -0.105, size=(0.30, 0.20, 0.02)),
                      make_obj("book2", "book", 0.5, 0.105, size=(0.30, 0.20, 0.02)))
    step = PlanStep("push-apart", ("book1", "book2", "d1", "d0", "d1", "d0"))
    unfit: list = []
    list(_upright_pushes_apart(step, scene, ground(scene), pushed=scene.get("book2"),
                               other=scene.get("book1"),
                               pair=("interferes", "book1", "book2"),
                               params=SEPARATING, unfit=unfit))
    assert unfit.count(PushApartSkip.NEVER_CLEARS) >= 2
    assert f"{MAX_PUSH_M:.2f} m" in PushApartSkip.NEVER_CLEARS.value
