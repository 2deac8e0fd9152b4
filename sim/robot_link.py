"""The simulated UR5e as a ``RobotLink``: the hardware servo loop, run against pybullet.

:class:`PybulletRobotLink` keeps the controller's own clock: every ``wait_period``
advances it one period (2 ms) and steps the physics (1/240 s, the same steps, joint
servo and gains as :class:`~desk_tamp.sim.executor.PybulletExecutor`) up to it. Like the
controller's interpolator it turns the 2 ms targets into a reference: piecewise linear
between the targets, each due one period after it was sent, with that slope as the
velocity feed-forward, commanded at the start of each physics step. servoJ's lookahead
and gain are not modelled (the sim's servo stands in for the controller's).

The controller's stops are modelled from what the physics shows: a *protective stop*
when a joint's motor torque sits at its rating (:data:`JOINT_EFFORT_MAX_NM`, the arm
pushing against something it cannot move) for :data:`PROTECTIVE_STOP_HOLD_S`; after a
stop the arm holds where it is and no target is obeyed. :meth:`PybulletRobotLink.disconnect`
drops the link as a pulled cable would. With ``realtime`` each period also waits for the
wall clock (:func:`pace_until`; for the jitter benchmark), and the wall and CPU time of
each physics step are recorded (:attr:`PybulletRobotLink.step_wall_s`,
:attr:`PybulletRobotLink.step_cpu_s`); without it the loop runs as fast as the physics.
The physics itself never depends on the wall clock.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.execution.robot_link import LinkState
from desk_tamp.robot.ur5e import CONTROLLER_PERIOD_S, JOINT_EFFORT_MAX_NM, as_joint_vector
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.simulation import Simulation

PROTECTIVE_STOP_HOLD_S = 0.02
"""A joint's torque at its rating this long (s; 5 physics steps) trips the protective
stop: long enough to ride out one contact impulse, short enough to stop a jammed arm
within a few controller periods."""
_HISTORY = 6  # targets kept: a physics step may start up to ~2 periods back
_EPS_S = 1e-9
_SPIN_S = 0.0005  # the last half millisecond of a wait spins instead of sleeping


def pace_until(deadline_s: float) -> None:
    """Wait until ``time.perf_counter()`` reaches ``deadline_s`` (s): sleep, then spin the
    last :data:`_SPIN_S` (a sleep wakes up late by up to tens of microseconds)."""
    while (left := deadline_s - time.perf_counter()) > 0.0:
        if left > _SPIN_S:
            time.sleep(left - _SPIN_S)


class PybulletRobotLink:
    """:class:`~desk_tamp.execution.robot_link.RobotLink` on a :class:`SimRobot` (module)."""

    def __init__(self, sim: Simulation, robot: SimRobot, *,
                 period_s: float = CONTROLLER_PERIOD_S, realtime: bool = False,
                 protective_stop_hold_s: float = PROTECTIVE_STOP_HOLD_S) -> None:
        self.sim, self.robot = sim, robot
        self.protective_stop_hold_s = float(protective_stop_hold_s)
        self._period_s = float(period_s)
        self.realtime = realtime
        self._origin_s = sim.time_s
        self._ticks = 0
        self._targets: deque[tuple[float, NDArray[np.float64]]] = deque(maxlen=_HISTORY)
        self._hold(robot.arm_q_rad())
        self._connected = True
        self._running = True
        self._protective = False
        self._saturated_s = 0.0
        self._limit_nm = np.asarray(JOINT_EFFORT_MAX_NM)
        #: With ``realtime``: each physics step's wall time and CPU time (s), in order.
        self.step_wall_s: list[float] = []
        self.step_cpu_s: list[float] = []

    @property
    def period_s(self) -> float:
        """The controller period (s)."""
        return self._period_s

    def _now_s(self) -> float:
        return self._origin_s + self._ticks * self._period_s

    def _hold(self, q_rad: NDArray[np.float64]) -> None:
        self._targets.clear()
        self._targets.append((self._now_s(), np.array(q_rad, dtype=np.float64)))

    def start_period(self) -> object:
        """The period's wall-clock start (s, ``time.perf_counter``)."""
        return time.perf_counter()

    def wait_period(self, token: object) -> None:
        """Advance the controller clock one period, step the physics up to it, and (with
        ``realtime``) wait until the period's wall-clock end."""
        self._ticks += 1
        dt = self.sim.dt_s
        while self.sim.time_s + dt <= self._now_s() + _EPS_S:
            q_ref, qd_ref = self._reference(self.sim.time_s)
            self.robot.command_arm(q_rad=q_ref, qd_rad_s=qd_ref)
            if self.realtime:
                wall, cpu = time.perf_counter(), time.thread_time()
                self.sim.step(1)
                self.step_wall_s.append(time.perf_counter() - wall)
                self.step_cpu_s.append(time.thread_time() - cpu)
            else:
                self.sim.step(1)
            self._watch_torque(dt)
        if self.realtime:
            pace_until(float(token) + self._period_s)  # type: ignore[arg-type]

    def read(self) -> LinkState:
        """The simulated joints and the modelled controller flags."""
        return LinkState(self.robot.arm_q_rad(), connected=self._connected,
                         protective_stop=self._protective, program_running=self._running)

    def servo_j(self, q_rad: ArrayLike, *, time_s: float, lookahead_s: float,
                gain: float) -> bool:
        """Take ``q_rad`` (rad) as the target due ``time_s`` (s) from now; False if stopped."""
        if not (self._connected and self._running) or self._protective:
            return False
        q = as_joint_vector(q_rad)
        self._targets.append((self._now_s() + float(time_s), np.array(q)))
        return True

    def servo_stop(self) -> None:
        """Hold the arm where it is."""
        self._hold(self.robot.arm_q_rad())

    def stop_script(self) -> None:
        """Hold the arm where it is and obey no more targets."""
        self._hold(self.robot.arm_q_rad())
        self._running = False

    def disconnect(self) -> None:
        """Drop the link (as a pulled cable would): the arm holds, nothing is obeyed."""
        self._hold(self.robot.arm_q_rad())
        self._connected = False

    def _reference(self, t_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The interpolated target (rad) and its slope (rad/s) at sim time ``t_s``."""
        times = [t for t, _ in self._targets]
        qs = [q for _, q in self._targets]
        if t_s >= times[-1] - _EPS_S or len(times) == 1:
            return qs[-1], np.zeros_like(qs[-1])
        if t_s <= times[0]:
            return qs[0], np.zeros_like(qs[0])
        i = int(np.searchsorted(times, t_s, side="right")) - 1
        span = times[i + 1] - times[i]
        slope = (qs[i + 1] - qs[i]) / span
        return qs[i] + (t_s - times[i]) * slope, slope

    def _watch_torque(self, dt: float) -> None:
        """Trip the protective stop when a joint's torque stays at its rating."""
        states = self.sim.bc.getJointStates(self.robot.body_id, self.robot.arm_joint_indices)
        torque = np.abs([s[3] for s in states])
        saturated = bool(np.any(torque >= self._limit_nm * (1.0 - 1e-6)))
        self._saturated_s = self._saturated_s + dt if saturated else 0.0
        if self._saturated_s >= self.protective_stop_hold_s - _EPS_S and not self._protective:
            self._protective = True
            self._hold(self.robot.arm_q_rad())


class SimGripperLink:
    """:class:`~desk_tamp.execution.robot_link.GripperLink` on the simulated soft gripper."""

    def __init__(self, robot: SimRobot) -> None:
        self.robot = robot
        self.sent: list[str] = []

    def send(self, command: str) -> None:
        """Pressurise the simulated fingers at once (their dynamics are the sim's)."""
        self.robot.grip(command)
        self.sent.append(command)

    def fault(self) -> str:
        """Never: the simulated valve always switches."""
        return ""
