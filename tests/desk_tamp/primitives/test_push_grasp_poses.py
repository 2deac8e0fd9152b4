"""Algorithm 1's pure geometry: MinRect, rays, PushDirection and the push-grasp poses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from desk_tamp.geometry import (
    Pose2D,
    centroid,
    contains_point,
    point_segment_distance,
    rectangle,
    right_triangle,
    signed_area,
)
from desk_tamp.primitives.base import rotate_about_tcp_axis, top_down
from desk_tamp.primitives.push_grasp_poses import (
    CENTROID_BACKSET_M,
    FINGERTIP_LATERAL_M,
    FINGERTIP_RISE_M,
    GRASP_EDGE_OFFSET_M,
    OUTER_FINGER_GAP_M,
    PUSH_TIP_CLEARANCE_M,
    PUSH_TURN_RAD_PER_M,
    NoPoses,
    NoPosesCause,
    PushGraspParams,
    PushGraspPoses,
    book_edge_indices,
    is_parallel_enough,
    lead_under_fingers_m,
    lowest_fingertip_z_m,
    min_area_rect,
    outer_finger_reach_m,
    push_direction_deg,
    push_grasp_poses,
    pushed_footprint_m,
    ray_polygon_interval,
    splayed_fingertip_tcp_m,
)
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.symbolic.push_paths import PUSH_OVERHANG_M

RULERS = {  # (length, width, triangle?)
    "ruler15": (0.15, 0.025, False),
    "ruler30": (0.30, 0.035, False),
    "tri30": (0.18, 0.18 * math.tan(math.radians(30)), True),
    "tri45": (0.15, 0.15, True),
}
BOOKS = {"a5": (0.21, 0.148, 0.0065), "l": (0.26, 0.185, 0.012)}


def footprint(kind: str, pose: Pose2D) -> np.ndarray:
    """A ruler's footprint at ``pose``."""
    length, width, tri = RULERS[kind]
    return pose.to_world(right_triangle(length, width) if tri else rectangle(length, width))


def roll_rad(T: np.ndarray) -> float:
    """How far the TCP's z axis leans from straight down."""
    return math.acos(max(-1.0, min(1.0, -float(T[2, 2]))))


def lowered_side(T: np.ndarray, direction_xy: np.ndarray) -> int:
    """+1 when the TCP's side towards ``direction_xy`` is the lower one, else -1."""
    y = T[:3, 1]
    toward = 1.0 if float(y[:2] @ direction_xy) > 0 else -1.0
    return 1 if toward * float(y[2]) < 0 else -1


def test_min_area_rect_of_a_rectangle_is_itself():
    pose = Pose2D(0.4, -0.1, 2.5)
    rect = min_area_rect(pose.to_world(rectangle(0.2, 0.03)), prefer_yaw_rad=pose.yaw_rad)
    assert rect.length_m == pytest.approx(0.2) and rect.width_m == pytest.approx(0.03)
    assert np.allclose(rect.centre_xy_m, pose.xy)
    assert rect.long_yaw_rad == pytest.approx(2.5)


def test_min_area_rect_of_a_right_triangle_prefers_the_objects_frame():
    pose = Pose2D(0.5, 0.0, 0.7)
    tri = pose.to_world(right_triangle(0.18, 0.10))
    rect = min_area_rect(tri, prefer_yaw_rad=pose.yaw_rad)
    assert rect.length_m * rect.width_m == pytest.approx(0.18 * 0.10)
    assert rect.long_yaw_rad == pytest.approx(0.7)
    assert np.allclose(rect.centre_xy_m, pose.xy)


@given(st.floats(-math.pi, math.pi), st.sampled_from(sorted(RULERS)))
@settings(max_examples=30, deadline=None)
def test_min_area_rect_is_minimal(yaw, kind):
    pts = footprint(kind, Pose2D(0.0, 0.0, yaw))
    rect = min_area_rect(pts, prefer_yaw_rad=yaw)
    for a in np.linspace(0.0, math.pi, 181):
        u = np.array([math.cos(a), math.sin(a)])
        v = np.array([-u[1], u[0]])
        area = float(np.ptp(pts @ u) * np.ptp(pts @ v))
        assert rect.length_m * rect.width_m <= area + 1e-12
    assert rect.length_m >= rect.width_m


