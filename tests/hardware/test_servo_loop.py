"""The hardware servo loop on the pybullet arm at 500 Hz: it follows, it refuses to jump,
and it stops at once — on a blocked arm, a protective stop, a lost link — leaving the
gripper as it was. And a whole desk, C211, tidied through it."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.execution.executor import ExecutionStatus
from desk_tamp.execution.loop import ActionStatus, RolloutStatus
from desk_tamp.hardware.servo import ServoExecutor
from desk_tamp.motion.trajectory import Trajectory, TrajectorySegment
from desk_tamp.quiet_stdout import QuietStdout
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.robot.ik import ik_closest_tcp
from desk_tamp.scene.builtin import builtin_scene

with QuietStdout():
    from desk_tamp.sim.config import SimConfig
    from desk_tamp.sim.robot import SimRobot
    from desk_tamp.sim.robot_link import PybulletRobotLink, SimGripperLink
    from desk_tamp.sim.rollout import rollout
    from desk_tamp.sim.simulation import Simulation, connect
    from desk_tamp.sim.world import build_world


@pytest.fixture
def arm():
    """A pybullet C211 desk, the arm at home, a link (as fast as the physics) and a gripper."""
    with QuietStdout():
        sim = Simulation(connect(), SimConfig())
    build_world(builtin_scene("C211"), sim=sim, seed=0)
    robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
    link, gripper = PybulletRobotLink(sim, robot), SimGripperLink(robot)
    yield sim, robot, link, gripper
    sim.close()


def quintic(q0, q1, *, duration_s: float, samples: int = 200) -> Trajectory:
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    s = np.linspace(0.0, 1.0, samples)[:, None]
    dq = q1 - q0
    seg = TrajectorySegment("free", "move", s[:, 0] * duration_s,
                            q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * dq,
                            (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s * dq,
                            (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2 * dq)
    return Trajectory((seg,), (), seg.end_s)


def tcp_at(x_m: float, y_m: float, z_m: float, near) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x_m, y_m, z_m)
    return np.array(ik_closest_tcp(T, near).q)


def test_it_follows_a_move_and_holds_at_the_end(arm):
    sim, robot, link, gripper = arm
    q1 = np.array(HOME_Q_RAD) + np.array([0.3, -0.2, 0.2, 0.1, 0.2, 0.5])
    move = quintic(HOME_Q_RAD, q1, duration_s=1.0).then_gripper("close", dwell_s=0.2)
    t0 = sim.time_s
    run = ServoExecutor(link, gripper).run(move)
    report = run.report
    assert report.status is ExecutionStatus.COMPLETED
    assert report.steps == 600 + 150  # 1.2 s of targets, then the 0.3 s hold, at 2 ms
    assert report.max_tracking_error_rad < 0.02  # at most one physics step behind
    assert np.max(np.abs(robot.arm_q_rad() - q1)) < 1e-3
    assert gripper.sent == ["close"] and report.gripper_events_done == 1
    assert sim.time_s - t0 == pytest.approx(1.5, abs=1 / 240)  # physics kept the 2 ms clock
    assert len(run.period_wall_s) == report.steps - 1


def test_it_never_jumps_to_a_trajectory(arm):
    sim, _robot, link, gripper = arm
    start = np.array(HOME_Q_RAD)
    start[1] += 0.02
    steps = sim.steps
    report = ServoExecutor(link, gripper).execute(quintic(start, start + 0.1, duration_s=1.0))
    assert report.status is ExecutionStatus.REFUSED and report.status.is_fault
    assert "shoulder_lift_joint" in report.detail and report.steps == 0
    assert sim.steps == steps  # nothing moved, not even the physics


def test_a_blocked_arm_stops_at_once_and_the_gripper_stays_as_it_was(arm):
    _sim, robot, link, gripper = arm
    above = tcp_at(0.45, -0.3, 0.06, HOME_Q_RAD)
    into = tcp_at(0.45, -0.3, -0.12, above)  # 12 cm into the table
    ServoExecutor(link, gripper).run(quintic(HOME_Q_RAD, above, duration_s=2.0))
    gripper.send("close")
    sent = list(gripper.sent)
    push = quintic(above, into, duration_s=1.5).then_gripper("open", dwell_s=0.5)
    report = ServoExecutor(link, gripper).execute(push)
    assert report.status is ExecutionStatus.PROTECTIVE_STOP  # the joints' torque saturated
    assert "protective stop" in report.detail
    assert report.duration_s < push.duration_s  # stopped before the end
    assert gripper.sent == sent and robot.gripper_command == "close"  # not opened
    q_stop = robot.arm_q_rad()
    for _ in range(100):  # the arm holds where it stopped; no target is obeyed
        link.wait_period(link.start_period())
    assert np.max(np.abs(robot.arm_q_rad() - q_stop)) < 0.01
    assert not link.servo_j(above, time_s=0.002, lookahead_s=0.1, gain=300)


def test_an_arm_left_behind_its_targets_is_a_following_error(arm):
    """With the controller's protective stop slow to come, the monitor stops the arm."""
    sim, robot, _, gripper = arm
    link = PybulletRobotLink(sim, robot, protective_stop_hold_s=10.0)
    above = tcp_at(0.45, -0.3, 0.06, HOME_Q_RAD)
    into = tcp_at(0.45, -0.3, -0.12, above)
    ServoExecutor(link, gripper).run(quintic(HOME_Q_RAD, above, duration_s=2.0))
    report = ServoExecutor(link, gripper).execute(quintic(above, into, duration_s=1.5))
    assert report.status is ExecutionStatus.FOLLOWING_ERROR
    assert "off the commanded path (limit 0.05 rad)" in report.detail
    assert report.duration_s < 1.5 + 0.3


