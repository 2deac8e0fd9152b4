"""Push-grasp sketches: Algorithm 1 against table and book edges, steps, contacts, IK."""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from desk_tamp.errors import DeskTampError, SceneError
from desk_tamp.geometry import centroid, foot_on_segment, point_segment_distance
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, Rejection, Sketch
from desk_tamp.primitives.push_grasp import (
    MAX_SKETCHES,
    RELEASE_LEAN_RAD,
    WITHDRAW_M,
    PushGraspError,
    holder_lean_rad,
    holder_yaw_rad,
    push_grasp_book_edge,
    push_grasp_table_edge,
    ruler_holder_steps,
)
from desk_tamp.primitives.push_grasp_poses import (
    GRASP_EDGE_OFFSET_M,
    NoPoses,
    NoPosesCause,
    PushGraspParams,
    PushGraspPoses,
    is_parallel_enough,
    push_direction_deg,
    push_grasp_poses,
)
from desk_tamp.primitives.registry import primitive_for
from desk_tamp.primitives.triangle_hang import DEEP_HANG_M, pinch_shifts_m
from desk_tamp.robot import IkStatus, ik_closest_tcp
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene, builtin_scene_dict
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import HOLDER, TABLE, Scene
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.symbolic.push_paths import push_paths
from desk_tamp.symbolic.solve import plan_scene

from .builders import Q_HOME_RAD

RULERS = {
    "ruler15": ("ruler", {"length_m": 0.15, "width_m": 0.025, "height_m": 0.002}, {}),
    "ruler30": ("ruler", {"length_m": 0.30, "width_m": 0.035, "height_m": 0.002}, {}),
    "tri30": ("triangle_ruler", {"length_m": 0.18, "height_m": 0.002}, {"angle_deg": 30}),
    "tri45": ("triangle_ruler", {"length_m": 0.15, "height_m": 0.002}, {"angle_deg": 45}),
}
BOOKS = {"a5": (0.21, 0.148, 0.0065), "b5": (0.24, 0.170, 0.009), "l": (0.26, 0.185, 0.012)}
# Step layout of a sketch with the vertical lift (holder placement follows).
OPEN, ABOVE_PUSH, PUSH_START, PUSH_END, RETREAT, ABOVE_GRASP, GRASP, CLOSE, LIFT = range(9)


def desk(*objects: dict[str, Any]) -> Scene:
    """A validated scene on the built-in desk with these objects."""
    data = builtin_scene_dict("demo")
    data["name"] = "push-grasp test"
    data["objects"] = list(objects)
    return scene_from_dict(data)


def ruler_dict(key: str, x: float, y: float, yaw: float, on: str = TABLE) -> dict[str, Any]:
    """A ruler of catalogue type ``key``."""
    kind, size, extra = RULERS[key]
    return {"id": "ruler1", "kind": kind, "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw},
            "size": dict(size), "on": on, **extra}


def book_dict(key: str, x: float, y: float, yaw: float) -> dict[str, Any]:
    """A book of size ``key``."""
    length, width, height = BOOKS[key]
    return {"id": "book1", "kind": "book", "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw},
            "size": {"length_m": length, "width_m": width, "height_m": height}}


