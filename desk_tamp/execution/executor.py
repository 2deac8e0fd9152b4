"""The ``Executor`` seam: run a timed trajectory on a robot and report what happened.

An :class:`Executor` takes a :class:`~desk_tamp.motion.trajectory.Trajectory` (joint
segments and gripper events on one clock) and returns an :class:`ExecutionReport`.
``desk_tamp.sim`` implements it in pybullet, ``desk_tamp.hardware`` on the UR5e over
RTDE; the closed loop (:mod:`desk_tamp.execution.loop`) uses nothing else.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from desk_tamp.motion.trajectory import Trajectory

ProgressCallback = Callable[[float], None]
PROGRESS_PERIOD_S = 0.1
"""Every executor calls its ProgressCallback at most this often (s of trajectory time),
plus once at the end."""
DEFAULT_SETTLE_S = 0.3
"""After a trajectory the executors hold its final position this long (s) so the arm and
the desk come to rest before the state is read."""


class ExecutionStatus(enum.StrEnum):
    """How an execution ended."""

    COMPLETED = "completed"
    ABORTED_TRACKING = "aborted_tracking"
    """The simulated servo's tracking error passed its abort threshold (the arm holds)."""
    FOLLOWING_ERROR = "following_error"
    """Actual and commanded joints parted by more than the monitor allows; stopped."""
    PROTECTIVE_STOP = "protective_stop"
    """The controller reported a protective or emergency stop."""
    DISCONNECTED = "disconnected"
    """The link to the controller was lost (or its control script stopped)."""
    GRIPPER_FAULT = "gripper_fault"
    """A gripper command failed; the arm was stopped."""
    REFUSED = "refused"
    """Nothing was sent: the trajectory did not start at the arm's actual position."""

    @property
    def is_fault(self) -> bool:
        """True for endings that stop a run at once: no recovery, the gripper left as it is."""
        return self in _FAULTS


_FAULTS = frozenset({ExecutionStatus.FOLLOWING_ERROR, ExecutionStatus.PROTECTIVE_STOP,
                     ExecutionStatus.DISCONNECTED, ExecutionStatus.GRIPPER_FAULT,
                     ExecutionStatus.REFUSED})


@dataclass(frozen=True)
class ExecutionReport:
    """What an execution did. Times in s (``duration_s`` on the sim/robot clock,
    ``wall_s`` real time), errors in rad (``max_error_per_joint_rad`` in
    ARM_JOINT_NAMES order), ``steps`` control steps, ``gripper_events_done`` the number
    of gripper commands issued, ``detail`` a human-readable line."""

    status: ExecutionStatus
    duration_s: float
    wall_s: float
    steps: int
    max_tracking_error_rad: float
    rms_tracking_error_rad: float
    max_error_per_joint_rad: tuple[float, ...]
    gripper_events_done: int
    detail: str = ""


class Executor(Protocol):
    """Runs timed trajectories with their gripper events on a robot (simulated or real)."""

    def execute(
        self, trajectory: Trajectory, *, on_progress: ProgressCallback | None = None
    ) -> ExecutionReport:
        """Execute ``trajectory``; ``on_progress(fraction in [0, 1])`` now and then."""
        ...

    def joint_positions_rad(self) -> NDArray[np.float64]:
        """The arm's measured joint positions (rad, ARM_JOINT_NAMES order)."""
        ...

    def release_and_settle(self, settle_s: float) -> float:
        """Open the gripper where the arm is and hold still ``settle_s`` (s); returns the
        time this took on the executor's clock (s)."""
        ...
