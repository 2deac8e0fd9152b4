"""Pry-and-stack sketches: prying angle, pry point, tilt, pull waypoints, result scene, IK."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, Sketch
from desk_tamp.primitives.pry_grasp import (
    DEFAULT_PRY_PARAMS,
    PRY_FINGERTIP_SPAN_M,
    PryGraspError,
    PryParams,
    contact_pose,
    fingertip_offsets_tcp_m,
    leading_corner_tcp_m,
    long_edge_midpoint,
    long_edge_normals,
    pry_and_stack,
    pry_geometries,
    prying_angle_rad,
)
from desk_tamp.primitives.registry import primitive_for
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.scene import Scene
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.symbolic.grounding import ground, is_neat
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.solve import plan_scene

from .builders import ik_feasible, make_desk


def _book(oid: str, x: float, y: float, yaw: float, size: tuple[float, float, float]) -> dict:
    return {"id": oid, "kind": "book", "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw},
            "size": {"length_m": size[0], "width_m": size[1], "height_m": size[2]}}


@pytest.fixture
def scene() -> Scene:
    """A 15 mm book (the mover) beside a larger book (the stack's base)."""
    return make_desk(_book("Book1", 0.45, -0.20, 0.2, (0.26, 0.185, 0.012)),
                 _book("book2", 0.58, 0.16, -0.3, (0.24, 0.17, 0.015)))


STEP = PlanStep("pry-and-stack", ("book2", "table", "book1", "many", "many"))


def _sketches(scene: Scene) -> list[Sketch]:
    return list(pry_and_stack(STEP, scene, ground(scene)))


def _sketches_with(scene: Scene, params: PryParams) -> list[Sketch]:
    return list(pry_and_stack(STEP, scene, ground(scene), params=params))


def _labelled(sketch: Sketch, text: str) -> list[MoveTo | MoveLinear]:
    return [s for s in sketch.steps if isinstance(s, MoveTo | MoveLinear) and text in s.label]


def test_prying_angle_is_asin_of_thickness_over_span() -> None:
    assert math.degrees(prying_angle_rad(0.015)) == pytest.approx(9.08, abs=0.005)
    for t in (0.0025, 0.0065, 0.009, 0.012):
        assert prying_angle_rad(t) == pytest.approx(math.asin(t / PRY_FINGERTIP_SPAN_M))
    with pytest.raises(PryGraspError):
        prying_angle_rad(0.1)


def test_registry_maps_the_action_here() -> None:
    assert primitive_for("pry-and-stack") is pry_and_stack


def test_contact_puts_the_outer_tip_at_the_spine_bottom_edge_tilted_by_the_angle(
        scene: Scene) -> None:
    book, target = scene.get("book2"), scene.get("Book1")
    first = _sketches(scene)[0]
    (contact,) = _labelled(first, "contact")
    T = contact.T_base_tcp
    midpoints = [long_edge_midpoint(book, n) for n in long_edge_normals(book)]
    nearest = min(midpoints, key=lambda m: float(np.linalg.norm(m - target.pose.xy)))
    normal = (nearest - book.pose.xy) / np.linalg.norm(nearest - book.pose.xy)
    alpha = prying_angle_rad(book.size.height_m)
    y_axis = T[:3, 1]
    assert abs(y_axis[2]) == pytest.approx(math.sin(alpha))
    # The lower fingertip is the outer one: moving along y downward goes outward.
    lower = -np.sign(y_axis[2]) * y_axis
    assert float(lower[:2] @ normal) > 0.0
    # Fingers close across the edge: the horizontal part of y is along the edge normal.
    assert abs(float(y_axis[:2] @ normal)) == pytest.approx(math.cos(alpha))
    # The outer finger's leading corner (its straight pad's end) just outside the edge,
    # centred on the edge's midpoint along it.
    params = DEFAULT_PRY_PARAMS
    wrist = 1.0 if float(y_axis[:2] @ normal) > 0 else -1.0
    corner = T[:3, :3] @ leading_corner_tcp_m(params.contact_grip, wrist) + T[:3, 3]
    assert float((corner[:2] - nearest) @ normal) == pytest.approx(params.edge_clearance_m)
    along = np.array([-normal[1], normal[0]])
    assert float((T[:2, 3] - nearest) @ along) == pytest.approx(0.0, abs=1e-9)
    # The outer round tip stands a curled pad's thickness (less the press) above the
    # support, its end face's lowest rim point counted, unless the inner one holds it up.
    tip = T[:3, :3] @ fingertip_offsets_tcp_m(params.contact_grip)[0 if wrist > 0 else 1] \
        + T[:3, 3]
    lowest = tip[2] - SOFT_GRIPPER.finger_radius_m * math.sin(alpha)
    assert lowest >= book.z_m + SOFT_GRIPPER.pad_under_tip_m - params.press_m - 1e-9


def test_the_spine_field_picks_the_pried_edge() -> None:
    base = [_book("book2", 0.58, 0.16, -0.3, (0.24, 0.17, 0.015))]
    for spine, sign in (("+y", 1.0), ("-y", -1.0)):
        mover = {**_book("Book1", 0.45, -0.20, 0.2, (0.26, 0.185, 0.012)), "spine": spine}
        desk = make_desk(mover, *base)
        book = desk.get("Book1")
        step = PlanStep("pry-and-stack", ("book1", "table", "book2", "many", "many"))
        sketches = list(pry_and_stack(step, desk, ground(desk)))
        assert len(sketches) == 2  # the spine only, both wrists
        assert all("the spine" in s.variant for s in sketches)
        plus, minus = long_edge_normals(book)
        spine_normal = plus if sign > 0 else minus
        for sketch in sketches:
            (contact,) = _labelled(sketch, "contact")
            offset = contact.T_base_tcp[:2, 3] - book.pose.xy
            assert float(offset @ spine_normal) > 0.5 * book.size.width_m - 0.05


def test_prying_levels_the_gripper_about_the_outer_fingertip(scene: Scene) -> None:
    first = _sketches(scene)[0]
    pry = _labelled(first, "pry the spine up")
    assert len(pry) == DEFAULT_PRY_PARAMS.pry_waypoints
    np.testing.assert_allclose(pry[-1].T_base_tcp[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
    (contact,) = _labelled(first, "contact")
    book = scene.get("book2")
    g = pry_geometries(book, scene.get("Book1"))[0]
    wrist = 1.0 if float(contact.T_base_tcp[:2, 1] @ g.edge_normal_xy) > 0 else -1.0
    _, pivot = contact_pose(book, g, wrist=wrist)
    # A rotation about the outer fingertip keeps the TCP's distance to it.
    for step in pry:
        assert np.linalg.norm(step.T_base_tcp[:3, 3] - pivot) == pytest.approx(
            np.linalg.norm(contact.T_base_tcp[:3, 3] - pivot))
    other = _sketches_with(scene, dataclasses.replace(DEFAULT_PRY_PARAMS, pry_sense=-1.0))[0]
    tilted = _labelled(other, "pry the spine up")[-1].T_base_tcp
    # Turned away from level instead: the tilt doubles.
    assert math.degrees(math.acos(-tilted[2, 2])) == pytest.approx(
        2.0 * math.degrees(g.angle_rad))


def test_pull_through_the_target_near_edge_then_centred_above_its_top(scene: Scene) -> None:
    book, target = scene.get("book2"), scene.get("Book1")
    first = _sketches(scene)[0]
    (near,) = _labelled(first, "near long edge")
    (far,) = _labelled(first, "across the target")
    target_mids = [long_edge_midpoint(target, n) for n in long_edge_normals(target)]
    near_mid = min(target_mids, key=lambda m: float(np.linalg.norm(m - book.pose.xy)))
    far_mid = max(target_mids, key=lambda m: float(np.linalg.norm(m - book.pose.xy)))
    np.testing.assert_allclose(near.T_base_tcp[:2, 3], near_mid, atol=1e-9)
    assert near.T_base_tcp[2, 3] == pytest.approx(target.top_z_m + 0.01)
    assert far.T_base_tcp[2, 3] == pytest.approx(target.top_z_m + 0.02)
    # The held edge ends on the far side, half the book's width from the target's centre
    # (less the TCP's inset from the edge after the pry rotation, (t/2)·sin α).
    out = far.T_base_tcp[:2, 3] - target.pose.xy
    far_dir = (far_mid - target.pose.xy) / np.linalg.norm(far_mid - target.pose.xy)
    g = pry_geometries(book, target)[0]
    pried = _labelled(first, "pry the spine up")[-1].T_base_tcp
    # The TCP keeps its inset from the held edge, turned onto the target's far edge.
    inset = float((g.edge_midpoint_xy_m - pried[:2, 3]) @ g.edge_normal_xy)
    assert float(out @ far_dir) == pytest.approx(0.5 * book.size.width_m - inset)
    assert abs(float(out @ np.array([-far_dir[1], far_dir[0]]))) < 1e-6
    # Pulling is level; the closing axis ends across the target's long edges.
    np.testing.assert_allclose(far.T_base_tcp[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
    assert abs(float(far.T_base_tcp[:2, 1] @ far_dir)) == pytest.approx(1.0)


def test_allowed_contacts_and_gripper_order(scene: Scene) -> None:
    first = _sketches(scene)[0]
    grips = [s.command for s in first.steps if isinstance(s, Grip)]
    assert grips == [DEFAULT_PRY_PARAMS.contact_grip, "close", "open"]
    (contact,) = _labelled(first, "contact")
    assert contact.allowed.allows("finger_1", "table")
    assert contact.allowed.allows("finger_3", "book2")
    assert not contact.allowed.allows("finger_1", "Book1")
    (far,) = _labelled(first, "across the target")
    assert far.allowed.allows("finger_2", "Book1") and far.allowed.allows("finger_2", "book2")
    assert not far.allowed.allows("finger_2", "table")
    for step in first.steps:
        if isinstance(step, MoveTo | MoveLinear):
            assert not step.allowed.allows("gripper_body", "table")
            assert not step.allowed.allows("finger_1", "holder")


def test_result_scene_has_the_book_centred_and_aligned_on_the_target(scene: Scene) -> None:
    target = scene.get("Book1")
    for sketch in _sketches(scene):
        assert sketch.carried == "book2"
        moved = sketch.result_scene.get("book2")
        assert (moved.pose.x_m, moved.pose.y_m) == (target.pose.x_m, target.pose.y_m)
        assert moved.pose.yaw_rad == target.pose.yaw_rad
        assert moved.support == "Book1" and moved.z_m == target.top_z_m
        assert is_neat(sketch.result_scene, moved)
        assert sketch.result_scene.get("Book1") == target


def test_the_pinched_book_is_carried_at_the_params_speed(scene: Scene) -> None:
    assert {s.carry_speed_fraction for s in _sketches(scene)} == {1.0}
    slow = dataclasses.replace(DEFAULT_PRY_PARAMS, carry_speed_fraction=0.5)
    assert {s.carry_speed_fraction for s in _sketches_with(scene, slow)} == {0.5}
    with pytest.raises(InputError, match=r"PryParams\.carry_speed_fraction"):
        PryParams(carry_speed_fraction=0.0)


def test_alternatives_nearest_edge_first_and_flipped_wrists(scene: Scene) -> None:
    sketches = _sketches(scene)
    assert len(sketches) == 4
    contacts = [_labelled(s, "contact")[0].T_base_tcp for s in sketches]
    np.testing.assert_allclose(contacts[0][:3, 3], contacts[1][:3, 3])
    np.testing.assert_allclose(contacts[0][:3, 1], -contacts[1][:3, 1], atol=1e-12)
    target = scene.get("Book1").pose.xy
    d = [float(np.linalg.norm(T[:2, 3] - target)) for T in contacts]
    assert d[0] < d[2] and d[2] == pytest.approx(d[3])


@pytest.mark.parametrize("name", ["C221", "C222", "C223", "C341", "C342", "C343"])
def test_builtin_pry_has_an_ik_feasible_sketch(name: str) -> None:
    scene = builtin_scene(name)
    planned = plan_scene(scene)
    steps = [s for s in planned.result.plan if s.action == "pry-and-stack"]
    assert steps, f"{name}: no pry-and-stack in the plan"
    sketches = list(pry_and_stack(steps[0], scene, planned.grounding))
    assert any(ik_feasible(s) for s in sketches)


@pytest.mark.slow
def test_first_sketch_refines_into_a_trajectory(scene: Scene) -> None:
    """Integration: the refiner (IK, FCL with the declared contacts, OMPL, TOPP-RA) accepts it."""
    from desk_tamp.collision.world import CollisionWorld
    from desk_tamp.refine.plan import HOME_Q_RAD, ROBOT_MARGIN_M
    from desk_tamp.refine.sketch import refine_sketch
    from desk_tamp.robot import JointLimits

    sketch = _sketches(scene)[0]
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    outcome = refine_sketch(sketch, world=world, q_start_rad=HOME_Q_RAD,
                            limits=JointLimits.ur5e_default(), speed_fraction=1.0, seed=0)
    assert outcome.ok, outcome.reason