def check_sketch(sketch: Sketch, scene: Scene, *, surface_id: str, surface_m: np.ndarray,
                 edge_index: int) -> None:
    """Steps, poses, contacts and result of a vertical-lift push-grasp sketch on one edge."""
    ruler = scene.get("ruler1")
    steps = sketch.steps
    # Triangles push with the straight fingers' rear pair, rulers with the splayed tip.
    first = "relax" if len(ruler.footprint) == 3 else "open"
    assert isinstance(steps[OPEN], Grip) and steps[OPEN].command == first
    assert isinstance(steps[ABOVE_PUSH], MoveTo) and isinstance(steps[ABOVE_GRASP], MoveTo)
    for i in (PUSH_START, PUSH_END, RETREAT, GRASP, LIFT):
        assert isinstance(steps[i], MoveLinear), i
    assert isinstance(steps[CLOSE], Grip) and steps[CLOSE].command == "close"
    # The poses are Algorithm 1's for this edge, one of the two wrists; a triangle's may be
    # pinched near a corner instead (triangle_hang), the grasp moved along the edge.
    a, b = surface_m[edge_index], surface_m[(edge_index + 1) % len(surface_m)]
    normal = np.array([b[1] - a[1], a[0] - b[0]]) / float(np.hypot(*(b - a)))
    pinches = [(0.0, None)]
    if "pinched" in sketch.variant:
        pinches = pinch_shifts_m(ruler.footprint, edge_start_xy_m=a, edge_end_xy_m=b,
                                 normal_xy=normal)
    expected = [push_grasp_poses(footprint_xy_m=ruler.footprint, obj_yaw_rad=ruler.pose.yaw_rad,
                                 obj_z_m=ruler.z_m, surface_m=surface_m, edge_index=edge_index,
                                 floor_z_m=-math.inf if surface_id == TABLE else 0.0, flip=f,
                                 grasp_shift_m=shift, pinch_at_m=pair)
                for f in (False, True) for shift, pair in pinches]
    p = next(e for e in expected if isinstance(e, PushGraspPoses)
             and np.allclose(e.push_start, steps[PUSH_START].T_base_tcp)
             and np.allclose(e.grasp, steps[GRASP].T_base_tcp))
    assert np.allclose(steps[PUSH_END].T_base_tcp, p.push_end)
    assert np.allclose(steps[GRASP].T_base_tcp, p.grasp)
    # The grasp point is GRASP_EDGE_OFFSET_M from the edge (inward); rolls 7.5° (push)
    # and 10° (grasp); lift 0.25 m.
    assert point_segment_distance(steps[GRASP].T_base_tcp[:2, 3], a, b) == pytest.approx(
        abs(GRASP_EDGE_OFFSET_M), abs=1e-9)
    params = PushGraspParams()
    assert math.acos(-steps[PUSH_START].T_base_tcp[2, 2]) == pytest.approx(params.push_roll_rad)
    assert math.acos(-steps[GRASP].T_base_tcp[2, 2]) == pytest.approx(params.grasp_roll_rad)
    lift = steps[LIFT].T_base_tcp[:3, 3] - steps[GRASP].T_base_tcp[:3, 3]
    assert np.allclose(lift, [0.0, 0.0, PushGraspParams().lift_m])
    for T in (steps[ABOVE_PUSH].T_base_tcp, steps[ABOVE_GRASP].T_base_tcp):
        assert T[2, 3] > ruler.top_z_m + 0.05
    # Contacts: the fingers only, on the ruler and S (and below a book edge the floor).
    for i in (PUSH_START, PUSH_END, GRASP):
        allowed = steps[i].allowed
        assert allowed.allows("finger_1", ruler.id) and allowed.allows("finger_4", surface_id)
        assert not allowed.allows("gripper_body", ruler.id)
        assert not allowed.allows("finger_1", HOLDER)
    assert steps[GRASP].allowed.allows("finger_2", TABLE)
    assert not steps[ABOVE_PUSH].allowed and not steps[ABOVE_GRASP].allowed
    # Carried from the close to the holder's open; the result has it in the holder.
    grips = [s.command for s in steps if isinstance(s, Grip)]
    assert grips == [first, "close", "open"]
    assert sketch.carried == ruler.id
    placed = sketch.result_scene.get(ruler.id)
    assert placed.support == HOLDER
    assert (placed.pose.x_m, placed.pose.y_m) == (scene.holder.x_m, scene.holder.y_m)
    others = [o for o in sketch.result_scene.objects if o.id != ruler.id]
    assert others == [o for o in scene.objects if o.id != ruler.id]


def hang_depth_mm(sketch: Sketch) -> float:
    """How deep (mm) a hanging triangle's sketch releases it in the cup; 0 if not hanging."""
    found = re.search(r"hanging (\d+) mm into the cup", sketch.variant)
    return float(found.group(1)) if found else 0.0