def test_a_lost_link_stops_the_run(arm):
    _sim, _robot, link, gripper = arm
    q1 = np.array(HOME_Q_RAD) + 0.4
    move = quintic(HOME_Q_RAD, q1, duration_s=2.0).then_gripper("close", dwell_s=0.1)

    def unplug(fraction: float) -> None:
        if fraction > 0.3:
            link.disconnect()

    report = ServoExecutor(link, gripper).execute(move, on_progress=unplug)
    assert report.status is ExecutionStatus.DISCONNECTED
    assert "link to the robot controller is down" in report.detail
    assert 0.3 * 2.4 < report.duration_s < 0.5 * 2.4
    assert gripper.sent == []


def test_the_same_trajectory_sends_the_same_targets():
    finals = []
    for _ in range(2):
        with QuietStdout():
            sim = Simulation(connect(), SimConfig())
        try:
            robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
            link = PybulletRobotLink(sim, robot)
            q1 = np.array(HOME_Q_RAD) + np.array([0.5, -0.3, 0.3, 0.2, 0.1, 0.4])
            ServoExecutor(link, SimGripperLink(robot)).run(quintic(HOME_Q_RAD, q1,
                                                                   duration_s=1.0))
            finals.append(robot.arm_q_rad())
        finally:
            sim.close()
    np.testing.assert_array_equal(finals[0], finals[1])


@pytest.mark.slow
def test_c211_ends_tidy_through_the_hardware_servo_loop():
    """The same loop, pre-flight and monitoring as on the robot, on the pybullet arm."""
    links = []

    def servo(sim, robot):
        links.append(PybulletRobotLink(sim, robot))
        return ServoExecutor(links[-1], SimGripperLink(robot))

    with QuietStdout():
        result = rollout(builtin_scene("C211"), make_executor=servo)
    assert result.status is RolloutStatus.TIDY, result.reason
    assert all(a.status is ActionStatus.SUCCEEDED for a in result.actions)
    assert len(result.preflight_s) == len(result.actions)  # every trajectory checked
    assert all(a.execution.steps > 0 for a in result.actions)
    assert result.max_tracking_error_rad < 0.02