def test_ray_polygon_interval():
    square = rectangle(0.2, 0.2)
    assert ray_polygon_interval([-0.3, 0.0], [1.0, 0.0], square) == pytest.approx((0.2, 0.4))
    assert ray_polygon_interval([0.0, 0.0], [0.0, 1.0], square) == pytest.approx((0.0, 0.1))
    assert ray_polygon_interval([-0.3, 0.5], [1.0, 0.0], square) is None
    assert ray_polygon_interval([0.3, 0.0], [1.0, 0.0], square) is None


@given(st.floats(-10, 10), st.floats(-10, 10))
def test_push_direction_is_wrapped_to_half_turn(a, b):
    d = push_direction_deg(a, b)
    assert 0.0 <= d < 180.0
    assert is_parallel_enough(a, b) == (d < 45.0 or d > 135.0)
    assert push_direction_deg(a + math.pi, b) == pytest.approx(d, abs=1e-6) or abs(
        push_direction_deg(a + math.pi, b) - d) == pytest.approx(180.0, abs=1e-6)


def test_lowest_fingertip_of_a_straight_top_down_pose_is_the_tcp():
    T = top_down(x_m=0.4, y_m=0.0, z_m=0.05, yaw_rad=0.3)
    assert lowest_fingertip_z_m(T) == pytest.approx(0.05)
    assert lowest_fingertip_z_m(rotate_about_tcp_axis(T, "x", 0.2)) < 0.05


@st.composite
def ruler_on_book(draw):
    """(book outline, book yaw, book top, ruler kind, ruler pose) with the ruler's centre on it."""
    bl, bw, bh = BOOKS[draw(st.sampled_from(sorted(BOOKS)))]
    book = Pose2D(draw(st.floats(0.35, 0.65)), draw(st.floats(-0.2, 0.2)),
                  draw(st.floats(-math.pi, math.pi)))
    kind = draw(st.sampled_from(sorted(RULERS)))
    u, v = draw(st.floats(-0.4, 0.4)), draw(st.floats(-0.4, 0.4))
    c, s = math.cos(book.yaw_rad), math.sin(book.yaw_rad)
    x, y = book.x_m + c * u * bl - s * v * bw, book.y_m + s * u * bl + c * v * bw
    pose = Pose2D(x, y, draw(st.floats(-math.pi, math.pi)))
    return book.to_world(rectangle(bl, bw)), book.yaw_rad, bh, kind, pose


@given(ruler_on_book())
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_push_grasp_poses_on_books(case):
    book_m, book_yaw, book_top, kind, pose = case
    ruler_m = footprint(kind, pose)
    position = centroid(ruler_m)
    edges = book_edge_indices(book_m=book_m, book_yaw_rad=book_yaw, obj_yaw_rad=pose.yaw_rad,
                              position_xy_m=position)
    assert len(edges) <= 2
    # PushDirection: long edges when d < 45 or d > 135, else short ones.
    d = push_direction_deg(pose.yaw_rad, book_yaw)
    long_wanted = d < 45.0 or d > 135.0
    dists = []
    for k in edges:
        a, b = book_m[k], book_m[(k + 1) % 4]
        is_long = float(np.hypot(*(b - a))) > 0.5 * (float(np.hypot(*(book_m[1] - book_m[0])))
                                                     + float(np.hypot(*(book_m[2] - book_m[1]))))
        assert is_long == long_wanted
        dists.append(point_segment_distance(position, a, b))
    assert dists == sorted(dists)
    for k in edges:
        poses = push_grasp_poses(footprint_xy_m=ruler_m, obj_yaw_rad=pose.yaw_rad,
                                 obj_z_m=book_top, surface_m=book_m, edge_index=k, floor_z_m=0.0)
        assert isinstance(poses, PushGraspPoses)
        check_poses(poses, ruler_m=ruler_m, yaw=pose.yaw_rad, obj_z=book_top, surface_m=book_m,
                    floor_z=0.0)


@given(st.floats(0.37, 0.63), st.floats(-0.29, 0.29), st.floats(-math.pi, math.pi),
       st.sampled_from(sorted(RULERS)))
