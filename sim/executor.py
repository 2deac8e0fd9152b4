"""The pybullet implementation of the ``Executor`` seam (:mod:`desk_tamp.execution.executor`).

:class:`PybulletExecutor` runs the trajectory at the physics rate. The reference is
the trajectory's cubic Hermite interpolation of its samples' q and qd
(:func:`desk_tamp.motion.sampling.sample_trajectory`); before the first segment, in
gaps between segments and after the end it is the last q, held with zero velocity.
Before each step (from ``t`` to ``t + dt``) the executor issues every gripper
event whose time has come and commands the reference q and qd at ``t``, the step's
*start*: pybullet's motor solves for the joint velocity ``qd_ref + kp (q_ref - q) / dt``,
so the feed-forward carries the joint across the step onto the reference at ``t + dt``
(commanding the end-of-step reference instead makes the joint lead by one step,
``qd dt`` = 0.012 rad at 3 rad/s). After the trajectory it holds the final position for
``settle_s`` so the world comes to rest. Tracking error is ``|q_ref(t + dt) - q|``
measured after each step, over all joints and steps (settle included). If it ever
exceeds ``abort_error_rad`` the run stops there, like a controller's protective stop,
and the arm holds where it is.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import InputError
from desk_tamp.execution.executor import (
    DEFAULT_SETTLE_S,
    PROGRESS_PERIOD_S,
    ExecutionReport,
    ExecutionStatus,
    ProgressCallback,
)
from desk_tamp.motion.sampling import sample_trajectory
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.simulation import Simulation

# 0.2 rad: ~20x the largest error measured on the built-in plans (< 0.01 rad), so only a
# real jam or collision that the servo cannot push through trips it.
DEFAULT_ABORT_ERROR_RAD = 0.2


class PybulletExecutor:
    """:class:`Executor` on a :class:`SimRobot` in a :class:`Simulation` (module docstring)."""

    def __init__(
        self,
        sim: Simulation,
        robot: SimRobot,
        *,
        settle_s: float = DEFAULT_SETTLE_S,
        abort_error_rad: float = DEFAULT_ABORT_ERROR_RAD,
    ) -> None:
        if not np.isfinite(settle_s) or settle_s < 0.0:
            raise InputError("settle_s", f"{settle_s}; valid: a finite time >= 0 s")
        if not abort_error_rad > 0.0:
            raise InputError("abort_error_rad", f"{abort_error_rad}; valid: > 0 rad")
        self.sim = sim
        self.robot = robot
        self.settle_s = float(settle_s)
        self.abort_error_rad = float(abort_error_rad)

    def joint_positions_rad(self) -> NDArray[np.float64]:
        """The simulated arm's joint positions (rad)."""
        return self.robot.arm_q_rad()

    def release_and_settle(self, settle_s: float) -> float:
        """Open the gripper, hold the arm where it is for ``settle_s`` (s, rounded to
        steps); returns the simulated time that took (s)."""
        self.robot.grip("open")
        steps = round(settle_s / self.sim.dt_s)
        q_hold = self.robot.arm_q_rad()
        for _ in range(steps):
            self.robot.command_arm(q_rad=q_hold, qd_rad_s=np.zeros_like(q_hold))
            self.sim.step(1)
        return steps * self.sim.dt_s

    def execute(
        self, trajectory: Trajectory, *, on_progress: ProgressCallback | None = None
    ) -> ExecutionReport:
        """Run ``trajectory`` from the current sim time; see the module docstring."""
        dt = self.sim.dt_s
        total_s = trajectory.duration_s + self.settle_s
        n_steps = int(np.ceil(total_s / dt - 1e-9))
        # Step k runs from k dt to (k + 1) dt: it is commanded the reference at its start
        # and judged against the reference at its end.
        times = np.arange(n_steps + 1) * dt
        q_ref, qd_ref = sample_trajectory(trajectory, times, q_hold_rad=self.robot.arm_q_rad())
        events = list(trajectory.gripper_events)
        errors = np.zeros((n_steps, q_ref.shape[1]))
        next_event, next_report_s = 0, 0.0
        status, done = ExecutionStatus.COMPLETED, n_steps
        wall_start = time.perf_counter()
        for k in range(n_steps):
            t_start = k * dt
            while next_event < len(events) and events[next_event].time_s <= t_start + 1e-9:
                self.robot.grip(events[next_event].command)
                next_event += 1
            self.robot.command_arm(q_rad=q_ref[k], qd_rad_s=qd_ref[k])
            self.sim.step(1)
            errors[k] = np.abs(q_ref[k + 1] - self.robot.arm_q_rad())
            if errors[k].max() > self.abort_error_rad:
                status, done = ExecutionStatus.ABORTED_TRACKING, k + 1
                q_now = self.robot.arm_q_rad()
                self.robot.command_arm(q_rad=q_now, qd_rad_s=np.zeros_like(q_now))
                break
            if on_progress is not None and times[k + 1] >= next_report_s:
                on_progress(min(1.0, times[k + 1] / total_s))
                next_report_s = times[k + 1] + PROGRESS_PERIOD_S
        wall_s = time.perf_counter() - wall_start
        if on_progress is not None and status is ExecutionStatus.COMPLETED:
            on_progress(1.0)
        errors = errors[:done]
        worst = float(errors.max()) if done else 0.0
        detail = (f"{status.value}: {done} steps ({done * dt:.3f} s sim, {wall_s:.2f} s wall), "
                  f"max tracking error {worst:.4f} rad")
        return ExecutionReport(
            status=status,
            duration_s=done * dt,
            wall_s=wall_s,
            steps=done,
            max_tracking_error_rad=worst,
            rms_tracking_error_rad=float(np.sqrt(np.mean(errors**2))) if done else 0.0,
            max_error_per_joint_rad=tuple(float(v) for v in errors.max(axis=0)) if done
            else (0.0,) * q_ref.shape[1],
            gripper_events_done=next_event,
            detail=detail,
        )
