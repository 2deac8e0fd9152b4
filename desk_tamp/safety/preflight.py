"""The pre-flight check: every servo target of a trajectory, before anything moves.

:meth:`Preflight.check` resamples the trajectory on the controller's clock
(:func:`desk_tamp.motion.sampling.servo_stream`, the very targets a servo loop sends)
and refuses it at the first of:

1. ``speed``: the speed scaling above what the setup is cleared for
   (:attr:`Workspace.max_speed_fraction`);
2. ``start``: the first target more than ``start_tolerance_rad`` from the arm's actual
   joint positions on any joint (the arm must never jump to a trajectory);
3. ``position``: a target outside the joint position limits;
4. ``velocity``: a joint faster than the speed-scaled limit ``f * velocity_max`` —
   the interpolated velocity at the target and the finite difference between targets;
5. ``acceleration``: the second difference of the targets above ``f² * acceleration_max``;
6. ``workspace``: the TCP or a fingertip outside the workspace box (its contact floor
   applies while a straight move, where contacts are planned, is under way);
7. ``self-collision``: two non-adjacent links of the arm or gripper in contact.

The two geometric checks pose the arm only where a bound says a target could fail
(:mod:`desk_tamp.safety.sweep`: windows of targets whose clearance at the middle one
exceeds how far the links can move within the window are cleared whole), and refuse at
the same target, for the same point or link pair, as testing every target would.

Limits are compared with a relative tolerance of :data:`LIMIT_REL_TOL` (float noise;
TOPP-RA plans at 0.95 of them). A refusal is one :class:`Violation` naming the check,
the target index and time, the joint or point, the value and the limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.collision.robot_geometry import CHAIN_FRAMES
from desk_tamp.errors import InputError
from desk_tamp.motion.sampling import ServoStream, servo_stream
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.robot.ur5e import (
    ARM_JOINT_NAMES,
    CONTROLLER_PERIOD_S,
    JointLimits,
    as_joint_vector,
)
from desk_tamp.safety.self_collision import SelfCollisionChecker
from desk_tamp.safety.sweep import joint_reach_m, refine_windows
from desk_tamp.safety.workspace import TOOL_POINTS, Workspace, tool_points_m

START_TOLERANCE_RAD = 0.01
"""The first target may be at most this far from the actual joint positions (rad; issue 18)."""
LIMIT_REL_TOL = 1e-6
"""Relative tolerance on the joint limits (float noise only)."""


class Check(StrEnum):
    """The pre-flight checks, in the order they are made."""

    SPEED = "speed"
    START = "start"
    POSITION = "position"
    VELOCITY = "velocity"
    ACCELERATION = "acceleration"
    WORKSPACE = "workspace"
    SELF_COLLISION = "self-collision"


class PreflightStatus(StrEnum):
    """How a pre-flight check ended."""

    PASSED = "passed"
    REFUSED = "refused"


@dataclass(frozen=True)
class Violation:
    """Why a trajectory was refused: which check, where, and by how much.

    ``sample`` is the servo target index (time ``time_s`` on the trajectory clock),
    ``subject`` the joint, point or link pair, ``value``/``limit`` in ``unit``
    (for the workspace: the signed clearance, negative outside); ``detail`` the box.
    """

    check: Check
    sample: int
    time_s: float
    subject: str
    value: float
    limit: float
    unit: str
    detail: str = ""

    def message(self) -> str:
        """One line for the user."""
        where = f"sample {self.sample} (t = {self.time_s:.3f} s)"
        if self.check is Check.SPEED:
            return (f"speed scaling {self.value:g} exceeds this setup's max_speed_fraction "
                    f"{self.limit:g} (raise it in the workspace file once the setup is proven)")
        if self.check is Check.SELF_COLLISION:
            return f"{where}: self-collision between {self.subject}"
        if self.check is Check.WORKSPACE:
            return (f"{where}: {self.subject} is {-self.value * 1000:.1f} mm outside the "
                    f"workspace box ({self.detail})")
        if self.check is Check.START:
            return (f"{where}: {self.subject} starts {self.value:.4f} rad from the arm's actual "
                    f"position (limit {self.limit} rad); the arm does not jump")
        return (f"{where}: {self.subject} {self.check.value} {abs(self.value):.4f} {self.unit} "
                f"exceeds the limit {self.limit:.4f} {self.unit}")


@dataclass(frozen=True)
class PreflightReport:
    """The outcome: PASSED, or REFUSED with the violation; ``samples`` checked, ``time_s``."""

    status: PreflightStatus
    violation: Violation | None
    samples: int
    time_s: float

    @property
    def passed(self) -> bool:
        """True when nothing was refused."""
        return self.status is PreflightStatus.PASSED

    def message(self) -> str:
        """``pre-flight passed …`` or ``pre-flight refused: …`` (one line)."""
        if self.violation is None:
            return f"pre-flight passed: {self.samples} samples in {1000 * self.time_s:.1f} ms"
        return f"pre-flight refused: {self.violation.message()}"


class PreflightRefusedError(InputError):
    """A trajectory failed the pre-flight check; nothing was sent (the CLI exits 2)."""

    def __init__(self, report: PreflightReport) -> None:
        assert report.violation is not None
        super().__init__("pre-flight", f"refused: {report.violation.message()}")
        self.report = report


@dataclass(frozen=True, eq=False)
class Preflight:
    """The check's settings: joint limits, speed scaling ``speed_fraction`` (0 < f <= 1),
    the workspace box, the start tolerance (rad) and the servo period (s)."""

    limits: JointLimits
    speed_fraction: float
    workspace: Workspace
    start_tolerance_rad: float = START_TOLERANCE_RAD
    period_s: float = CONTROLLER_PERIOD_S

    def __post_init__(self) -> None:
        if not 0.0 < self.speed_fraction <= 1.0:
            raise InputError("speed_fraction", f"{self.speed_fraction}; valid: 0 < f <= 1")
        checker = SelfCollisionChecker()
        object.__setattr__(self, "_self_collision", checker)
        tool0 = len(CHAIN_FRAMES) - 1
        object.__setattr__(self, "_tool_reach", np.stack([
            joint_reach_m(checker.chain.F_fixed, tool0, np.array([p])) for _, p in TOOL_POINTS]))

    def check(self, trajectory: Trajectory, *, q_actual_rad: ArrayLike) -> PreflightReport:
        """Check ``trajectory`` for an arm now at ``q_actual_rad`` (rad); see the module."""
        start = time.perf_counter()
        q_actual = as_joint_vector(q_actual_rad, field="q_actual_rad")
        stream = servo_stream(trajectory, q_hold_rad=q_actual, period_s=self.period_s)
        violation = self._speed() or self._start(stream, q_actual) or self._joints(stream)
        violation = violation or self._workspace(stream) or self._self(stream)
        status = PreflightStatus.PASSED if violation is None else PreflightStatus.REFUSED
        return PreflightReport(status, violation, len(stream.q_rad), time.perf_counter() - start)

    def require(self, trajectory: Trajectory, *, q_actual_rad: ArrayLike) -> PreflightReport:
        """:meth:`check`, raising :class:`PreflightRefusedError` on a refusal."""
        report = self.check(trajectory, q_actual_rad=q_actual_rad)
        if not report.passed:
            raise PreflightRefusedError(report)
        return report

    def speed_check(self) -> PreflightReport | None:
        """The speed-scaling check alone (a refusal report), before anything is planned."""
        violation = self._speed()
        if violation is None:
            return None
        return PreflightReport(PreflightStatus.REFUSED, violation, 0, 0.0)

    def _speed(self) -> Violation | None:
        cleared = self.workspace.max_speed_fraction
        if self.speed_fraction > cleared * (1 + LIMIT_REL_TOL):
            return Violation(Check.SPEED, 0, 0.0, "speed", self.speed_fraction, cleared, "")
        return None

    def _start(self, stream: ServoStream, q_actual: NDArray[np.float64]) -> Violation | None:
        error = np.abs(stream.q_rad[0] - q_actual)
        j = int(np.argmax(error))
        if error[j] > self.start_tolerance_rad:
            return Violation(Check.START, 0, 0.0, ARM_JOINT_NAMES[j], float(error[j]),
                             self.start_tolerance_rad, "rad")
        return None

    def _joints(self, stream: ServoStream) -> Violation | None:
        q, T, f = stream.q_rad, stream.period_s, self.speed_fraction
        lim = self.limits
        below, above = q < lim.position_min, q > lim.position_max
        out = below | above
        if np.any(out):
            k, j = _first(out)
            bound = lim.position_min[j] if below[k, j] else lim.position_max[j]
            return self._joint_violation(Check.POSITION, k, j, q[k, j], bound, "rad", stream)
        v_max = f * lim.velocity_max * (1 + LIMIT_REL_TOL)
        velocity = np.abs(stream.qd_rad_s)
        velocity[1:] = np.maximum(velocity[1:], np.abs(np.diff(q, axis=0)) / T)
        if np.any(velocity > v_max):
            k, j = _first(velocity > v_max)
            return self._joint_violation(Check.VELOCITY, k, j, velocity[k, j],
                                         f * lim.velocity_max[j], "rad/s", stream)
        a_max = f * f * lim.acceleration_max * (1 + LIMIT_REL_TOL)
        acceleration = np.abs(np.diff(q, n=2, axis=0)) / (T * T)
        if np.any(acceleration > a_max):
            k, j = _first(acceleration > a_max)
            return self._joint_violation(Check.ACCELERATION, k + 1, j, acceleration[k, j],
                                         f * f * lim.acceleration_max[j], "rad/s²", stream)
        return None

    def _joint_violation(self, check: Check, k: int, j: int, value: float, limit: float,
                         unit: str, stream: ServoStream) -> Violation:
        return Violation(check, k, k * stream.period_s, ARM_JOINT_NAMES[j], float(value),
                         float(limit), unit)

    def _workspace(self, stream: ServoStream) -> Violation | None:
        """The first (target, point) outside the box, swept (:mod:`desk_tamp.safety.sweep`)."""
        chain, q = self._self_collision.chain, stream.q_rad
        free = np.concatenate([[0], np.cumsum(~stream.contact)])

        def clearance_at(anchor: NDArray[np.intp], lo: NDArray[np.intp], hi: NDArray[np.intp],
                         window: NDArray[np.intp], point: NDArray[np.intp]
                         ) -> NDArray[np.float64]:
            points = tool_points_m(chain.frames_many(q[anchor]))[window, point]
            all_contact = free[hi] == free[lo]  # else the higher floor holds somewhere in it
            return self.workspace.clearance_m(points, contact=all_contact[window])

        k_out, _ = refine_windows(q, self._tool_reach, clearance_at)
        if len(k_out) == 0:
            return None
        k = int(k_out[0])
        points = tool_points_m(chain.frames_many(q[k:k + 1]))[0]
        clearance = self.workspace.clearance_m(points, contact=bool(stream.contact[k]))
        p = int(np.argmax(clearance < 0.0))
        ws = self.workspace
        box = (f"min {list(ws.min_xyz_m)}, max {list(ws.max_xyz_m)}, contact floor "
               f"{ws.contact_floor_z_m} m" if stream.contact[k] else
               f"min {list(ws.min_xyz_m)}, max {list(ws.max_xyz_m)} m")
        xyz = ", ".join(f"{v:.3f}" for v in points[p])
        return Violation(Check.WORKSPACE, k, k * stream.period_s,
                         f"{TOOL_POINTS[p][0]} at ({xyz}) m", float(clearance[p]), 0.0, "m", box)

    def _self(self, stream: ServoStream) -> Violation | None:
        hit = self._self_collision.first_collision(stream.q_rad)
        if hit is None:
            return None
        return Violation(Check.SELF_COLLISION, hit.index, hit.index * stream.period_s,
                         f"{hit.link_a} and {hit.link_b}", 0.0, 0.0, "m")


def _first(mask: NDArray[np.bool_]) -> tuple[int, int]:
    """(row, column) of the first True in row-major order."""
    k, j = np.unravel_index(int(np.argmax(mask)), mask.shape)
    return int(k), int(j)
