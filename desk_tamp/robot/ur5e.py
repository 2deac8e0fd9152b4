"""UR5e kinematic model: DH parameters, joint limits and forward kinematics.

Frames
------
``base``
    Frame 0 of Universal Robots' published DH parameters: origin on joint 1's axis in
    the mounting plane, z up along joint 1. This is the controller's ``base`` frame; the
    ``base_link`` of ROS ``ur_description`` is rotated by pi about z relative to it. In the
    URDF written by :mod:`desk_tamp.robot.urdf`, the link ``base_link`` *is* this frame.
``tool0``
    DH frame 6: the centre of the tool flange, z out of the flange.
``tcp``
    The gripper's tool centre point, ``TCP_OFFSET_M`` along tool0's z (no rotation).

Convention: standard DH, ``T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``. The URDF
splits each factor as ``Rz(q_i)`` (the revolute joint about its local z) followed by the
fixed part ``F_i = Tz(d_i) Tx(a_i) Rx(alpha_i)``, which becomes the *next* joint's origin
(xyz = (a_i, 0, d_i), rpy = (alpha_i, 0, 0)). So URDF link ``i`` has its frame on joint
``i``'s axis, z along that axis, and the URDF's forward kinematics equals this module's.

Joint angles are radians, lengths metres, transforms 4x4 homogeneous float64 arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError

N_JOINTS = 6

# Universal Robots' published UR5e DH parameters (metres, radians).
DH_D_M: tuple[float, ...] = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
DH_A_M: tuple[float, ...] = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
DH_ALPHA_RAD: tuple[float, ...] = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)

# Tool centre point of the soft gripper: 0.22 m from tool0 along tool0's z.
TCP_OFFSET_M = 0.22

ARM_JOINT_NAMES: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
# URDF links: base_link, then the child link of each arm joint, then tool0.
ARM_LINK_NAMES: tuple[str, ...] = (
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
    "tool0",
)
TCP_LINK_NAME = "tcp"

# Default limits. Positions: +-2 pi on every joint except the elbow (+-pi), as the UR5e
# ships. Velocity: pi rad/s (180 deg/s) on every joint, the UR5e datasheet value.
# Acceleration: Universal Robots publish no joint acceleration limit (the joints are
# torque-limited). 5 rad/s^2 on every joint is the value UR's own MoveIt configuration
# (Universal_Robots_ROS2_Driver, ur_moveit_config/config/joint_limits.yaml) uses for
# time parametrisation, described there as conservative; at 5 rad/s^2 a joint reaches
# full speed in 0.63 s. The paper's original ran MoveIt at 0.5 acceleration scaling on
# top of its limits, so 5 rad/s^2 is not optimistic for a desk task. Override per joint
# with ``JointLimits.ur5e_default(acceleration_max=...)``.
_DEFAULT_POSITION_MAX_RAD = (2 * math.pi,) * 2 + (math.pi,) + (2 * math.pi,) * 3
_DEFAULT_VELOCITY_MAX_RAD_S = math.pi
_DEFAULT_ACCELERATION_MAX_RAD_S2 = 5.0
CONTROLLER_PERIOD_S = 0.002
"""The UR e-Series controller's real-time period (s): 500 Hz, the rate of RTDE and servoj."""
# Rated joint torques (N m): size-3 joints (base, shoulder, elbow), size-1 wrists.
JOINT_EFFORT_MAX_NM: tuple[float, ...] = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)


