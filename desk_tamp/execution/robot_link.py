"""The small interface a 500 Hz servo loop drives an arm and a gripper through.

:class:`RobotLink` is what ``desk_tamp.hardware.servo.ServoExecutor`` needs of an arm:
the controller's period clock (``start_period``/``wait_period``, ur-rtde's
``initPeriod``/``waitPeriod``), one joint target per period (``servo_j``, ur-rtde's
``servoJ``), the measured state with the controller's safety flags (``read``), and the
two ways to stop (``servo_stop``, ``stop_script``). ``desk_tamp.hardware.rtde_link``
implements it over RTDE for the real UR5e, ``desk_tamp.sim.robot_link`` on the pybullet
arm. :class:`GripperLink` takes gripper commands without blocking the servo loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.robot.ur5e import as_joint_vector


@dataclass(frozen=True, eq=False)
class LinkState:
    """The arm as the controller reports it now.

    ``q_rad`` (6,) measured joint positions, rad (read-only); ``connected`` whether the
    link to the controller is up; ``protective_stop``/``emergency_stop`` the
    controller's stop flags; ``program_running`` whether the control script that obeys
    servo targets runs.
    """

    q_rad: NDArray[np.float64]
    connected: bool = True
    protective_stop: bool = False
    emergency_stop: bool = False
    program_running: bool = True

    def __post_init__(self) -> None:
        q = np.array(as_joint_vector(self.q_rad, field="q_rad"))
        q.setflags(write=False)
        object.__setattr__(self, "q_rad", q)

    def fault(self) -> str:
        """Why the arm cannot be servoed now ("" when it can)."""
        if not self.connected:
            return "the link to the robot controller is down"
        if self.emergency_stop:
            return "the robot is emergency-stopped"
        if self.protective_stop:
            return "the robot is in a protective stop"
        if not self.program_running:
            return "the robot's control script is not running"
        return ""


class RobotLink(Protocol):
    """An arm driven one servo target per controller period."""

    @property
    def period_s(self) -> float:
        """The controller period (s): 0.002 on a UR e-Series."""
        ...

    def start_period(self) -> object:
        """Mark the start of a period; returns the token :meth:`wait_period` takes."""
        ...

    def wait_period(self, token: object) -> None:
        """Return when the period begun with ``token`` is over."""
        ...

    def read(self) -> LinkState:
        """The measured joints and the controller's flags now."""
        ...

    def servo_j(self, q_rad: ArrayLike, *, time_s: float, lookahead_s: float,
                gain: float) -> bool:
        """Servo towards ``q_rad`` (rad), to be reached in ``time_s``; False if refused."""
        ...

    def servo_stop(self) -> None:
        """Stop servoing: the arm decelerates and holds."""
        ...

    def stop_script(self) -> None:
        """Stop the controller's control script (nothing is obeyed after this)."""
        ...


class GripperLink(Protocol):
    """A gripper taking ``open``/``close``/``relax`` without blocking the caller."""

    def send(self, command: str) -> None:
        """Queue ``command``; it is carried out as soon as the gripper can."""
        ...

    def fault(self) -> str:
        """Why the gripper failed ("" while it works)."""
        ...
