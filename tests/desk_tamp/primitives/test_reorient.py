"""Reorient sketches: arc radius and sweep, corner choice and direction, result scene, IK."""

from __future__ import annotations

import math

import numpy as np
import pytest

from desk_tamp.geometry import contains_point, wrap_angle
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, Sketch
from desk_tamp.primitives.registry import primitive_for
from desk_tamp.primitives.reorient import (
    PAPER_PRESS_DEPTH_M,
    PUSHER_CLEARANCE_M,
    ReorientParams,
    push_height_m,
    reorient,
    yaw_error_rad,
)
from desk_tamp.scene import Scene
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.symbolic.grounding import ground, is_neat
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.solve import plan_scene

from .builders import ik_feasible, make_desk, make_obj

PAPER = (0.297, 0.21, None)
BOOK = (0.24, 0.17, 0.009)


def _sketches(scene: Scene, name: str) -> list[Sketch]:
    return list(reorient(PlanStep("reorient", (name.lower(),)), scene, ground(scene)))


def _arc(sketch: Sketch) -> list[MoveLinear]:
    return [s for s in sketch.steps if isinstance(s, MoveLinear) and "arc" in s.label]


def _angle(xy: np.ndarray, centre: np.ndarray) -> float:
    return math.atan2(float(xy[1] - centre[1]), float(xy[0] - centre[0]))


def test_registry_maps_the_action_here() -> None:
    assert primitive_for("reorient") is reorient


@pytest.mark.parametrize(("kind", "yaw"), [("book", 0.45), ("book", -0.6), ("book", 1.2),
                                           ("paper", 0.3), ("paper", -0.25)])
