"""A triangle pinched near a corner: one pair over it, the predicted pendulum hang, the
release over the cup, and the push-grasp offering it first (geometry only, no physics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from desk_tamp.geometry import as_ccw
from desk_tamp.primitives.base import top_down
from desk_tamp.primitives.holder_place import CUP_WALL_M, rim_z_m
from desk_tamp.primitives.push_grasp import push_grasp_book_edge, push_grasp_table_edge
from desk_tamp.primitives.push_grasp_poses import (
    PushGraspPoses,
    lowest_fingertip_z_m,
    push_grasp_poses,
    pushed_footprint_m,
)
from desk_tamp.primitives.triangle_hang import (
    HAND_RIM_GAP_M,
    MIN_DEPTH_M,
    PINCH_CORNER_GAP_M,
    RIM_SECTION_GAP_M,
    Hang,
    NoHang,
    NoHangCause,
    fold_twist_rad,
    hang_holder_steps,
    hang_release_tcp,
    pinch_shifts_m,
    predict_hang,
)
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import TABLE
from desk_tamp.sim.experiments.primitives_bench import RULERS, ruler_scene
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.planner import PlanStep


def _triangle_scene(name: str):
    return scene_from_dict(ruler_scene(dict(RULERS)[name], "table"))


def _corner_pinches(scene):
    """(poses, hang) of every corner pinch the geometry allows on the grounding's edge."""
    ruler = scene.get("ruler1")
    edge = ground(scene).push_paths["ruler1"].edge_index
    outline = as_ccw(scene.table.outline_m)
    a, b = outline[edge], outline[(edge + 1) % len(outline)]
    normal = np.array([b[1] - a[1], a[0] - b[0]]) / float(np.hypot(*(b - a)))
    found = []
    for shift, pair in pinch_shifts_m(ruler.footprint, edge_start_xy_m=a, edge_end_xy_m=b,
                                      normal_xy=normal):
        p = push_grasp_poses(footprint_xy_m=ruler.footprint, obj_yaw_rad=ruler.pose.yaw_rad,
                             obj_z_m=ruler.z_m, surface_m=scene.table.outline_m,
                             edge_index=edge, grasp_shift_m=shift, pinch_at_m=pair)
        assert abs(abs(shift - pair) - 0.5 * SOFT_GRIPPER.finger_pair_pitch_m) < 1e-12
        if not isinstance(p, PushGraspPoses):
            continue
        pushed = pushed_footprint_m(ruler.footprint, shift_m=p.ruler_shift_m,
                                    normal_xy=p.push_dir_xy, edge_xy_m=p.p_g_xy_m)
        hang = predict_hang(footprint_xy_m=pushed, top_z_m=ruler.z_m + 0.001, T_grasp=p.grasp,
                            edge_xy_m=p.p_g_xy_m, normal_xy=p.push_dir_xy)
        found.append((p, pushed, hang))
    return found


@pytest.mark.parametrize("name", ["triangle 30°", "triangle 45°"])
def test_a_corner_pinch_puts_one_pair_near_a_corner_and_the_other_beyond_it(name):
    scene = _triangle_scene(name)
    pinches = [f for f in _corner_pinches(scene) if isinstance(f[2], Hang)]
    assert pinches
    for p, pushed, _ in pinches:
        x = p.grasp[:2, 0] / np.hypot(*p.grasp[:2, 0])
        along = (pushed - p.grasp[:2, 3]) @ x
        pairs = sorted(sx * 0.5 * SOFT_GRIPPER.finger_pair_pitch_m for sx in (-1, 1))
        inside = [q for q in pairs if along.min() < q < along.max()]
        assert len(inside) == 1  # the other pair is beyond the corner
        gap = min(abs(inside[0] - along.min()), abs(along.max() - inside[0]))
        assert gap == pytest.approx(PINCH_CORNER_GAP_M, abs=0.01)


@pytest.mark.parametrize("name", ["triangle 30°", "triangle 45°"])
def test_the_predicted_hang_is_the_rigid_plate_with_its_centroid_below_the_pinch(name):
    scene = _triangle_scene(name)
    for p, pushed, hang in _corner_pinches(scene):
        if isinstance(hang, NoHang):
            continue
        R = p.lift[:3, :3]
        world = hang.corners_tcp_m @ R.T + p.lift[:3, 3]
        # In the pads' plane (the TCP's x-z plane, tilted by the grasp roll) the centroid
        # is at the bottom of its circle about the pinch: along gravity's projection.
        d = hang.corners_tcp_m.mean(axis=0) - hang.pinch_tcp_m
        down = R.T @ np.array([0.0, 0.0, -1.0])
        assert abs(d[0] * down[2] - d[2] * down[0]) < 1e-9
        assert d[0] * down[0] + d[2] * down[2] > 0.0 and abs(d[1]) < 1e-12
        side = lambda v: [np.linalg.norm(v[i] - v[(i + 1) % 3]) for i in range(3)]  # noqa: E731
        assert np.allclose(side(world), side(np.column_stack([pushed, np.zeros(3)])))