def edge_of(sketch: Sketch, surface_m: np.ndarray) -> int:
    """The surface edge the sketch's grasp point lies on: the edge its variant names
    ("edge k of ..."), checked to be, within 5 mm, the edge nearest the grasp point or
    the edge it lies ``GRASP_EDGE_OFFSET_M`` from; else the nearest edge.

    A grasp point by a corner is as near two edges; the variant says which was pushed to
    (a triangle pinched near its corner may lie by the surface's corner).
    """
    xy = sketch.steps[GRASP].T_base_tcp[:2, 3]
    n = len(surface_m)
    dist = [point_segment_distance(xy, surface_m[k], surface_m[(k + 1) % n]) for k in range(n)]
    named = re.match(r"edge (\d+) of ", sketch.variant)
    if named is not None:
        k = int(named.group(1))
        on_it = abs(dist[k] - abs(GRASP_EDGE_OFFSET_M)) < 1e-6
        assert on_it or dist[k] <= min(dist) + 5e-3, (
            f"{sketch.variant}: the grasp point is {dist[k]:.4f} m off edge {k}, "
            f"{min(dist):.4f} m off edge {int(np.argmin(dist))}")
        return k
    return int(np.argmin(dist))


@given(st.floats(0.37, 0.63), st.floats(-0.29, 0.15), st.floats(-math.pi, math.pi),
       st.sampled_from(sorted(RULERS)))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_table_edge_grasps_on_the_nearest_usable_edge(x, y, yaw, key):
    try:
        scene = desk(ruler_dict(key, x, y, yaw))
    except SceneError:
        assume(False)
    grounding = ground(scene)
    assume("ruler1" in grounding.push_paths and not grounding.push_paths["ruler1"].lengthwise)
    step = PlanStep("push-grasp-table-edge", ("ruler1", TABLE, TABLE))
    sketches = list(push_grasp_table_edge(step, scene, grounding))
    assert 1 <= len(sketches) <= MAX_SKETCHES
    assert len({s.variant for s in sketches}) == len(sketches)
    outline = scene.table.outline_m
    first = edge_of(sketches[0], outline)
    assert first == grounding.push_paths["ruler1"].edge_index
    # Nearest among the edges within 45° of the ruler that are in reach and clear of the
    # holder (the grasp point: the foot from the ruler's position).
    ruler = scene.get("ruler1")
    usable = []
    for k, edge_yaw in enumerate(scene.table.edge_yaws_rad):
        a, b = outline[k], outline[(k + 1) % len(outline)]
        foot = foot_on_segment(ruler.pose.xy, a, b)
        if is_parallel_enough(ruler.pose.yaw_rad, edge_yaw) and math.hypot(*foot) <= 0.85:
            usable.append((point_segment_distance(ruler.pose.xy, a, b), k))
    nearest = sorted(usable)
    assert first in [k for _, k in nearest]
    blocked_by_holder = [k for _, k in nearest[: nearest.index(
        next(item for item in nearest if item[1] == first))]]
    for k in blocked_by_holder:  # a nearer usable edge is only skipped behind the holder
        assert k == 2
    for sketch in sketches:
        k = edge_of(sketch, outline)
        if "vertical lift" in sketch.variant:
            check_sketch(sketch, scene, surface_id=TABLE, surface_m=outline, edge_index=k)


@st.composite
def ruler_on_book_scene(draw):
    """A validated scene: a book anywhere mid-desk with a ruler lying on it."""
    bkey = draw(st.sampled_from(sorted(BOOKS)))
    length, width, _ = BOOKS[bkey]
    bx, by = draw(st.floats(0.42, 0.58)), draw(st.floats(-0.17, 0.08))
    byaw = draw(st.floats(-math.pi, math.pi))
    u, v = draw(st.floats(-0.4, 0.4)), draw(st.floats(-0.4, 0.4))
    c, s = math.cos(byaw), math.sin(byaw)
    x, y = bx + c * u * length - s * v * width, by + s * u * length + c * v * width
    key = draw(st.sampled_from(sorted(RULERS)))
    try:
        return desk(book_dict(bkey, bx, by, byaw),
                    ruler_dict(key, x, y, draw(st.floats(-math.pi, math.pi)), on="book1"))
    except SceneError:
        assume(False)
        raise


