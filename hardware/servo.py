"""The servo loop: stream a timed trajectory to an arm at the controller's rate, watching it.

:class:`ServoExecutor` is the hardware side of the core ``Executor`` seam. Each period k
(``link.period_s``, 2 ms on the UR5e) it

1. reads the arm (``link.read``): a lost link, a protective or emergency stop, or a
   stopped control script stops the run at once;
2. compares the measured joints with the targets of the last ``lookahead_s``: servoJ
   smooths its target over that lookahead, so the arm may trail the newest target by up
   to that long, but if it is further than ``max_following_error_rad`` (any joint) from
   every one of them it is blocked or off its path, and the run stops;
3. fires every gripper event whose tick has come (``GripperLink.send`` queues it; the
   serial write happens off this loop), and stops on a gripper fault;
4. sends target k + 1 (``link.servo_j``, to be reached one period later), then waits for
   the period's end (``link.wait_period``).

The targets are :func:`desk_tamp.motion.sampling.servo_stream`, the very samples the
pre-flight check passed. Nothing is sent unless the first target is within the
pre-flight's start tolerance of the measured joints (the arm never jumps). After the
trajectory the final target is held for ``settle_s``, then ``servo_stop``. A stop on a
fault is ``servo_stop`` then ``stop_script``; the gripper is left as it is (it is not
opened over the desk). The trajectory clock advances one period per tick whatever the
wall clock does, so the same trajectory sends the same targets; the wall time of each
period is recorded (:attr:`ServoRun.period_wall_s`) for the jitter figures.
"""

from __future__ import annotations

import contextlib
import gc
import math
import time
from dataclasses import dataclass, field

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
from desk_tamp.execution.loop import MAX_TRACKING_ERROR_RAD
from desk_tamp.execution.robot_link import GripperLink, LinkState, RobotLink
from desk_tamp.motion.sampling import servo_stream
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.robot.ur5e import ARM_JOINT_NAMES
from desk_tamp.safety.preflight import START_TOLERANCE_RAD

SERVO_LOOKAHEAD_S = 0.1
"""servoJ lookahead time (s): ur-rtde's servoJ example value (valid 0.03-0.2 s)."""
SERVO_GAIN = 300.0
"""servoJ proportional gain: ur-rtde's servoJ example value (valid 100-2000)."""


@dataclass(frozen=True)
class ServoParams:
    """Servo loop settings: servoJ's ``lookahead_s`` (s) and ``gain``; the following-error
    limit (rad, any joint); the hold after the trajectory (s)."""

    lookahead_s: float = SERVO_LOOKAHEAD_S
    gain: float = SERVO_GAIN
    max_following_error_rad: float = MAX_TRACKING_ERROR_RAD
    settle_s: float = DEFAULT_SETTLE_S

    def __post_init__(self) -> None:
        if not 0.03 <= self.lookahead_s <= 0.2:
            raise InputError("lookahead_s", f"{self.lookahead_s}; valid: 0.03 to 0.2 s")
        if not 100.0 <= self.gain <= 2000.0:
            raise InputError("gain", f"{self.gain}; valid: 100 to 2000")
        if not self.max_following_error_rad > 0.0:
            raise InputError("max_following_error_rad", "valid: > 0 rad")
        if not (math.isfinite(self.settle_s) and self.settle_s >= 0.0):
            raise InputError("settle_s", f"{self.settle_s}; valid: a finite time >= 0 s")


@dataclass(frozen=True)
class ServoRun:
    """One streamed trajectory: the report; ``start_wall_s`` the ``time.perf_counter()`` of
    the first period's start and ``period_wall_s`` the wall time (s) of each period."""

    report: ExecutionReport
    start_wall_s: float
    period_wall_s: NDArray[np.float64] = field(repr=False)

    def tick_wall_s(self, tick: int) -> float:
        """When (``time.perf_counter()``) period ``tick`` started."""
        return self.start_wall_s + float(np.sum(self.period_wall_s[:tick]))


