"""The pybullet executor: reference interpolation, tracking a refined plan, progress, abort."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.execution.executor import ExecutionStatus, Executor
from desk_tamp.motion.sampling import sample_trajectory
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.refine.tamp import plan_and_refine
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.sim.executor import DEFAULT_SETTLE_S, PybulletExecutor
from desk_tamp.sim.robot import SimRobot

from .helpers_robot import add_table, chain, ik, joint_move, new_sim, top_down_T

# Bound on the executor's tracking error |q_ref - q| while following a refined plan in a
# world of the robot and a table. Measured on C211 (16.0 s, joint speeds up to 2.98 rad/s):
# 2.1e-4 rad max, 9e-5 rad rms. The bound is 0.005 rad (~2.5 mm at the tcp for the arm's
# ~0.5 m reach): ~25x the measurement, still tight enough that a one-step lag in the
# command (qd dt = 0.012 rad at 3 rad/s) or a lost feed-forward fails it.
TRACKING_BOUND_RAD = 0.005


def test_reference_is_hermite_inside_segments_and_holds_in_gaps() -> None:
    q0, q1 = np.zeros(6), np.linspace(0.1, 0.6, 6)
    trajectory = chain(joint_move(q0, q1, start_s=0.0, duration_s=1.0, samples=11),
                       ("close", 0.5),
                       joint_move(q1, q0, start_s=0.0, duration_s=1.0, samples=11))
    first = trajectory.segments[0]
    q, qd = sample_trajectory(trajectory, first.t_s[:-1], q_hold_rad=np.ones(6))
    np.testing.assert_allclose(q, first.q_rad[:-1], atol=1e-12)  # through the samples
    np.testing.assert_allclose(qd, first.qd_rad_s[:-1], atol=1e-12)
    # Between samples the quintic is matched closely by the cubic Hermite.
    t = np.array([0.25, 0.55])
    s = t[:, None]
    exact = q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * (q1 - q0)
    q, _ = sample_trajectory(trajectory, t, q_hold_rad=np.ones(6))
    np.testing.assert_allclose(q, exact, atol=2e-4)
    q, qd = sample_trajectory(trajectory, np.array([1.2, 5.0]), q_hold_rad=np.ones(6))
    np.testing.assert_allclose(q, [q1, q0], atol=1e-12)  # gap, then after the end
    np.testing.assert_array_equal(qd, 0.0)
    q, _ = sample_trajectory(Trajectory.empty(), np.array([0.0]), q_hold_rad=np.ones(6))
    np.testing.assert_array_equal(q, [np.ones(6)])


@pytest.mark.slow
def test_refined_plan_is_tracked_within_the_bound() -> None:
    scene = builtin_scene("C211")
    result = plan_and_refine(scene)
    trajectory = Trajectory.empty()
    for action in result.actions:
        trajectory = trajectory.then(action.trajectory)
    sim = new_sim()
    try:
        add_table(sim, scene.table)
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
        executor: Executor = PybulletExecutor(sim, robot)
        fractions: list[float] = []
        report = executor.execute(trajectory, on_progress=fractions.append)
    finally:
        sim.close()
    assert report.status is ExecutionStatus.COMPLETED, report.detail
    assert report.max_tracking_error_rad < TRACKING_BOUND_RAD, report.detail
    assert report.rms_tracking_error_rad <= report.max_tracking_error_rad
    assert max(report.max_error_per_joint_rad) == report.max_tracking_error_rad
    assert report.gripper_events_done == len(trajectory.gripper_events)
    expected_s = trajectory.duration_s + DEFAULT_SETTLE_S
    assert report.duration_s == pytest.approx(expected_s, abs=sim.dt_s)
    assert report.steps == round(report.duration_s / sim.dt_s)
    assert report.wall_s > 0.0
    # Progress: monotone, ends at 1, at most ~10 calls per sim second.
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)
    assert len(fractions) <= 10 * report.duration_s + 2


def test_executor_stops_when_the_arm_is_blocked() -> None:
    sim = new_sim()
    try:
        table = builtin_scene("C211").table
        add_table(sim, table)
        q_above = ik(top_down_T(0.5, 0.2, 0.05), HOME_Q_RAD)
        q_deep = ik(top_down_T(0.5, 0.2, table.top_z_m - 0.10), q_above)
        robot = SimRobot.load(sim, q_rad=q_above)
        report = PybulletExecutor(sim, robot, abort_error_rad=0.05).execute(
            chain(joint_move(q_above, q_deep, start_s=0.0, duration_s=1.0)))
    finally:
        sim.close()
    assert report.status is ExecutionStatus.ABORTED_TRACKING, report.detail
    assert report.max_tracking_error_rad > 0.05
    assert report.duration_s < 1.0 + DEFAULT_SETTLE_S
