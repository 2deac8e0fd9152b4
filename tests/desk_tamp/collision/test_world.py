"""CollisionWorld from a scene: table contact, self-collision, margins, moved objects."""

from __future__ import annotations

import dataclasses
import itertools
import math
import subprocess
import sys

import fcl
import numpy as np
import pytest

from desk_tamp.collision import (
    TABLE_THICKNESS_M,
    AllowedContacts,
    BoxShape,
    CollisionWorld,
    CylinderShape,
    PrismShape,
    excluded_self_pairs,
)
from desk_tamp.collision.robot_geometry import (
    CHAIN_FRAMES,
    ChainKinematics,
    cylinder_poses,
    robot_cylinders,
)
from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.geometry import Pose2D
from desk_tamp.robot import JointLimits, ik_closest_tcp, link_frames
from desk_tamp.scene import Scene

FINGERS = ("finger_1", "finger_2", "finger_3", "finger_4")
Q_UPRIGHT = np.array([0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0])
Q_SEED = np.array([0.4, -1.9, -1.9, -0.9, math.pi / 2, 0.0])
# Elbow folded all the way back: the wrist comes down onto the shoulder and upper arm.
Q_FOLDED = np.array([0.0, -math.pi / 2, 3.0, 0.0, 0.0, 0.0])
FREE_SPOT_XY_M = (0.40, 0.25)  # on the fixture desk, >= 5 cm from every object and the holder