@settings(max_examples=60, deadline=None)
def test_push_grasp_poses_on_the_table(x, y, yaw, kind):
    table = np.array([[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]])
    ruler_m = footprint(kind, Pose2D(x, y, yaw))
    usable = []
    for k in range(4):
        poses = push_grasp_poses(footprint_xy_m=ruler_m, obj_yaw_rad=yaw, obj_z_m=0.0,
                                 surface_m=table, edge_index=k)
        e = table[(k + 1) % 4] - table[k]
        parallel = is_parallel_enough(yaw, math.atan2(e[1], e[0]))
        if not parallel:
            assert poses == NoPoses(k, NoPosesCause.OFF_AXIS)
            continue
        assert isinstance(poses, PushGraspPoses)
        usable.append(k)
        check_poses(poses, ruler_m=ruler_m, yaw=yaw, obj_z=0.0, surface_m=table,
                    floor_z=-math.inf)
    assert len(usable) in (2, 4)  # a parallel pair (both pairs at exactly 45°)


def check_poses(p, *, ruler_m, yaw, obj_z, surface_m, floor_z):
    """The properties Algorithm 1's poses must have for one edge."""
    k = p.edge_index
    a, b = surface_m[k], surface_m[(k + 1) % len(surface_m)]
    edge = (b - a) / float(np.hypot(*(b - a)))
    normal = p.push_dir_xy
    # p_g lies on the edge, at the foot from the ruler's centroid; the edge is usable.
    assert point_segment_distance(p.p_g_xy_m, a, b) < 1e-9
    assert abs(float(edge @ normal)) < 1e-9
    assert not contains_point(surface_m, p.p_g_xy_m + 1e-4 * normal)
    pos = centroid(ruler_m)
    assert abs(float((p.p_g_xy_m - pos) @ edge)) < 1e-9
    assert is_parallel_enough(yaw, math.atan2(edge[1], edge[0]))
    # p_p: the MinRect long-edge centre farther from p_g, moved out by 10 % of the width
    # (straight rulers); a triangle is pushed on the line through its centroid by the
    # straight rear fingertip pair laid along the triangle edge that line meets.
    rect = min_area_rect(ruler_m, prefer_yaw_rad=yaw)
    extension = PushGraspParams().push_extension_fraction * rect.width_m
    T = p.push_start
    r = p.rotation_sign
    if len(ruler_m) == 3:
        assert p.push_on_centroid_line and p.push_grip == "relax"
        assert abs(float((p.p_p_xy_m - pos) @ edge)) < 1e-9
        back = ray_polygon_interval(pos, -normal, ruler_m)[1]
        assert float((pos - p.p_p_xy_m) @ normal) == pytest.approx(back + p.contact_gap_m)
        q = pos - back * normal
        met = min(zip(ruler_m, np.roll(ruler_m, -1, axis=0), strict=True),
                  key=lambda ab: point_segment_distance(q, ab[0], ab[1]))
        along = (met[1] - met[0]) / float(np.hypot(*(met[1] - met[0])))
        across = np.array([along[1], -along[0]])
        # Both rims of the pair the same gap (10 % of the width) from the met edge.
        pair = T[:3, :3] @ np.array([0.0, -r * 0.015, 0.0]) + T[:3, 3]
        assert abs(float((pair[:2] - q) @ across)) == pytest.approx(
            extension + SOFT_GRIPPER.finger_radius_m, abs=1e-9)
        assert abs(float((pair[:2] - pos) @ edge)) < 1e-9
        tip, axis = pair, T[:3, 2]
    else:
        assert not p.push_on_centroid_line and p.push_grip == "open"
        mids = rect.long_edge_centres_m
        far = max(mids, key=lambda m: float(np.hypot(*(m - p.p_g_xy_m))))
        assert float(np.hypot(*(p.p_p_xy_m - far))) == pytest.approx(extension, abs=1e-9)
        assert float(np.hypot(*(p.p_p_xy_m - rect.centre_xy_m))) == pytest.approx(
            0.5 * rect.width_m + extension, abs=1e-9)
        along = rect.long_axis
        # The splayed rear fingertip's front rim on p_p.
        tip = T[:3, :3] @ splayed_fingertip_tcp_m(r) + T[:3, 3]
        assert np.allclose(tip[:2], p.p_p_xy_m - SOFT_GRIPPER.finger_radius_m * normal, atol=1e-9)
        axis = T[:3, :3] @ (splayed_fingertip_tcp_m(r) - np.array([0.0, -r * 0.015, -0.083]))
    # Push start: rolled 7.5° about the TCP's x (along the ruler or the met edge), the
    # rear side lowered, the pushing fingertip's lowest rim just above S.
    assert roll_rad(T) == pytest.approx(PushGraspParams().push_roll_rad, abs=1e-9)
    assert abs(float(T[2, 0])) < 1e-9
    assert abs(float(T[:2, 0] @ along)) == pytest.approx(1.0, abs=1e-9)
    assert lowered_side(T, normal) == -1
    assert r * float(T[:2, 1] @ normal) > 0
    axis = axis / np.linalg.norm(axis)
    rim_z = tip[2] - SOFT_GRIPPER.finger_radius_m * math.sqrt(1.0 - axis[2] ** 2)
    assert rim_z == pytest.approx(obj_z + PUSH_TIP_CLEARANCE_M, abs=1e-9)
    # Push end: same orientation, moved along the outward normal by the push travel.
    assert np.allclose(p.push_end[:3, :3], T[:3, :3])
    move = p.push_end[:3, 3] - T[:3, 3]
    assert np.allclose(move, np.r_[p.push_travel_m * normal, 0.0], atol=1e-9)
    # The ruler meets the fingertip after the gap and ends overhanging, centroid kept on S.
    hit = ray_polygon_interval(p.p_p_xy_m, normal, ruler_m)
    assert hit is not None and hit[0] == pytest.approx(p.contact_gap_m)
    pushed = ruler_m + p.ruler_shift_m * normal
    behind = float((p.p_g_xy_m - (pos + p.ruler_shift_m * normal)) @ normal)
    assert behind >= CENTROID_BACKSET_M - 1e-9 or p.ruler_shift_m == 0.0
    ahead = ray_polygon_interval(pos + p.ruler_shift_m * normal, normal, pushed)
    if p.ruler_shift_m > 0.0 and len(ruler_m) == 4:
        overhang = ahead[1] - behind
        assert overhang == pytest.approx(min(PUSH_OVERHANG_M, ahead[1] - CENTROID_BACKSET_M),
                                         abs=1e-9)
    elif p.ruler_shift_m > 0.0:
        # A triangle's slanted side: its most overhang under the fingers' span stops short
        # of the outer fingers' inner faces (or its centroid stays the backset inside).
        lead = lead_under_fingers_m(pushed, p.p_g_xy_m, normal)
        limit = min(PUSH_OVERHANG_M,
                    outer_finger_reach_m(p.grasp, p.p_g_xy_m, normal) - OUTER_FINGER_GAP_M)
        assert lead <= limit + 1e-9
        assert lead == pytest.approx(limit, abs=1e-9) or behind == pytest.approx(
            CENTROID_BACKSET_M, abs=1e-9)
    # Grasp: at p_g, x along the edge, rolled 10° the other way (outer side lowered).
    G = p.grasp
    assert np.allclose(G[:2, 3], p.p_g_xy_m + GRASP_EDGE_OFFSET_M * normal)
    assert roll_rad(G) == pytest.approx(PushGraspParams().grasp_roll_rad, abs=1e-9)
    assert abs(float(G[:2, 0] @ edge)) == pytest.approx(1.0, abs=1e-9)
    assert float(G[:2, 0] @ np.array([math.cos(yaw), math.sin(yaw)])) >= math.cos(
        math.radians(45.0)) - 1e-9
    assert lowered_side(G, normal) == +1
    assert G[2, 3] <= obj_z  # the outer fingers start below the surface top
    assert lowest_fingertip_z_m(G) >= floor_z + 0.001 - 1e-9
    # Lift 0.25 m straight up.
    assert np.allclose(p.lift[:3, 3] - G[:3, 3], [0.0, 0.0, PushGraspParams().lift_m])
    assert np.allclose(p.lift[:3, :3], G[:3, :3])