@given(ruler_on_book_scene())
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_book_edge_grasps_on_the_nearest_edge_push_direction_allows(scene):
    book, ruler = scene.get("book1"), scene.get("ruler1")
    step = PlanStep("push-grasp-book-edge", ("ruler1", "book1"))
    sketches = list(push_grasp_book_edge(step, scene, ground(scene)))
    outline = book.footprint
    position = centroid(ruler.footprint)
    d = push_direction_deg(ruler.pose.yaw_rad, book.pose.yaw_rad)
    long_edges = {0, 2}  # the footprint runs along the book's length from corner 0 to 1
    allowed_edges = long_edges if d < 45.0 or d > 135.0 else {1, 3}
    # Candidates: those edges where the foot from the ruler's position lies on the edge.
    feet = []
    for k in allowed_edges:
        a, b = outline[k], outline[(k + 1) % 4]
        t = float((position - a) @ (b - a)) / float((b - a) @ (b - a))
        if 0.0 <= t <= 1.0:
            feet.append((point_segment_distance(position, a, b), k))
    assume(feet)
    assert 1 <= len(sketches) <= MAX_SKETCHES
    nearest = min(feet)[1]
    if edge_of(sketches[0], outline) != nearest:
        # A triangle: a hang deep in the cup on a farther edge goes before shallow ones.
        assert hang_depth_mm(sketches[0]) >= DEEP_HANG_M * 1000.0, sketches[0].variant
        assert all(hang_depth_mm(s) < DEEP_HANG_M * 1000.0 for s in sketches
                   if edge_of(s, outline) == nearest)
    assert {edge_of(s, outline) for s in sketches} <= {k for _, k in feet}
    for sketch in sketches:
        if "vertical lift" in sketch.variant:
            check_sketch(sketch, scene, surface_id=book.id, surface_m=outline,
                         edge_index=edge_of(sketch, outline))


def test_pulled_lift_rises_then_backs_over_the_surface():
    scene = desk(ruler_dict("ruler30", 0.62, 0.0, 1.5))  # nearest parallel edge: the far one
    grounding = ground(scene)
    step = PlanStep("push-grasp-table-edge", ("ruler1", TABLE, TABLE))
    pulled = next(s for s in push_grasp_table_edge(step, scene, grounding)
                  if "pulled" in s.variant)
    grasp, rise, back = (pulled.steps[i].T_base_tcp for i in (GRASP, LIFT, LIFT + 1))
    assert np.allclose(rise[:3, 3] - grasp[:3, 3], [0.0, 0.0, 0.03])
    assert back[2, 3] - grasp[2, 3] == pytest.approx(PushGraspParams().lift_m)
    assert back[0, 3] < grasp[0, 3] - 0.1  # back towards the robot, away from the edge x=0.8


def test_wrong_objects_raise():
    scene = desk(book_dict("l", 0.5, 0.0, 0.0), ruler_dict("ruler15", 0.5, 0.2, 0.0))
    grounding = ground(scene)
    with pytest.raises(PushGraspError):
        list(push_grasp_book_edge(PlanStep("push-grasp-book-edge", ("ruler1", "book1")),
                                  scene, grounding))
    with pytest.raises(DeskTampError):
        list(push_grasp_table_edge(PlanStep("push-grasp-table-edge", ("pen9", TABLE, TABLE)),
                                   scene, grounding))
    with pytest.raises(PushGraspError):
        list(push_grasp_table_edge(PlanStep("push-grasp-table-edge", ("book1", TABLE, TABLE)),
                                   scene, grounding))