class ServoExecutor:
    """:class:`~desk_tamp.execution.executor.Executor` streaming to a :class:`RobotLink`."""

    def __init__(self, link: RobotLink, gripper: GripperLink, *,
                 params: ServoParams | None = None) -> None:
        self.link = link
        self.gripper = gripper
        self.params = params or ServoParams()

    def joint_positions_rad(self) -> NDArray[np.float64]:
        """The arm's measured joint positions (rad)."""
        return np.array(self.link.read().q_rad)

    def release_and_settle(self, settle_s: float) -> float:
        """Open the gripper where the arm is and hold ``settle_s`` (s) on the servo clock."""
        hold = Trajectory.empty().then_gripper("open", dwell_s=settle_s)
        return self.execute(hold).duration_s

    def execute(self, trajectory: Trajectory, *,
                on_progress: ProgressCallback | None = None) -> ExecutionReport:
        """Stream ``trajectory`` (module docstring); the report of :meth:`run`."""
        return self.run(trajectory, on_progress=on_progress).report

    def run(self, trajectory: Trajectory, *,
            on_progress: ProgressCallback | None = None) -> ServoRun:
        """Stream ``trajectory`` and return the report with each period's wall time."""
        T = self.link.period_s
        state = self.link.read()
        if state.fault():
            return self._refused(ExecutionStatus.DISCONNECTED
                                 if not state.connected else ExecutionStatus.PROTECTIVE_STOP,
                                 f"not started: {state.fault()}")
        stream = servo_stream(trajectory, q_hold_rad=state.q_rad, period_s=T)
        offset = np.abs(stream.q_rad[0] - state.q_rad)
        if offset.max() > START_TOLERANCE_RAD:
            j = int(np.argmax(offset))
            return self._refused(ExecutionStatus.REFUSED,
                                 f"not started: {ARM_JOINT_NAMES[j]} is {offset[j]:.4f} rad from "
                                 f"the first target (limit {START_TOLERANCE_RAD} rad)")
        ticks = stream.ticks + math.ceil(self.params.settle_s / T - 1e-9)
        q_cmd = stream.q_rad[np.minimum(np.arange(ticks + 1), stream.ticks)]
        window = max(1, math.ceil(self.params.lookahead_s / T))
        errors = np.zeros((ticks, q_cmd.shape[1]))
        periods = np.zeros(ticks)
        events = list(stream.gripper_ticks)
        next_event, next_report_s = 0, 0.0
        status, detail, done = ExecutionStatus.COMPLETED, "", ticks
        gc_was_enabled = gc.isenabled()
        gc.disable()  # a collection pause would break the 2 ms period
        wall_start = last = first_start = time.perf_counter()
        try:
            for k in range(ticks):
                token = self.link.start_period()
                now = time.perf_counter()
                periods[k], last = now - last, now
                first_start = now if k == 0 else first_start
                state = self.link.read()
                errors[k] = np.abs(q_cmd[k] - state.q_rad)
                status, detail = self._monitor(state, q_cmd[max(0, k - window):k + 1])
                while status is ExecutionStatus.COMPLETED and next_event < len(events) \
                        and events[next_event][0] <= k:
                    self.gripper.send(events[next_event][1])
                    next_event += 1
                if status is ExecutionStatus.COMPLETED and self.gripper.fault():
                    status, detail = ExecutionStatus.GRIPPER_FAULT, self.gripper.fault()
                if status is ExecutionStatus.COMPLETED and not self.link.servo_j(
                        q_cmd[k + 1], time_s=T, lookahead_s=self.params.lookahead_s,
                        gain=self.params.gain):
                    status, detail = (ExecutionStatus.DISCONNECTED,
                                      "the controller refused the servo target")
                if status is not ExecutionStatus.COMPLETED:
                    done = k + 1
                    self._stop()
                    break
                if on_progress is not None and (k + 1) * T >= next_report_s:
                    on_progress(min(1.0, (k + 1) / ticks))
                    next_report_s = (k + 1) * T + PROGRESS_PERIOD_S
                self.link.wait_period(token)
            else:
                self.link.servo_stop()
        finally:
            if gc_was_enabled:
                gc.enable()
        wall_s = time.perf_counter() - wall_start
        if on_progress is not None and status is ExecutionStatus.COMPLETED:
            on_progress(1.0)
        return ServoRun(self._report(status, detail, errors[:done], done, next_event, wall_s),
                        first_start, periods[1:done])

    def _monitor(self, state: LinkState,
                 recent: NDArray[np.float64]) -> tuple[ExecutionStatus, str]:
        """The period's verdict from the link's state and the recent targets."""
        fault = state.fault()
        if fault:
            kind = (ExecutionStatus.PROTECTIVE_STOP
                    if state.connected and (state.protective_stop or state.emergency_stop)
                    else ExecutionStatus.DISCONNECTED)
            return kind, fault
        following = np.abs(recent - state.q_rad).max(axis=1)
        if following.min() > self.params.max_following_error_rad:
            j = int(np.argmax(np.abs(recent[-1] - state.q_rad)))
            return (ExecutionStatus.FOLLOWING_ERROR,
                    f"{ARM_JOINT_NAMES[j]} is {following.min():.3f} rad off the commanded path "
                    f"(limit {self.params.max_following_error_rad} rad)")
        return ExecutionStatus.COMPLETED, ""

    def _stop(self) -> None:
        """Stop at once: end servoing, then the control script (errors of a dead link ignored)."""
        for stop in (self.link.servo_stop, self.link.stop_script):
            with contextlib.suppress(RuntimeError, OSError):
                stop()

    def _refused(self, status: ExecutionStatus, detail: str) -> ServoRun:
        return ServoRun(self._report(status, detail, np.zeros((0, len(ARM_JOINT_NAMES))), 0, 0,
                                     0.0), time.perf_counter(), np.zeros(0))

    def _report(self, status: ExecutionStatus, detail: str, errors: NDArray[np.float64],
                done: int, events: int, wall_s: float) -> ExecutionReport:
        T = self.link.period_s
        worst = float(errors.max()) if done else 0.0
        line = (f"{status.value}: {done} periods ({done * T:.3f} s, {wall_s:.2f} s wall), "
                f"max tracking error {worst:.4f} rad" + (f"; {detail}" if detail else ""))
        return ExecutionReport(
            status=status, duration_s=done * T, wall_s=wall_s, steps=done,
            max_tracking_error_rad=worst,
            rms_tracking_error_rad=float(np.sqrt(np.mean(errors**2))) if done else 0.0,
            max_error_per_joint_rad=tuple(float(v) for v in errors.max(axis=0)) if done
            else (0.0,) * len(ARM_JOINT_NAMES),
            gripper_events_done=events, detail=line)