def _frozen(values: ArrayLike, *, field: str, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """Copy ``values`` into a read-only float64 array of ``shape`` (broadcasting scalars)."""
    try:
        array = np.array(np.broadcast_to(np.asarray(values, dtype=np.float64), shape))
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected a number or {shape} numbers, got {values!r}") from exc
    if not np.all(np.isfinite(array)):
        raise InputError(field, f"must be finite, got {array.tolist()}")
    array.setflags(write=False)
    return array


def as_joint_vector(q_rad: ArrayLike, *, field: str = "q_rad") -> NDArray[np.float64]:
    """Validate a joint vector (6 finite angles, rad) and return it as a float64 array."""
    q = np.asarray(q_rad, dtype=np.float64)
    if q.shape != (N_JOINTS,):
        raise InputError(field, f"expected {N_JOINTS} joint angles (rad), got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InputError(field, f"joint angles must be finite, got {q.tolist()}")
    return q


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Per-joint limits of the arm, joint order shoulder_pan ... wrist_3.

    ``position_min``/``position_max`` in rad, ``velocity_max`` in rad/s (symmetric),
    ``acceleration_max`` in rad/s^2 (symmetric). Every field is a read-only float64
    array of length 6; the constructor copies its inputs and broadcasts scalars.
    """

    position_min: NDArray[np.float64]
    position_max: NDArray[np.float64]
    velocity_max: NDArray[np.float64]
    acceleration_max: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("position_min", "position_max", "velocity_max", "acceleration_max"):
            object.__setattr__(
                self, name, _frozen(getattr(self, name), field=name, shape=(N_JOINTS,))
            )
        if np.any(self.position_min >= self.position_max):
            raise InputError(
                "position_min",
                f"must be below position_max joint by joint: {self.position_min.tolist()} vs "
                f"{self.position_max.tolist()}",
            )
        for name in ("velocity_max", "acceleration_max"):
            if np.any(getattr(self, name) <= 0.0):
                raise InputError(name, f"must be positive, got {getattr(self, name).tolist()}")

    @classmethod
    def ur5e_default(
        cls,
        *,
        position_min: ArrayLike | None = None,
        position_max: ArrayLike | None = None,
        velocity_max: ArrayLike | None = None,
        acceleration_max: ArrayLike | None = None,
    ) -> JointLimits:
        """The UR5e defaults (see module constants), with any field overridden.

        Each override is a scalar (all joints) or six values, in rad, rad/s or rad/s^2.
        """
        default_max = np.array(_DEFAULT_POSITION_MAX_RAD)
        return cls(
            position_min=-default_max if position_min is None else position_min,
            position_max=default_max if position_max is None else position_max,
            velocity_max=_DEFAULT_VELOCITY_MAX_RAD_S if velocity_max is None else velocity_max,
            acceleration_max=(
                _DEFAULT_ACCELERATION_MAX_RAD_S2 if acceleration_max is None else acceleration_max
            ),
        )

    def contains(self, q_rad: ArrayLike, *, tol_rad: float = 1e-9) -> bool:
        """Whether joint vector ``q_rad`` (rad) lies within the position limits (+- tol)."""
        q = as_joint_vector(q_rad)
        return bool(
            np.all(q >= self.position_min - tol_rad) and np.all(q <= self.position_max + tol_rad)
        )


def dh_transform(*, theta_rad: float, d_m: float, a_m: float, alpha_rad: float) -> NDArray:
    """Standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a 4x4 array."""
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    return np.array(
        [
            [ct, -st * ca, st * sa, a_m * ct],
            [st, ct * ca, -ct * sa, a_m * st],
            [0.0, sa, ca, d_m],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_fixed_transform(i: int) -> NDArray[np.float64]:
    """Fixed part ``Tz(d_i) Tx(a_i) Rx(alpha_i)`` of DH row ``i`` (0-based), 4x4."""
    return dh_transform(theta_rad=0.0, d_m=DH_D_M[i], a_m=DH_A_M[i], alpha_rad=DH_ALPHA_RAD[i])


def dh_fixed_origin(i: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """URDF origin ``(xyz_m, rpy_rad)`` equal to :func:`dh_fixed_transform` ``(i)``."""
    return (DH_A_M[i], 0.0, DH_D_M[i]), (DH_ALPHA_RAD[i], 0.0, 0.0)


def origin_transform(*, xyz_m: ArrayLike, rpy_rad: ArrayLike) -> NDArray[np.float64]:
    """4x4 transform of a URDF ``<origin xyz rpy>``: ``Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll)``."""
    roll, pitch, yaw = (float(v) for v in np.asarray(rpy_rad, dtype=np.float64))
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = np.asarray(xyz_m, dtype=np.float64)
    return T


def dh_frames(q_rad: ArrayLike) -> NDArray[np.float64]:
    """All DH frames ``T_base_i`` for i = 0..6 as a (7, 4, 4) array (frame 6 is tool0)."""
    q = as_joint_vector(q_rad)
    frames = np.empty((N_JOINTS + 1, 4, 4))
    frames[0] = np.eye(4)
    for i in range(N_JOINTS):
        frames[i + 1] = frames[i] @ dh_transform(
            theta_rad=float(q[i]), d_m=DH_D_M[i], a_m=DH_A_M[i], alpha_rad=DH_ALPHA_RAD[i]
        )
    return frames


def fk(q_rad: ArrayLike) -> NDArray[np.float64]:
    """Forward kinematics: ``T_base_tool0`` (4x4, metres) for joint angles ``q_rad`` (rad)."""
    return dh_frames(q_rad)[N_JOINTS].copy()


def tool0_to_tcp() -> NDArray[np.float64]:
    """``T_tool0_tcp``: a translation of ``TCP_OFFSET_M`` along tool0's z (4x4)."""
    T = np.eye(4)
    T[2, 3] = TCP_OFFSET_M
    return T


def fk_tcp(q_rad: ArrayLike) -> NDArray[np.float64]:
    """Forward kinematics to the gripper's TCP: ``T_base_tcp`` (4x4, metres)."""
    return fk(q_rad) @ tool0_to_tcp()


def _rot_z(angle_rad: float) -> NDArray[np.float64]:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def link_frames(q_rad: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """``T_base_link`` (4x4) of every URDF arm link, plus ``tool0`` and ``tcp``.

    Keys are URDF link names (``ARM_LINK_NAMES`` then ``"tcp"``), in chain order. Link
    ``i`` (1..6) has its frame on joint ``i``'s axis with z along it (DH frame i-1
    rotated by ``q_i``), which is where the URDF's collision geometry is expressed.
    The gripper's own links are in :func:`desk_tamp.robot.gripper.gripper_link_frames`.
    Arrays are fresh and read-only.
    """
    dh = dh_frames(q_rad)
    q = as_joint_vector(q_rad)
    frames: dict[str, NDArray[np.float64]] = {ARM_LINK_NAMES[0]: dh[0]}
    for i in range(N_JOINTS):
        frames[ARM_LINK_NAMES[i + 1]] = dh[i] @ _rot_z(float(q[i]))
    frames[ARM_LINK_NAMES[-1]] = dh[N_JOINTS]
    frames[TCP_LINK_NAME] = dh[N_JOINTS] @ tool0_to_tcp()
    for T in frames.values():
        T.setflags(write=False)
    return frames