def test_splayed_fingertip_matches_the_papers_offset():
    for r in (1, -1):
        tip = splayed_fingertip_tcp_m(r)
        assert tip[0] == 0.0
        assert tip[1] == pytest.approx(-r * FINGERTIP_LATERAL_M, abs=0.002)
        assert -tip[2] == pytest.approx(FINGERTIP_RISE_M, abs=0.002)  # above the TCP


def test_flipped_wrist_is_the_same_hand_turned_about_the_vertical():
    ruler_m = footprint("ruler30", Pose2D(0.5, 0.1, 0.3))
    table = np.array([[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]])
    assert signed_area(table) > 0
    a = push_grasp_poses(footprint_xy_m=ruler_m, obj_yaw_rad=0.3, obj_z_m=0.0, surface_m=table,
                         edge_index=2)
    b = push_grasp_poses(footprint_xy_m=ruler_m, obj_yaw_rad=0.3, obj_z_m=0.0, surface_m=table,
                         edge_index=2, flip=True)
    for Ta, Tb in ((a.push_start, b.push_start), (a.grasp, b.grasp)):
        assert np.allclose(Ta[:3, 3], Tb[:3, 3])
        assert np.allclose(Ta[:3, 2], Tb[:3, 2])  # same finger direction
        assert np.allclose(Ta[:3, 1], -Tb[:3, 1])
    assert a.rotation_sign == -b.rotation_sign