def tool_down_q(x_m: float, y_m: float, z_m: float) -> np.ndarray:
    """IK for the TCP at (x, y, z) in the base frame, tool z pointing straight down."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x_m, y_m, z_m)
    result = ik_closest_tcp(T, Q_SEED)
    assert result.q is not None, result.detail
    return result.q


def test_arm_high_above_the_table_is_clear(desk: Scene) -> None:
    world = CollisionWorld.from_scene(desk)
    for q in (Q_UPRIGHT, tool_down_q(*FREE_SPOT_XY_M, 0.40), tool_down_q(0.5, -0.2, 0.3)):
        report = world.in_collision(q)
        assert not report.collides and report.pairs == ()
        assert world.min_distance(q).distance_m > 0.0


def test_tool_driven_into_the_table_collides_and_names_the_fingers(desk: Scene) -> None:
    world = CollisionWorld.from_scene(desk)
    q = tool_down_q(*FREE_SPOT_XY_M, -0.01)  # fingertips 1 cm into the table top
    report = world.in_collision(q)
    assert report.collides
    assert set(report.pairs) == {(finger, "table") for finger in FINGERS}
    assert report.self_pairs == ()
    distance = world.min_distance(q)
    assert distance.environment_pair is not None
    assert distance.environment_pair[1] == "table"
    assert distance.environment_distance_m == pytest.approx(-0.01, abs=1e-6)


def test_fingertip_table_contact_allowed_is_clean_only_for_fingertip_contacts(
    desk: Scene,
) -> None:
    world = CollisionWorld.from_scene(desk)
    fingertips_on_table = AllowedContacts.of(("finger_*", "table"))
    touching = tool_down_q(*FREE_SPOT_XY_M, -0.01)
    assert not world.in_collision(touching, allowed=fingertips_on_table).collides
    # 10 cm down the gripper body (83 mm above the TCP) is in the table too: still a collision.
    too_deep = tool_down_q(*FREE_SPOT_XY_M, -0.10)
    report = world.in_collision(too_deep, allowed=fingertips_on_table)
    assert report.pairs == (("gripper_body", "table"),)
    # Fingertips allowed on the table do not license touching the eraser.
    on_eraser = tool_down_q(0.30, 0.0, -0.005)
    report = world.in_collision(on_eraser, allowed=fingertips_on_table)
    assert report.collides
    assert {env for _, env in report.pairs} == {"eraser1"}


def test_folded_arm_is_a_self_collision(desk: Scene) -> None:
    world = CollisionWorld.from_scene(desk)
    report = world.in_collision(Q_FOLDED)
    assert report.environment_pairs == ()
    assert ("upper_arm_link", "wrist_2_link") in report.self_pairs
    assert {a for a, _ in report.self_pairs} <= {"shoulder_link", "upper_arm_link"}
    distance = world.min_distance(Q_FOLDED)
    assert distance.self_distance_m < 0.0 and distance.pair in report.self_pairs


def test_adjacent_links_overlap_but_never_count(desk: Scene) -> None:
    world = CollisionWorld.from_scene(desk)
    excluded = excluded_self_pairs()
    # The exclusion matters: these adjacent bodies overlap in every configuration.
    cylinders = robot_cylinders()
    index = {c.link_name: i for i, c in enumerate(cylinders)}
    T = cylinder_poses(
        ChainKinematics.ur5e(),
        Q_UPRIGHT,
        frame_index=np.array([c.frame_index for c in cylinders]),
        T_frame_cylinder=np.stack([c.T_frame_cylinder for c in cylinders]),
    )

    def overlap(a: str, b: str) -> bool:
        objects = [
            fcl.CollisionObject(
                fcl.Cylinder(cylinders[index[n]].radius_m, cylinders[index[n]].length_m),
                fcl.Transform(T[index[n], :3, :3], T[index[n], :3, 3]),
            )
            for n in (a, b)
        ]
        return fcl.collide(*objects, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    for a, b in (("wrist_1_link", "wrist_2_link"), ("forearm_link", "wrist_1_link"),
                 ("wrist_2_link", "wrist_3_link"), ("gripper_body", "finger_1")):
        assert frozenset((a, b)) in excluded and overlap(a, b)
    assert not world.in_collision(Q_UPRIGHT).collides
    limits = JointLimits.ur5e_default()
    rng = np.random.default_rng(11)
    seen = 0
    for _ in range(300):
        report = world.in_collision(rng.uniform(limits.position_min, limits.position_max))
        seen += bool(report.self_pairs)
        assert not any(frozenset(pair) in excluded for pair in report.self_pairs)
    assert seen > 10  # random configurations do fold onto themselves


def test_excluded_pairs_are_exactly_the_documented_ones() -> None:
    chain = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
             "wrist_2_link", "wrist_3_link"]
    expected = {frozenset(p) for p in itertools.pairwise(chain)}
    rigid = ["wrist_3_link", "gripper_body", *FINGERS]
    expected |= {frozenset((a, b)) for i, a in enumerate(rigid) for b in rigid[i + 1:]}
    assert excluded_self_pairs() == expected
    assert frozenset(("wrist_2_link", "gripper_body")) not in excluded_self_pairs()


def test_fast_kinematics_equal_link_frames() -> None:
    chain = ChainKinematics.ur5e()
    limits = JointLimits.ur5e_default()
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(limits.position_min, limits.position_max)
        frames, expected = chain.frames(q), link_frames(q)
        for i, name in enumerate(CHAIN_FRAMES):
            np.testing.assert_allclose(frames[i], expected[name], atol=1e-12)


def test_in_collision_agrees_with_the_sign_of_min_distance(desk: Scene) -> None:
    world = CollisionWorld.from_scene(desk)
    limits = JointLimits.ur5e_default()
    rng = np.random.default_rng(12)
    for _ in range(200):
        q = rng.uniform(limits.position_min, limits.position_max)
        report, distance = world.in_collision(q), world.min_distance(q)
        if abs(distance.environment_distance_m) > 1e-6:
            assert bool(report.environment_pairs) == (distance.environment_distance_m < 0.0)
        if abs(distance.self_distance_m) > 1e-6:
            assert bool(report.self_pairs) == (distance.self_distance_m < 0.0)
        assert world.in_collision(q, stop_at_first=True).collides == report.collides
        exhaustive = world.environment_distances(q)
        del exhaustive[("base_link", "table")]
        assert min(exhaustive.values()) == pytest.approx(distance.environment_distance_m, abs=1e-9)


def test_robot_margin_inflates_environment_checks_only(desk: Scene) -> None:
    plain = CollisionWorld.from_scene(desk)
    padded = CollisionWorld.from_scene(desk, robot_margin_m=0.01)
    hovering = tool_down_q(*FREE_SPOT_XY_M, 0.005)  # fingertips 5 mm above the table
    assert not plain.in_collision(hovering).collides
    assert set(padded.in_collision(hovering).pairs) == {(f, "table") for f in FINGERS}
    assert padded.min_distance(hovering).environment_distance_m == pytest.approx(-0.005, abs=1e-6)
    # wrist_1/wrist_3 are 14.7 mm apart at every configuration: not a self-collision.
    assert not padded.in_collision(Q_UPRIGHT).collides
    assert padded.min_distance(Q_UPRIGHT).self_distance_m == pytest.approx(
        plain.min_distance(Q_UPRIGHT).self_distance_m
    )
    with pytest.raises(InputError, match="robot_margin_m"):
        CollisionWorld.from_scene(desk, robot_margin_m=-0.001)


def test_environment_shapes_follow_the_scene(every_kind_desk: Scene) -> None:
    world = CollisionWorld.from_scene(every_kind_desk)
    assert world.environment_ids == (
        "table", "holder", "book1", "paper1", "pen1", "eraser1", "tri1", "ruler1", "lead1",
        "pen2",
    )  # pen3 stands in the holder: no shape of its own, the holder's column covers it
    shapes = {s.id: s for s in world.environment_shapes}
    table = shapes["table"]
    assert isinstance(table, BoxShape)
    lo, hi = table.aabb_m()
    np.testing.assert_allclose(lo, [0.2, -0.45, -TABLE_THICKNESS_M], atol=1e-12)
    np.testing.assert_allclose(hi, [0.8, 0.45, 0.0], atol=1e-12)
    holder = shapes["holder"]
    assert isinstance(holder, CylinderShape)
    # The 0.1 m cup rises to pen3's highest possible top: underside + length.
    pen3 = every_kind_desk.get("pen3")
    assert holder.aabb_m()[1][2] == pytest.approx(pen3.z_m + pen3.size.length_m)
    assert holder.aabb_m()[1][2] > 0.1
    pen = shapes["pen1"]
    assert isinstance(pen, CylinderShape)
    obj = every_kind_desk.get("pen1")
    np.testing.assert_allclose(pen.T_base_shape[:3, 2],
                               [math.cos(obj.pose.yaw_rad), math.sin(obj.pose.yaw_rad), 0.0],
                               atol=1e-12)
    assert pen.aabb_m()[0][2] == pytest.approx(obj.z_m)
    assert isinstance(shapes["tri1"], PrismShape) and len(shapes["tri1"].vertices_m()) == 6
    for object_id in ("book1", "paper1", "eraser1", "ruler1", "lead1"):
        shape, obj = shapes[object_id], every_kind_desk.get(object_id)
        assert isinstance(shape, BoxShape)
        lo, hi = shape.aabb_m()
        assert (lo[2], hi[2]) == pytest.approx((obj.z_m, obj.top_z_m))
        np.testing.assert_allclose(lo[:2], obj.footprint.min(axis=0), atol=1e-12)
        np.testing.assert_allclose(hi[:2], obj.footprint.max(axis=0), atol=1e-12)


def test_non_rectangular_table_is_a_prism(desk: Scene) -> None:
    pentagon = ((0.2, -0.45), (0.8, -0.45), (0.9, 0.0), (0.8, 0.45), (0.2, 0.45))
    table = dataclasses.replace(desk.table, outline_xy_m=pentagon)
    world = CollisionWorld.from_scene(dataclasses.replace(desk, table=table))
    assert isinstance(world.environment_shapes[0], PrismShape)
    report = world.in_collision(tool_down_q(*FREE_SPOT_XY_M, -0.01))
    assert set(report.pairs) == {(f, "table") for f in FINGERS}


def test_moving_an_object_returns_a_new_world(desk: Scene) -> None:
    world = CollisionWorld.from_scene(desk)
    q = tool_down_q(*FREE_SPOT_XY_M, 0.005)
    assert not world.in_collision(q).collides
    moved = world.with_object_pose("eraser1", Pose2D(*FREE_SPOT_XY_M, 0.0))
    assert set(moved.in_collision(q).pairs) == {(f, "eraser1") for f in FINGERS}
    assert not world.in_collision(q).collides  # the original is untouched
    assert moved.scene.get("eraser1").pose == Pose2D(*FREE_SPOT_XY_M, 0.0)
    lifted = world.with_object_pose("eraser1", Pose2D(*FREE_SPOT_XY_M, 0.0), z_m=0.3)
    eraser = lifted.environment_shapes[lifted.environment_ids.index("eraser1")]
    assert eraser.aabb_m()[0][2] == pytest.approx(0.3)
    assert not any(link in FINGERS for link, _ in lifted.in_collision(q).pairs)
    with pytest.raises(InputError, match="eraser1"):
        world.with_object_pose("nope", Pose2D(0.4, 0.0, 0.0))


def test_bad_configuration_raises_a_package_error(desk: Scene) -> None:
    world = CollisionWorld.from_scene(desk)
    with pytest.raises(DeskTampError, match="q_rad"):
        world.in_collision([0.0, 1.0])
    with pytest.raises(DeskTampError, match="environment_ids"):
        world.environment_distances(Q_UPRIGHT, environment_ids=["sofa"])


def test_core_collision_package_imports_no_simulator() -> None:
    code = (
        "import sys, desk_tamp.collision; "
        "bad = {'pybullet', 'cv2', 'open3d'} & set(sys.modules); assert not bad, bad"
    )
    subprocess.run([sys.executable, "-P", "-c", code], check=True)