def test_arc_about_the_centre_half_diagonal_ten_waypoints_and_1_5_sweep(kind: str,
                                                                         yaw: float) -> None:
    size = PAPER if kind == "paper" else BOOK
    scene = make_desk(make_obj("Sheet", kind, 0.5, 0.0, yaw, size))
    obj = scene.get("Sheet")
    error = yaw_error_rad(scene, obj)
    assert error == pytest.approx(-wrap_angle(4 * (yaw - scene.table.axis_yaw_rad)) / 4)
    radius = 0.5 * math.hypot(obj.size.length_m, obj.size.width_m)
    sketches = _sketches(scene, "Sheet")
    assert len(sketches) == 4
    for sketch in sketches:
        assert sketch.carried is None
        # Straight fingers (the collision model): closed ones curl ~10 mm up, over a book.
        assert isinstance(sketch.steps[0], Grip) and sketch.steps[0].command == "relax"
        arc = _arc(sketch)
        assert len(arc) == ReorientParams().arc_waypoints
        down = next(s for s in sketch.steps if isinstance(s, MoveLinear))
        z_push = push_height_m(obj)
        for step in [down, *arc]:
            xy = step.T_base_tcp[:2, 3]
            assert float(np.linalg.norm(xy - obj.pose.xy)) == pytest.approx(radius)
            assert step.T_base_tcp[2, 3] == pytest.approx(z_push)
            np.testing.assert_allclose(step.T_base_tcp[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)
        # The sweep starts at a corner and runs 1.5 × the error, in the error's direction.
        angles = [_angle(s.T_base_tcp[:2, 3], obj.pose.xy) for s in arc]
        steps = np.diff(angles)
        steps = np.array([wrap_angle(a) for a in steps])
        assert np.all(np.sign(steps) == np.sign(error))
        params = ReorientParams()
        corner_angle = angles[0] - params.sweep_factor * error / params.arc_waypoints
        corner = obj.pose.xy + radius * np.array([math.cos(corner_angle),
                                                  math.sin(corner_angle)])
        assert min(np.linalg.norm(obj.footprint - corner, axis=1)) < 1e-9
        assert wrap_angle(angles[-1] - corner_angle) == pytest.approx(params.sweep_factor * error)
        # The pusher comes down outside the sheet, clear of its long edge.
        start = down.T_base_tcp[:2, 3]
        assert not contains_point(obj.footprint, start)
        local = _local(obj, start)
        assert abs(local[1]) == pytest.approx(0.5 * obj.size.width_m + PUSHER_CLEARANCE_M)
        # At the corner the arc presses into the long edge (inward along its normal) and
        # away from the short edge: the push acts on the long edge, turning the right way.
        corner_local = _local(obj, corner)
        move = _local(obj, arc[0].T_base_tcp[:2, 3]) - corner_local
        assert move[1] * np.sign(corner_local[1]) < 0.0
        assert move[0] * np.sign(corner_local[0]) > 0.0


@pytest.mark.parametrize(("kind", "expected_z_m"), [
    ("book", 0.5 * BOOK[2]),            # half the book's height
    ("paper", -PAPER_PRESS_DEPTH_M),    # tips pressed on the table beside the sheet's edge
])
def test_push_height(kind: str, expected_z_m: float) -> None:
    size = PAPER if kind == "paper" else BOOK
    scene = make_desk(make_obj("Sheet", kind, 0.5, 0.0, 0.3, size))
    assert push_height_m(scene.get("Sheet")) == pytest.approx(expected_z_m)
    assert PAPER_PRESS_DEPTH_M > 0.0


def _local(obj, xy: np.ndarray) -> np.ndarray:
    c, s = math.cos(obj.pose.yaw_rad), math.sin(obj.pose.yaw_rad)
    d = np.asarray(xy) - obj.pose.xy
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def test_result_is_square_with_the_desk_about_the_same_centre() -> None:
    scene = make_desk(make_obj("paper1", "paper", 0.55, -0.05, 0.2, PAPER))
    paper = scene.get("paper1")
    assert not is_neat(scene, paper)
    for sketch in _sketches(scene, "paper1"):
        turned = sketch.result_scene.get("paper1")
        assert (turned.pose.x_m, turned.pose.y_m) == (paper.pose.x_m, paper.pose.y_m)
        assert turned.pose.yaw_rad == pytest.approx(paper.pose.yaw_rad
                                                    + yaw_error_rad(scene, paper))
        assert is_neat(sketch.result_scene, turned)
        assert yaw_error_rad(sketch.result_scene, turned) == pytest.approx(0.0, abs=1e-12)


def test_allowed_contacts_are_the_sheet_and_its_support() -> None:
    scene = make_desk(make_obj("book1", "book", 0.5, 0.0, 0.3, BOOK))
    sketch = _sketches(scene, "book1")[0]
    down = next(s for s in sketch.steps if isinstance(s, MoveLinear))
    assert down.allowed.allows("finger_1", "table")
    assert not down.allowed.allows("finger_1", "book1")
    for step in _arc(sketch):
        assert step.allowed.allows("finger_3", "book1")
        assert step.allowed.allows("finger_3", "table")
        assert not step.allowed.allows("gripper_body", "book1")
    above = next(s for s in sketch.steps if isinstance(s, MoveTo))
    assert not above.allowed


def test_paper_on_a_sheet_is_squared_with_the_sheet_below() -> None:
    scene = make_desk(make_obj("book1", "book", 0.5, 0.0, 0.35, BOOK),
                  make_obj("paper1", "paper", 0.5, 0.0, 0.35 + 0.2 + math.pi, PAPER, on="book1"))
    paper = scene.get("paper1")
    assert yaw_error_rad(scene, paper) == pytest.approx(-0.2)
    for sketch in _sketches(scene, "paper1"):
        turned = sketch.result_scene.get("paper1")
        assert is_neat(sketch.result_scene, turned)
        down = next(s for s in sketch.steps if isinstance(s, MoveLinear))
        assert down.T_base_tcp[2, 3] == pytest.approx(paper.z_m - PAPER_PRESS_DEPTH_M)
        assert down.allowed.allows("finger_1", "book1")  # pressed on the book beside the edge
        assert sketch.result_scene.get("book1") == scene.get("book1")


def test_already_square_sheet_needs_no_push() -> None:
    scene = make_desk(make_obj("paper1", "paper", 0.5, 0.0, math.pi / 2, PAPER))
    (sketch,) = _sketches(scene, "paper1")
    assert sketch.steps == ()


@pytest.mark.parametrize("name", ["C211", "C212", "C213", "C331", "C333", "C422"])
def test_builtin_reorient_has_an_ik_feasible_sketch(name: str) -> None:
    scene = builtin_scene(name)
    planned = plan_scene(scene)
    steps = [s for s in planned.result.plan if s.action == "reorient"]
    assert steps, f"{name}: no reorient in the plan"
    sketches = list(reorient(steps[0], scene, planned.grounding))
    assert any(ik_feasible(s) for s in sketches)
    obj = next(o for o in scene.objects if o.id.lower() == steps[0].args[0])
    assert is_neat(sketches[0].result_scene, sketches[0].result_scene.get(obj.id))


@pytest.mark.slow
def test_first_sketch_refines_into_a_trajectory() -> None:
    """Integration: the refiner (IK, FCL with the declared contacts, OMPL, TOPP-RA) accepts it."""
    from desk_tamp.collision.world import CollisionWorld
    from desk_tamp.refine.plan import HOME_Q_RAD, ROBOT_MARGIN_M
    from desk_tamp.refine.sketch import refine_sketch
    from desk_tamp.robot import JointLimits

    scene = make_desk(make_obj("book1", "book", 0.5, 0.0, 0.3, BOOK))
    sketch = _sketches(scene, "book1")[0]
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    outcome = refine_sketch(sketch, world=world, q_start_rad=HOME_Q_RAD,
                            limits=JointLimits.ur5e_default(), speed_fraction=1.0, seed=0)
    assert outcome.ok, outcome.reason