def test_grasp_under_a_thin_book_keeps_off_the_floor():
    book = Pose2D(0.5, 0.0, 0.0).to_world(rectangle(0.21, 0.148))
    ruler_m = footprint("ruler15", Pose2D(0.5, 0.02, 0.05))
    p = push_grasp_poses(footprint_xy_m=ruler_m, obj_yaw_rad=0.05, obj_z_m=0.003, surface_m=book,
                         edge_index=2, floor_z_m=0.0)
    assert isinstance(p, PushGraspPoses)
    assert lowest_fingertip_z_m(p.grasp) == pytest.approx(0.001)


def test_an_unusable_edge_says_why():
    """Across a ruler's long side the edge is off axis; along it, an edge whose ends stop
    short of the ruler's centre is beside the foot of the perpendicular."""
    ruler_m = footprint("ruler30", Pose2D(0.5, 0.0, 0.0))
    square = np.array([[0.2, -0.2], [0.8, -0.2], [0.8, 0.2], [0.2, 0.2]])
    across = push_grasp_poses(footprint_xy_m=ruler_m, obj_yaw_rad=0.0, obj_z_m=0.0,
                              surface_m=square, edge_index=1)
    assert across == NoPoses(1, NoPosesCause.OFF_AXIS)
    assert across.reason == "edge 1 lies more than 45° off the ruler's long side"
    short = np.array([[0.6, -0.2], [0.8, -0.2], [0.8, 0.2], [0.6, 0.2]])  # ends at x >= 0.6
    beside = push_grasp_poses(footprint_xy_m=ruler_m, obj_yaw_rad=0.0, obj_z_m=0.0,
                              surface_m=short, edge_index=0)
    assert beside == NoPoses(0, NoPosesCause.FOOT_OFF_EDGE)
    assert "falls beside edge 0" in beside.reason


# A right isosceles plate (150 mm legs), its right-angle corner at the origin, one leg
# along +x; pushed towards -y over the edge line y = -0.02 m.
_PLATE_M = np.array([[0.0, 0.0], [0.15, 0.0], [0.0, 0.15]])
_DOWN = np.array([0.0, -1.0])


def test_a_plate_pushed_short_of_the_edge_is_only_translated():
    moved = pushed_footprint_m(_PLATE_M, shift_m=0.015, normal_xy=_DOWN,
                               edge_xy_m=(0.0, -0.02))
    np.testing.assert_allclose(moved, _PLATE_M + 0.015 * _DOWN, atol=1e-12)


def test_a_plate_over_the_edge_turns_about_its_leading_corner_the_rest_lagging():
    # Leg tilted so that the right-angle corner leads: it ends 22.5 mm over the edge.
    tilt = math.radians(11.0)
    rot = np.array([[math.cos(tilt), -math.sin(tilt)], [math.sin(tilt), math.cos(tilt)]])
    plate = _PLATE_M @ rot.T
    edge = (0.0, -0.0225)  # the leading corner (origin) is pushed to y = -0.045
    moved = pushed_footprint_m(plate, shift_m=0.045, normal_xy=_DOWN, edge_xy_m=edge)
    plain = plate + 0.045 * _DOWN
    np.testing.assert_allclose(moved[0], plain[0], atol=1e-12)  # the pivot
    turn = PUSH_TURN_RAD_PER_M * 0.0225
    lag = (moved - plain) @ _DOWN  # < 0: behind the plain translation
    assert lag[1] == pytest.approx(-0.15 * math.cos(tilt) * math.sin(turn), rel=0.05)
    assert lag[1] < -0.006  # the trailing 45° corner, as measured (7.3 mm)
    # The turn keeps the plate's shape.
    assert np.hypot(*(moved[1] - moved[2])) == pytest.approx(0.15 * math.sqrt(2.0))
