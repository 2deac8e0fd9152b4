"""Cartesian (straight-line TCP) segments: IK along an interpolated pose path.

:func:`plan_cartesian` moves the TCP from ``T_base_tcp_start`` to ``T_base_tcp_goal`` on
a straight line (linear position, slerp orientation), both 4x4 transforms in metres in
the robot base frame. The line is cut into ``n`` equal steps, at most ``step_m`` of
translation and ``step_rad`` of rotation each; at every step the analytic IK solution
closest to the previous one is taken (:func:`desk_tamp.robot.ik_closest_tcp`), starting
from ``q_start``. The result is rejected as:

* NO_IK: some pose has no solution within the joint limits;
* BRANCH_FLIP: some joint moves more than ``max_joint_jump_rad`` between consecutive
  samples (the closest solution jumped to another IK branch, e.g. near a singularity);
* COLLISION: a sample, or a state between two samples at ``resolution_rad``, fails the
  validity callable.

The joint path is what the arm executes (straight joint-space segments between samples),
so the TCP is on the line exactly at the samples and within a few micrometres between
them at the default steps.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from desk_tamp.errors import InputError
from desk_tamp.motion.validity import ValidityFn, check_resolution, first_invalid_state, frozen
from desk_tamp.robot.ik import ik_closest_tcp
from desk_tamp.robot.ur5e import N_JOINTS, JointLimits, as_joint_vector, fk_tcp

# fk_tcp(q_start) must match T_base_tcp_start this closely (m, rad).
_START_TOL_M = 1e-4
_START_TOL_RAD = 1e-3


class CartesianStatus(enum.Enum):
    """Outcome of :func:`plan_cartesian`."""

    SOLVED = "solved"
    """``path_rad`` follows the line from start to goal with no jump or invalid state."""
    NO_IK = "no_ik"
    """A pose on the line has no IK solution within the joint limits."""
    BRANCH_FLIP = "branch_flip"
    """Consecutive IK solutions differ by more than ``max_joint_jump_rad`` in some joint."""
    COLLISION = "collision"
    """A state on the joint path fails the validity callable."""


@dataclass(frozen=True, eq=False)
class CartesianResult:
    """Result of :func:`plan_cartesian`.

    ``path_rad`` is a read-only ``(N, 6)`` array of joint samples (rad): the whole line
    when SOLVED, otherwise the valid prefix before the failure. ``failed_index`` is the
    index of the sample that failed (for COLLISION between samples, the later one) and
    ``failed_fraction`` its position on the line (0 at start, 1 at goal); both None when
    SOLVED. ``n_steps`` is the number of steps the line was cut into.
    """

    status: CartesianStatus
    path_rad: NDArray[np.float64]
    failed_index: int | None
    failed_fraction: float | None
    n_steps: int
    detail: str

    @property
    def solved(self) -> bool:
        """Whether ``status`` is SOLVED."""
        return self.status is CartesianStatus.SOLVED


def _as_pose(T: ArrayLike, field: str) -> NDArray[np.float64]:
    M = np.asarray(T, dtype=np.float64)
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise InputError(field, f"expected a finite 4x4 homogeneous transform, got {M.shape}")
    R = M[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) <= 0.0:
        raise InputError(field, "rotation part must be orthonormal with det +1")
    return M


def interpolate_poses(
    T_base_tcp_start: ArrayLike, T_base_tcp_goal: ArrayLike, *, step_m: float, step_rad: float
) -> NDArray[np.float64]:
    """Poses (n + 1, 4, 4) on the straight line start -> goal, both ends included.

    Position is linear, orientation slerped; ``n`` is the smallest count of equal steps
    with at most ``step_m`` metres and ``step_rad`` radians each (at least 1).
    """
    T0 = _as_pose(T_base_tcp_start, "T_base_tcp_start")
    T1 = _as_pose(T_base_tcp_goal, "T_base_tcp_goal")
    step_m = check_resolution(step_m, field="step_m")
    step_rad = check_resolution(step_rad, field="step_rad")
    rotations = Rotation.from_matrix(np.stack([T0[:3, :3], T1[:3, :3]]))
    angle = float((rotations[0].inv() * rotations[1]).magnitude())
    distance = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    n = max(1, math.ceil(distance / step_m - 1e-9), math.ceil(angle / step_rad - 1e-9))
    fractions = np.linspace(0.0, 1.0, n + 1)
    poses = np.tile(np.eye(4), (n + 1, 1, 1))
    poses[:, :3, :3] = Slerp([0.0, 1.0], rotations)(fractions).as_matrix()
    poses[:, :3, 3] = T0[:3, 3] + fractions[:, None] * (T1[:3, 3] - T0[:3, 3])
    return poses


def plan_cartesian(
    T_base_tcp_start: ArrayLike,
    T_base_tcp_goal: ArrayLike,
    *,
    q_start: ArrayLike,
    is_valid: ValidityFn,
    limits: JointLimits | None = None,
    step_m: float = 0.005,
    step_rad: float = 0.02,
    max_joint_jump_rad: float = 0.2,
    resolution_rad: float = 0.01,
) -> CartesianResult:
    """Follow the TCP line ``T_base_tcp_start`` -> ``T_base_tcp_goal`` (4x4, m, base frame).

    ``q_start`` (6,), rad, is the arm's configuration at the start pose; its
    ``fk_tcp`` must match ``T_base_tcp_start`` (to 0.1 mm and 1 mrad), else
    :class:`~desk_tamp.errors.InputError`. ``limits`` default to the UR5e's. Steps are
    at most ``step_m`` (m) and ``step_rad`` (rad); ``max_joint_jump_rad`` is the largest
    allowed change of any joint between samples and ``resolution_rad`` the checking
    step (Euclidean joint distance, rad) between samples. See the module docstring.
    """
    q0 = as_joint_vector(q_start, field="q_start")
    lim = JointLimits.ur5e_default() if limits is None else limits
    jump = check_resolution(max_joint_jump_rad, field="max_joint_jump_rad")
    resolution = check_resolution(resolution_rad)
    poses = interpolate_poses(T_base_tcp_start, T_base_tcp_goal, step_m=step_m, step_rad=step_rad)
    n = len(poses) - 1
    T_fk = fk_tcp(q0)
    pos_err = float(np.linalg.norm(T_fk[:3, 3] - poses[0][:3, 3]))
    rot_err = float(Rotation.from_matrix(T_fk[:3, :3].T @ poses[0][:3, :3]).magnitude())
    if pos_err > _START_TOL_M or rot_err > _START_TOL_RAD:
        raise InputError(
            "q_start",
            f"fk_tcp(q_start) is {pos_err * 1e3:.3f} mm / {rot_err * 1e3:.3f} mrad from "
            "T_base_tcp_start; pass the configuration the arm is in at the start pose",
        )

    samples = [q0]

    def failure(status: CartesianStatus, k: int, detail: str) -> CartesianResult:
        path = frozen(np.array(samples), shape_tail=(N_JOINTS,))
        return CartesianResult(status, path, k, k / n, n, f"sample {k}/{n}: {detail}")

    if not is_valid(q0.copy()):
        samples.clear()
        return failure(CartesianStatus.COLLISION, 0, "the start configuration is invalid")
    for k in range(1, n + 1):
        previous = samples[-1]
        ik = ik_closest_tcp(poses[k], previous, limits=lim)
        if ik.q is None:
            return failure(CartesianStatus.NO_IK, k, f"IK {ik.status.value}: {ik.detail}")
        q = np.array(ik.q)
        delta = np.abs(q - previous)
        if float(delta.max()) > jump:
            j = int(np.argmax(delta))
            return failure(
                CartesianStatus.BRANCH_FLIP, k,
                f"joint {j + 1} jumps {delta[j]:.3f} rad (> {jump:.3f}); IK {ik.detail}",
            )
        bad = first_invalid_state(np.stack([previous, q]), is_valid=is_valid,
                                  resolution_rad=resolution)
        if bad is not None:
            return failure(CartesianStatus.COLLISION, k,
                           f"invalid state {np.round(bad, 4).tolist()}")
        samples.append(q)
    path = frozen(np.array(samples))
    length_m = float(np.linalg.norm(poses[-1][:3, 3] - poses[0][:3, 3]))
    detail = f"{n} steps over {length_m:.4f} m, largest joint step {_max_step(path):.4f} rad"
    return CartesianResult(CartesianStatus.SOLVED, path, None, None, n, detail)


def _max_step(path: NDArray[np.float64]) -> float:
    """Largest single-joint change between consecutive samples (rad)."""
    return float(np.max(np.abs(np.diff(path, axis=0)))) if len(path) > 1 else 0.0
