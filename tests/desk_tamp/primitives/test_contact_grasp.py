"""The contact-grasp primitive: geometry of its sketches, declared contacts, result scene."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, PrimitiveError, Sketch
from desk_tamp.primitives.contact_grasp import DEFAULT_CONTACT_GRASP_PARAMS as DEFAULTS
from desk_tamp.primitives.contact_grasp import contact_grasp
from desk_tamp.robot import IkStatus, ik_closest_tcp
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene
from desk_tamp.scene.model import HOLDER, TABLE, Category, Scene, SceneObject
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.planner import PlanStep

from .builders import Q_HOME_RAD

TOL_M = 1e-9


def _step(obj: SceneObject) -> PlanStep:
    return PlanStep("contact-grasp", (obj.id.lower(), obj.support.lower(), "many", "many"))


def _sketches(scene: Scene, object_id: str) -> list[Sketch]:
    obj = scene.get(object_id)
    return list(contact_grasp(_step(obj), scene, ground(scene)))


def _moves(sketch: Sketch) -> list[MoveTo | MoveLinear]:
    return [s for s in sketch.steps if isinstance(s, MoveTo | MoveLinear)]


def _grasp_part(sketch: Sketch) -> tuple[Grip, MoveTo, MoveLinear, Grip, MoveLinear]:
    opening, above, descend, close, lift = sketch.steps[:5]
    assert isinstance(opening, Grip) and opening.command == "open"
    assert isinstance(above, MoveTo)
    assert isinstance(descend, MoveLinear)
    assert isinstance(close, Grip) and close.command == "close"
    assert isinstance(lift, MoveLinear)
    return opening, above, descend, close, lift


def _support_top(scene: Scene, obj: SceneObject) -> float:
    return scene.table.top_z_m if obj.support == TABLE else scene.get(obj.support).top_z_m


@pytest.mark.parametrize(("name", "object_id"), [
    ("C211", "pen1"),        # on the table
    ("C212", "pen1"),        # on a sheet of paper
    ("C222", "pen1"),        # on a book
    ("C321", "eraser1"),
    ("C342", "lead_case1"),  # on a book
])
def test_descends_to_the_support_top_closing_across_the_width(name: str, object_id: str) -> None:
    scene = builtin_scene(name)
    obj = scene.get(object_id)
    long_axis = np.array([math.cos(obj.pose.yaw_rad), math.sin(obj.pose.yaw_rad), 0.0])
    for sketch in _sketches(scene, object_id):
        _, above, descend, _, _ = _grasp_part(sketch)
        for T in (above.T_base_tcp, descend.T_base_tcp):
            np.testing.assert_allclose(T[:2, 3], obj.pose.xy, atol=TOL_M)
            np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=TOL_M)  # pointing down
            assert abs(float(T[:3, 1] @ long_axis)) < TOL_M  # closing across the width
        assert above.T_base_tcp[2, 3] == pytest.approx(obj.top_z_m + DEFAULTS.approach_height_m)
        # 1.5 × height below the top is below the support: clamped at the support's top.
        assert descend.T_base_tcp[2, 3] == pytest.approx(_support_top(scene, obj), abs=TOL_M)
        assert descend.T_base_tcp[2, 3] <= obj.z_m + 0.5 * obj.size.height_m


@pytest.mark.parametrize(("name", "object_id", "lift_m"), [
    ("C211", "pen2", DEFAULTS.pen_lift_height_m),
    ("C321", "eraser1", DEFAULTS.lift_height_m),
    ("C322", "lead_case1", DEFAULTS.lift_height_m),
])
def test_lifts_by_the_papers_height(name: str, object_id: str, lift_m: float) -> None:
    assert (DEFAULTS.pen_lift_height_m, DEFAULTS.lift_height_m) == (0.20, 0.15)
    scene = builtin_scene(name)
    for sketch in _sketches(scene, object_id):
        _, _, descend, _, lift = _grasp_part(sketch)
        rise = lift.T_base_tcp[:3, 3] - descend.T_base_tcp[:3, 3]
        np.testing.assert_allclose(rise, [0.0, 0.0, lift_m], atol=TOL_M)
        np.testing.assert_allclose(lift.T_base_tcp[:3, :3], descend.T_base_tcp[:3, :3])


@pytest.mark.parametrize(("name", "object_id", "surfaces"), [
    ("C211", "pen1", {TABLE}),
    ("C212", "pen1", {"paper1", TABLE}),  # pressing on a 0.1 mm sheet presses on the table
    ("C222", "pen1", {"book1"}),
])
def test_declares_fingertip_support_and_object_contacts_only(
        name: str, object_id: str, surfaces: set[str]) -> None:
    scene = builtin_scene(name)
    for sketch in _sketches(scene, object_id):
        _, above, descend, _, lift = _grasp_part(sketch)
        assert not above.allowed
        assert descend.allowed.pairs == {("finger_*", s) for s in surfaces | {object_id}}
        assert lift.allowed.pairs == {("finger_*", object_id)}
        # The rest is the shared holder placement: it may touch the holder and nothing else.
        for move in _moves(sketch)[3:]:
            assert {env for _, env in move.allowed.pairs} <= {HOLDER}


def test_ends_in_the_holder_carrying_the_object() -> None:
    scene = builtin_scene("C322")
    for sketch in _sketches(scene, "lead_case1"):
        assert sketch.carried == "lead_case1"
        moved = sketch.result_scene.get("lead_case1")
        assert moved.support == HOLDER
        # Recorded at its slot: where the upright object goes down, inside the cup.
        slot = _moves(sketch)[4].T_base_tcp[:2, 3]
        np.testing.assert_allclose(moved.pose.xy, slot, atol=TOL_M)
        assert math.dist(moved.pose.xy, (scene.holder.x_m, scene.holder.y_m)) < 0.03
        for other in scene.objects:
            if other.id != "lead_case1":
                assert sketch.result_scene.get(other.id) == other
        commands = [s.command for s in sketch.steps if isinstance(s, Grip)]
        assert commands == ["open", "close", "open"]  # released in the holder


def test_alternatives_are_two_wrists_times_six_holder_directions() -> None:
    scene = builtin_scene("C211")
    sketches = _sketches(scene, "pen1")
    assert 2 <= len(sketches) <= 12
    grasp_yaws = set()
    holder_poses = set()
    for sketch in sketches:
        _, _, descend, _, _ = _grasp_part(sketch)
        closing = descend.T_base_tcp[:2, 1]
        grasp_yaws.add(round(math.degrees(math.atan2(closing[1], closing[0]))))
        over_holder = _moves(sketch)[3]
        holder_poses.add(tuple(np.round(over_holder.T_base_tcp[:3, :3], 6).ravel()))
    assert len(grasp_yaws) == 2
    a, b = sorted(grasp_yaws)
    assert b - a == 180  # the same grasp with the wrist turned half a turn
    assert len(holder_poses) == 6  # four on the usual side, two from the holder's other side
    assert len({s.variant for s in sketches}) == len(sketches)


def test_an_ik_feasible_sketch_exists_for_every_small_object_of_the_builtin_scenes() -> None:
    checked = 0
    for name in BUILTIN_NAMES:
        scene = builtin_scene(name)
        for obj in scene.of_category(Category.SMALL):
            if obj.support == HOLDER:
                continue
            feasible = any(
                all(ik_closest_tcp(m.T_base_tcp, Q_HOME_RAD).status is IkStatus.SOLVED
                    for m in _moves(sketch))
                for sketch in _sketches(scene, obj.id))
            assert feasible, f"{name}: no IK-feasible contact grasp of {obj.id}"
            checked += 1
    assert checked >= len(BUILTIN_NAMES)


def test_scene_ids_are_found_from_lower_cased_pddl_names() -> None:
    scene = builtin_scene("C211")
    renamed = tuple(dataclasses.replace(o, id="Pen1") if o.id == "pen1" else o
                    for o in scene.objects)
    scene = dataclasses.replace(scene, objects=renamed)
    step = PlanStep("contact-grasp", ("pen1", "table", "many", "many"))
    sketch = next(contact_grasp(step, scene, ground(scene)))
    assert sketch.carried == "Pen1"
    assert sketch.result_scene.get("Pen1").support == HOLDER


def test_rejects_objects_that_are_not_small_or_not_there() -> None:
    scene = builtin_scene("C311")
    with pytest.raises(InputError):
        next(contact_grasp(PlanStep("contact-grasp", ("ruler1", "paper1")), scene,
                           ground(scene)))
    with pytest.raises(PrimitiveError, match="no object 'pen9'"):
        next(contact_grasp(PlanStep("contact-grasp", ("pen9", "table")), scene, ground(scene)))
