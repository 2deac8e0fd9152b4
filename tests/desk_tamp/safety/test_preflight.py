"""The pre-flight check: one trajectory per limit that breaks exactly it (its twin passes),
the workspace file, and every built-in desk's refined plan."""

from __future__ import annotations

import json

import numpy as np
import pytest

from desk_tamp.motion.trajectory import Trajectory, TrajectorySegment
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.robot import JointLimits
from desk_tamp.robot.ik import ik_closest_tcp
from desk_tamp.safety.preflight import Check, Preflight
from desk_tamp.safety.self_collision import SelfCollisionChecker
from desk_tamp.safety.workspace import Workspace, WorkspaceError
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene

LIMITS = JointLimits.ur5e_default()
SCENE = builtin_scene("C211")
WRIST_3 = 5
ANYWHERE = Workspace((-1.5, -1.5, -0.5), (1.5, 1.5, 1.5), contact_floor_z_m=-0.5)
"""A box the arm cannot leave: for the checks that are not about the workspace."""


def quintic(q0, q1, *, duration_s: float, kind: str = "free", samples: int = 400) -> Trajectory:
    """A rest-to-rest minimum-jerk joint move (peak speed 1.875 dq/T, accel 5.77 dq/T²)."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    s = np.linspace(0.0, 1.0, samples)[:, None]
    dq = q1 - q0
    seg = TrajectorySegment(kind, "test move", s[:, 0] * duration_s,
                            q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * dq,
                            (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s * dq,
                            (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2 * dq)
    return Trajectory((seg,), (), seg.end_s)


def turn_wrist_3(delta_rad: float, duration_s: float) -> Trajectory:
    q1 = np.array(HOME_Q_RAD)
    q1[WRIST_3] += delta_rad
    return quintic(HOME_Q_RAD, q1, duration_s=duration_s)


def check(trajectory: Trajectory, *, speed: float = 1.0, workspace: Workspace | None = None,
          q_actual=HOME_Q_RAD):
    preflight = Preflight(LIMITS, speed, workspace or Workspace.around(SCENE))
    return preflight.check(trajectory, q_actual_rad=q_actual)


def refused(report, check_kind: Check) -> None:
    assert not report.passed
    assert report.violation.check is check_kind, report.message()


def test_joint_velocity_limit_on_the_servo_targets():
    # 4.5 rad in 2.5 s: peak 3.38 rad/s > pi, acceleration 4.2 < 5 rad/s^2.
    report = check(turn_wrist_3(4.5, 2.5))
    refused(report, Check.VELOCITY)
    assert report.violation.subject == "wrist_3_joint"
    assert report.violation.limit == pytest.approx(np.pi)
    assert "wrist_3_joint velocity" in report.message() and "sample" in report.message()
    assert check(turn_wrist_3(4.5, 3.0)).passed


def test_speed_scaling_applies_to_the_velocity_limit():
    slow_enough = turn_wrist_3(4.5, 3.0)  # peak 2.8 rad/s
    refused(check(slow_enough, speed=0.5), Check.VELOCITY)
    assert check(slow_enough, speed=1.0).passed


def test_joint_acceleration_limit():
    # 0.5 rad in 0.6 s: 8 rad/s^2 > 5, speed 1.6 rad/s.
    report = check(turn_wrist_3(0.5, 0.6))
    refused(report, Check.ACCELERATION)
    assert report.violation.limit == pytest.approx(5.0)
    assert check(turn_wrist_3(0.5, 0.9)).passed


def test_joint_position_limit():
    # wrist 3 from 0 past 2 pi, slowly.
    report = check(turn_wrist_3(2 * np.pi + 0.1, 12.0))
    refused(report, Check.POSITION)
    assert report.violation.limit == pytest.approx(2 * np.pi)
    assert check(turn_wrist_3(2 * np.pi - 0.1, 12.0)).passed


def test_the_arm_never_jumps_to_a_trajectory():
    move = turn_wrist_3(0.3, 2.0)
    off = np.array(HOME_Q_RAD)
    off[2] += 0.02
    report = check(move, q_actual=off)
    refused(report, Check.START)
    assert report.violation.subject == "elbow_joint" and report.violation.sample == 0
    off[2] = HOME_Q_RAD[2] + 0.005
    assert check(move, q_actual=off).passed


def test_speed_scaling_above_what_the_setup_is_cleared_for():
    cleared = Workspace.around(SCENE, max_speed_fraction=0.25)
    move = turn_wrist_3(0.3, 8.0)
    refused(check(move, speed=0.5, workspace=cleared), Check.SPEED)
    assert check(move, speed=0.25, workspace=cleared).passed


def _tcp_down_to(z_m: float, *, kind: str) -> Trajectory:
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # pointing down
    T[:3, 3] = (0.5, 0.0, 0.05)
    above = ik_closest_tcp(T, HOME_Q_RAD).q
    T[2, 3] = z_m
    below = ik_closest_tcp(T, above).q
    return quintic(above, below, duration_s=2.0, kind=kind)


def test_fingertips_below_the_table_only_while_a_contact_is_planned():
    top = SCENE.table.top_z_m
    start = _tcp_down_to(top - 0.005, kind="free").segments[0].q_rad[0]
    report = check(_tcp_down_to(top - 0.005, kind="free"), q_actual=start)
    refused(report, Check.WORKSPACE)
    assert "outside the workspace box" in report.message()
    assert check(_tcp_down_to(top - 0.005, kind="cartesian"), q_actual=start).passed
    refused(check(_tcp_down_to(top - 0.015, kind="cartesian"), q_actual=start),
            Check.WORKSPACE)


def test_the_hand_stays_inside_the_box_sideways():
    turn = np.array(HOME_Q_RAD)
    turn[0] += 1.2  # the base turns the hand out over the table's side
    report = check(quintic(HOME_Q_RAD, turn, duration_s=4.0))
    refused(report, Check.WORKSPACE)
    assert check(quintic(HOME_Q_RAD, turn, duration_s=4.0), workspace=ANYWHERE).passed


def test_self_collision():
    folded = np.array(HOME_Q_RAD)
    folded[3] = 0.3  # wrist 1 folds the fingers onto the upper arm
    report = check(quintic(HOME_Q_RAD, folded, duration_s=3.0), workspace=ANYWHERE)
    refused(report, Check.SELF_COLLISION)
    assert "upper_arm_link" in report.violation.subject
    half = np.array(HOME_Q_RAD)
    half[3] = -0.8
    assert check(quintic(HOME_Q_RAD, half, duration_s=3.0), workspace=ANYWHERE).passed


def test_self_collision_agrees_with_the_collision_world():
    from desk_tamp.collision.world import CollisionWorld

    world = CollisionWorld.from_scene(SCENE)
    checker = SelfCollisionChecker()
    q = np.random.default_rng(7).uniform(-3.2, 3.2, (400, 6))
    theirs = [bool(world.in_collision(x).self_pairs) for x in q]
    ours = [checker.first_collision(x[None]) is not None for x in q]
    assert ours == theirs and 20 < sum(ours) < 380


def test_default_box_and_behind_the_base():
    box = Workspace.around(SCENE)
    assert box.min_xyz_m[:2] == pytest.approx((0.15, -0.5))
    assert box.max_xyz_m == pytest.approx((0.85, 0.5, SCENE.table.top_z_m + 0.6))
    assert box.contact_floor_z_m == pytest.approx(SCENE.table.top_z_m - 0.01)
    behind = Workspace.around(SCENE, behind_base=True)  # the corner (0.85, 0.5) swept round
    assert behind.min_xyz_m[:2] == pytest.approx((-np.hypot(0.85, 0.5),) * 2)
    assert behind.max_xyz_m[:2] == pytest.approx((np.hypot(0.85, 0.5),) * 2)
    assert behind.max_xyz_m[2] == box.max_xyz_m[2]


def test_workspace_file_round_trip_and_errors(tmp_path):
    box = Workspace((0.1, -0.6, 0.0), (0.9, 0.6, 0.7), contact_floor_z_m=-0.01,
                    max_speed_fraction=0.5)
    path = tmp_path / "ws.json"
    path.write_text(json.dumps(box.to_dict()))
    assert Workspace.load(path) == box
    data = box.to_dict()
    del data["contact_floor_z_m"], data["max_speed_fraction"]
    path.write_text(json.dumps(data))
    loaded = Workspace.load(path, default_max_speed_fraction=0.25)
    assert loaded.contact_floor_z_m == pytest.approx(-0.01)
    assert loaded.max_speed_fraction == 0.25
    for change, field in (({"max_xyz_m": [0.0, 0.6, 0.7]}, "max_xyz_m"),
                          ({"min_xyz_m": [0.1, -0.6]}, "min_xyz_m"),
                          ({"contact_floor_z_m": 0.1}, "contact_floor_z_m"),
                          ({"max_speed_fraction": 1.5}, "max_speed_fraction"),
                          ({"colour": "red"}, "colour"), ({"version": 2}, "version")):
        path.write_text(json.dumps({**box.to_dict(), **change}))
        with pytest.raises(WorkspaceError) as err:
            Workspace.load(path)
        assert err.value.field == field and str(path) in str(err.value)


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_every_builtin_plan_passes_preflight(name, refined):
    scene = builtin_scene(name)
    tamp = refined(name)
    preflight = Preflight(LIMITS, 1.0, Workspace.around(scene))
    q = HOME_Q_RAD
    for action in tamp.actions:
        report = preflight.check(action.trajectory, q_actual_rad=q)
        assert report.passed, f"{action.step}: {report.message()}"
        q = action.trajectory.segments[-1].q_rad[-1]