def test_a_ruler_with_no_usable_edge_is_rejected_with_the_reason():
    # Books on both long sides block the pushes across it; the ends are lengthwise. With
    # no grounded push path left to fall back on, no edge qualifies.
    scene = desk(ruler_dict("ruler15", 0.5, 0.0, 0.0), book_dict("l", 0.5, 0.2, 0.0),
                 {**book_dict("l", 0.5, -0.2, 0.0), "id": "book2"})
    step = PlanStep("push-grasp-table-edge", ("ruler1", TABLE, TABLE))
    grounding = dataclasses.replace(ground(scene), push_paths={})
    (rejection,) = push_grasp_table_edge(step, scene, grounding)
    assert isinstance(rejection, Rejection) and rejection.action == step
    assert rejection.reason == ("no push-grasp poses for ruler1 on table: no table edge is "
                                "reachable, clear of objects and across it")


def test_a_rejection_names_why_each_tried_edge_has_no_poses():
    # The same boxed-in ruler, its grounded path replaced by an end-first one: Algorithm 1
    # pushes only sideways, and the rejection says so for that edge (its NoPoses reason).
    scene = desk(ruler_dict("ruler15", 0.5, 0.0, 0.0), book_dict("l", 0.5, 0.2, 0.0),
                 {**book_dict("l", 0.5, -0.2, 0.0), "id": "book2"})
    ruler = scene.get("ruler1")
    end_first = next(p for p in push_paths(scene, ruler) if p.lengthwise)
    step = PlanStep("push-grasp-table-edge", ("ruler1", TABLE, TABLE))
    grounding = dataclasses.replace(ground(scene), push_paths={"ruler1": end_first})
    (rejection,) = push_grasp_table_edge(step, scene, grounding)
    assert isinstance(rejection, Rejection)
    why = NoPoses(end_first.edge_index, NoPosesCause.OFF_AXIS).reason
    assert rejection.reason == f"no push-grasp poses for ruler1 on table: {why}"


def test_registry_maps_both_actions_here():
    assert primitive_for("push-grasp-table-edge") is push_grasp_table_edge
    assert primitive_for("push-grasp-book-edge") is push_grasp_book_edge


RULER_SCENES = [n for n in BUILTIN_NAMES
                if n[:3] in {"C31", "C33", "C41", "C42", "C43", "C51"} or n == "demo"]


def _all_poses_solve(sketch: Sketch) -> bool:
    return all(ik_closest_tcp(s.T_base_tcp, Q_HOME_RAD).status is IkStatus.SOLVED
               for s in sketch.steps if isinstance(s, MoveTo | MoveLinear))


@pytest.mark.parametrize("name", RULER_SCENES)
def test_builtin_push_grasps_have_a_sketch_the_arm_reaches(name):
    scene = builtin_scene(name)
    planned = plan_scene(scene)
    assert planned.result.solved
    tried = 0
    for step in planned.result.plan:
        if not step.action.startswith("push-grasp"):
            continue
        ruler = next(o for o in scene.objects if o.id.lower() == step.args[0])
        if step.action == "push-grasp-table-edge" and ruler.support != TABLE:
            continue  # slid off its paper first: the original scene is not its start
        primitive = primitive_for(step.action)
        sketches = list(primitive(step, scene, planned.grounding))
        assert any(_all_poses_solve(s) for s in sketches), (step, [s.variant for s in sketches])
        tried += 1
    if name not in {"C311", "C411"}:
        assert tried >= 1


@pytest.mark.slow
@pytest.mark.parametrize(("name", "action"), [("C331", "push-grasp-book-edge"),
                                              ("C413", "push-grasp-table-edge")])
