"""``RobotLink`` over RTDE with ur-rtde: the real UR5e (or URSim) at 500 Hz, no ROS.

``RTDEControlInterface`` uploads ur-rtde's control script to the controller and takes
``servoJ`` targets; ``RTDEReceiveInterface`` streams the measured joints and the safety
flags. ``initPeriod``/``waitPeriod`` keep the 2 ms period (ur-rtde sleeps and spins to the
period's end). A call that fails because the link dropped reads as a disconnect: the
servo loop then stops. ur-rtde is imported when a link is opened, never at import.
"""

from __future__ import annotations

import contextlib

import numpy as np
from numpy.typing import ArrayLike

from desk_tamp.errors import DeskTampError
from desk_tamp.execution.robot_link import LinkState
from desk_tamp.robot.ur5e import CONTROLLER_PERIOD_S, as_joint_vector


class RobotConnectionError(DeskTampError):
    """The controller could not be reached (or refused ur-rtde's control script)."""


class RtdeRobotLink:
    """:class:`~desk_tamp.execution.robot_link.RobotLink` on a UR controller at ``host``."""

    def __init__(self, host: str, *, period_s: float = CONTROLLER_PERIOD_S) -> None:
        try:
            import rtde_control
            import rtde_receive
        except ImportError as err:
            raise RobotConnectionError(
                "ur-rtde is not installed; install the extra: pip install '.[hardware]'"
            ) from err
        frequency_hz = 1.0 / period_s
        try:
            self._receive = rtde_receive.RTDEReceiveInterface(host, frequency_hz)
            self._control = rtde_control.RTDEControlInterface(host, frequency_hz)
        except RuntimeError as err:
            raise RobotConnectionError(f"cannot connect to the robot at {host!r}: {err}") from err
        self.host = host
        self._period_s = float(period_s)
        self._last_q = np.zeros(6)

    @property
    def period_s(self) -> float:
        """The controller period (s)."""
        return self._period_s

    def start_period(self) -> object:
        """ur-rtde's ``initPeriod``."""
        return self._control.initPeriod()

    def wait_period(self, token: object) -> None:
        """ur-rtde's ``waitPeriod``."""
        self._control.waitPeriod(token)

    def read(self) -> LinkState:
        """Actual joints, the stop flags and whether the control script runs."""
        try:
            connected = self._receive.isConnected() and self._control.isConnected()
            q = np.asarray(self._receive.getActualQ(), dtype=np.float64)
            self._last_q = q
            return LinkState(q, connected=connected,
                             protective_stop=self._receive.isProtectiveStopped(),
                             emergency_stop=self._receive.isEmergencyStopped(),
                             program_running=self._control.isProgramRunning())
        except RuntimeError:
            return LinkState(self._last_q, connected=False)

    def servo_j(self, q_rad: ArrayLike, *, time_s: float, lookahead_s: float,
                gain: float) -> bool:
        """One ``servoJ`` (speed and acceleration are unused by servoJ)."""
        q = [float(v) for v in as_joint_vector(q_rad)]
        try:
            return bool(self._control.servoJ(q, 0.0, 0.0, float(time_s), float(lookahead_s),
                                             float(gain)))
        except RuntimeError:
            return False

    def servo_stop(self) -> None:
        """ur-rtde's ``servoStop`` (decelerates at its default 10 rad/s²)."""
        self._control.servoStop()

    def stop_script(self) -> None:
        """ur-rtde's ``stopScript``."""
        self._control.stopScript()

    def close(self) -> None:
        """Stop the control script and disconnect both interfaces."""
        for call in (self._control.stopScript, self._control.disconnect,
                     self._receive.disconnect):
            with contextlib.suppress(RuntimeError):
                call()