@pytest.mark.parametrize("name", ["triangle 30°", "triangle 45°"])
def test_the_release_centres_the_part_below_the_rim_in_the_cup_fingers_above_it(name):
    scene = _triangle_scene(name)
    h = scene.holder
    rim = rim_z_m(scene)
    released = 0
    for p, _, hang in _corner_pinches(scene):
        if isinstance(hang, NoHang):
            continue
        found = hang_release_tcp(scene, hang, R_base_tcp=p.lift[:3, :3])
        if isinstance(found, NoHang):
            continue
        T, depth = found
        released += 1
        corners = hang.corners_tcp_m @ T[:3, :3].T + T[:3, 3]
        assert corners[:, 2].min() == pytest.approx(rim - depth)
        assert depth >= MIN_DEPTH_M
        limit = h.radius_m - CUP_WALL_M - RIM_SECTION_GAP_M + 1e-9
        for c in corners:
            if c[2] < rim:
                assert math.hypot(c[0] - h.x_m, c[1] - h.y_m) <= limit
        assert lowest_fingertip_z_m(T) >= rim + HAND_RIM_GAP_M - 1e-9
    assert released


def test_the_study_triangle_is_first_offered_hanging_from_a_corner_pinch():
    scene = _triangle_scene("triangle 30°")
    step = PlanStep("push-grasp-table-edge", ("ruler1", TABLE, TABLE))
    sketches = list(push_grasp_table_edge(step, scene, ground(scene)))
    assert "hanging" in sketches[0].variant
    labels = [s.label for s in sketches[0].steps]
    assert "lower the hanging triangle into the cup" in labels
    # No pitch: over the holder the hand keeps the lift's down-pointing TCP z.
    lower = next(s for s in sketches[0].steps if s.label.startswith("lower the hanging"))
    assert lower.T_base_tcp[2, 2] < -0.95


@pytest.mark.parametrize(("inward_m", "cause"), [(0.10, NoHangCause.NO_PAIR_PINCHES),
                                                 (0.0, NoHangCause.BOTH_PAIRS_OVER)])
def test_a_pinch_that_gives_no_hang_says_why(inward_m, cause):
    # Pairs 15 mm either side of the TCP along base y, the edge the line x = 0 (overhang
    # along +x). A wide corner 30 mm beyond the edge lies under both pairs; moved 0.1 m
    # back it lies under neither.
    footprint = np.array([[-0.10, -0.20], [0.03, 0.0], [-0.10, 0.20]]) - [inward_m, 0.0]
    hang = predict_hang(footprint_xy_m=footprint, top_z_m=0.001,
                        T_grasp=top_down(x_m=0.0, y_m=0.0, z_m=0.0, yaw_rad=0.0),
                        edge_xy_m=[0.0, 0.0], normal_xy=[1.0, 0.0])
    assert hang == NoHang(cause)
    assert "pair" in hang.reason


def test_a_hang_too_large_for_the_cup_says_so_and_offers_no_steps():
    scene = _triangle_scene("triangle 30°")
    # A plate hanging with a 0.4 m wide side at the bottom: no release fits the cup.
    hang = Hang(corners_tcp_m=np.array([[-0.2, 0.0, 0.5], [0.2, 0.0, 0.5], [0.0, 0.0, 0.1]]),
                pinch_tcp_m=np.zeros(3))
    R = top_down(x_m=0.0, y_m=0.0, z_m=0.0, yaw_rad=0.0)[:3, :3]
    assert hang_release_tcp(scene, hang, R_base_tcp=R) == NoHang(NoHangCause.DOES_NOT_FIT)
    steps = hang_holder_steps(scene, scene.get("ruler1"), hang, R_base_tcp=R)
    assert isinstance(steps, NoHang)
    assert f"{MIN_DEPTH_M * 1000:.0f} mm" in steps.reason


def test_the_fold_axis_is_the_side_through_the_two_corners_away_from_the_pinch():
    tri = np.array([[0.0, 0.0], [0.15, 0.0], [0.0, 0.15]])  # right angle at the origin
    along_x = np.array([1.0, 0.0])
    # Pinched at the 45° corner on x: the far side is the leg on the y axis, across x.
    assert fold_twist_rad(tri, pinch_xy_m=[0.14, 0.002], pad_line_xy=along_x) == \
        pytest.approx(0.5 * math.pi)
    # Pinched at the 45° corner on y: the far side is the leg on the x axis, along it.
    assert fold_twist_rad(tri, pinch_xy_m=[0.002, 0.14], pad_line_xy=along_x) == \
        pytest.approx(0.0)
    # Pinched at the right angle: the far side is the hypotenuse, at 45°.
    assert fold_twist_rad(tri, pinch_xy_m=[0.002, 0.002], pad_line_xy=along_x) == \
        pytest.approx(0.25 * math.pi)


def test_a_hang_that_turns_edge_on_to_the_pads_is_offered_after_those_that_fold_into_them():
    # The study's 45° triangle on a book: the far corner's pinch on the first edge
    # (+0.113 m) has its fold axis across the pads (it slipped out in the lift, 6 of 6;
    # it was offered first); the other edge's pinch folds into the pads and goes first.
    scene = scene_from_dict(ruler_scene(dict(RULERS)["triangle 45°"], "book"))
    step = PlanStep("push-grasp-book-edge", ("ruler1", "book1"))
    variants = [s.variant for s in push_grasp_book_edge(step, scene, ground(scene))]
    assert variants[0].startswith("edge 2 of book1") and "hanging" in variants[0]
    hanging = [v for v in variants if "hanging" in v]
    assert not any("+0.11" in v for v in hanging[:6]), hanging