def test_first_sketch_refines_into_a_trajectory(name, action):
    """Integration: the refiner (IK, FCL with the declared contacts, OMPL, TOPP-RA) accepts it.

    In both scenes the push-grasp is the plan's first action on that ruler and nothing
    else lies in its way, so the original scene is its start.
    """
    from desk_tamp.collision.world import CollisionWorld
    from desk_tamp.refine.plan import HOME_Q_RAD, ROBOT_MARGIN_M
    from desk_tamp.refine.sketch import refine_sketch
    from desk_tamp.robot import JointLimits

    scene = builtin_scene(name)
    planned = plan_scene(scene)
    step = next(s for s in planned.result.plan if s.action == action)
    sketch = next(primitive_for(action)(step, scene, planned.grounding))
    world = CollisionWorld.from_scene(scene, robot_margin_m=ROBOT_MARGIN_M)
    outcome = refine_sketch(sketch, world=world, q_start_rad=HOME_Q_RAD,
                            limits=JointLimits.ur5e_default(), speed_fraction=1.0, seed=0)
    assert outcome.ok, outcome.reason


@pytest.mark.parametrize("key", ["ruler15", "ruler30"])
def test_ruler_is_released_nearly_upright_its_centre_over_the_cup(key):
    scene = desk(ruler_dict(key, 0.5, 0.0, 0.0))
    ruler = scene.get("ruler1")
    h = scene.holder
    yaw = holder_yaw_rad(scene, 0.0)
    rest_lean = holder_lean_rad(scene, ruler)
    assert math.radians(25.0) < rest_lean < math.radians(41.0)  # foot-wall to far rim
    lean = min(rest_lean, RELEASE_LEAN_RAD)
    assert lean == RELEASE_LEAN_RAD == pytest.approx(math.radians(10.0))
    above, down, release, back, *lift = ruler_holder_steps(scene, ruler, yaw_rad=yaw)
    assert isinstance(above, MoveTo) and isinstance(down, MoveLinear)
    assert isinstance(release, Grip) and release.command == "open"
    T = down.T_base_tcp
    # Fingers (TCP z) horizontal; the ruler's long side (TCP x) leans by the lean towards
    # the closing direction; the slide down runs along the ruler.
    assert abs(float(T[2, 2])) < 1e-9
    assert float(T[2, 0]) == pytest.approx(math.cos(lean))
    assert float(T[:2, 0] @ [math.cos(yaw), math.sin(yaw)]) == pytest.approx(math.sin(lean))
    slide = above.T_base_tcp[:3, 3] - T[:3, 3]
    assert np.allclose(np.cross(slide, T[:3, 0]), 0.0, atol=1e-12)
    # The lower end (held a few mm off the TCP) is inside the cup, above its floor, and the
    # lowest finger is above the rim; the hand backs off horizontally along the fingers.
    lower = T[:3, 3] - 0.5 * ruler.size.length_m * T[:3, 0]
    assert math.hypot(lower[0] - h.x_m, lower[1] - h.y_m) < h.radius_m - 0.003
    assert 0.0 < lower[2] < h.height_m
    centre = lower + 0.5 * ruler.size.length_m * T[:3, 0]
    assert math.hypot(centre[0] - h.x_m, centre[1] - h.y_m) < h.radius_m - 0.003 - 0.01
    assert T[2, 3] - 0.015 * (math.cos(lean) + math.sin(lean)) - 0.008 >= h.height_m + 0.012 - 1e-9
    assert np.allclose(back.T_base_tcp[:3, 3] - T[:3, 3],
                       -WITHDRAW_M * T[:3, 2], atol=1e-12)
    # Then straight up until the fingers clear the ruler's conservative top (underside +
    # length), which the collision model's holder rises to.
    if lift:
        (up,) = lift
        np.testing.assert_allclose(up.T_base_tcp[:2, 3], back.T_base_tcp[:2, 3], atol=1e-12)
        np.testing.assert_allclose(up.T_base_tcp[:3, :3], back.T_base_tcp[:3, :3], atol=1e-12)
        low_finger = up.T_base_tcp[2, 3] - 0.015 * (math.cos(lean) + math.sin(lean)) - 0.008
        assert low_finger >= scene.table.top_z_m + 0.003 + ruler.size.length_m - 1e-9
