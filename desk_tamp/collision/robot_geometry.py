"""The robot's collision cylinders, their fast forward kinematics and the self-collision pairs.

Every cylinder of :func:`desk_tamp.robot.ur5e_link_bodies` and
:func:`desk_tamp.robot.gripper_link_bodies` becomes one :class:`RobotCylinder`, fixed to
one of the eight *chain frames* (``base_link``, the six joint links and ``tool0``, see
:data:`CHAIN_FRAMES`). Gripper links are rigidly fixed to ``tool0``, so their cylinders
hang off that frame through the gripper's fixed joints. Poses are computed with the same
DH convention as :func:`desk_tamp.robot.link_frames` (tested to agree), but vectorised and
without its per-link dictionaries (about 5x faster): a planner calls this constantly.

Self-collision pairs
--------------------
Only pairs of links that can move relative to each other *and* do not share a joint are
checked. Excluded (see :func:`excluded_self_pairs`):

- links sharing a joint: base-shoulder, shoulder-upper_arm, upper_arm-forearm,
  forearm-wrist_1, wrist_1-wrist_2, wrist_2-wrist_3. The frame-only link ``tool0`` carries
  no geometry, so its fixed joints make wrist_3-gripper_body adjacent (``wrist_3 -> tool0
  -> gripper_body``), and gripper_body is adjacent to each finger;
- links in one rigid body (joined by fixed joints only): wrist_3_link, gripper_body and
  finger_1..4. They never move relative to each other, so their (constant) overlaps are
  not collisions.

So wrist_2_link *is* checked against gripper_body and the fingers, and every pair of arm
links two or more joints apart is checked (e.g. wrist_1 against upper_arm, wrist_3 or
the gripper against the base).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.robot import gripper_link_bodies, gripper_link_frames, ur5e_link_bodies
from desk_tamp.robot.gripper import gripper_fixed_joints
from desk_tamp.robot.ur5e import (
    ARM_LINK_NAMES,
    N_JOINTS,
    as_joint_vector,
    dh_fixed_transform,
    origin_transform,
)

CHAIN_FRAMES: tuple[str, ...] = ARM_LINK_NAMES
"""Frames posed by :func:`chain_frames`: base_link, the six joint links, then tool0."""
_TOOL0_INDEX = len(ARM_LINK_NAMES) - 1


@dataclass(frozen=True, eq=False)
class RobotCylinder:
    """One collision cylinder of a robot link.

    ``link_name`` is the URDF link it belongs to, ``frame_index`` the chain frame it is
    fixed to (an index into :data:`CHAIN_FRAMES`), ``T_frame_cylinder`` (4x4, read-only)
    its pose in that frame with the cylinder's axis along local z and its centre at the
    origin. ``radius_m``/``length_m`` are the nominal link body's dimensions.
    """

    link_name: str
    frame_index: int
    T_frame_cylinder: NDArray[np.float64]
    radius_m: float
    length_m: float


def robot_cylinders() -> tuple[RobotCylinder, ...]:
    """Every collision cylinder of the arm and gripper, arm links first in chain order."""
    cylinders: list[RobotCylinder] = []
    arm_index = {name: i for i, name in enumerate(ARM_LINK_NAMES)}
    T_tool0_links = gripper_link_frames(np.eye(4))
    for body in (*ur5e_link_bodies(), *gripper_link_bodies()):
        if body.link_name in arm_index:
            frame_index, T_frame_link = arm_index[body.link_name], np.eye(4)
        else:
            frame_index, T_frame_link = _TOOL0_INDEX, T_tool0_links[body.link_name]
        for cylinder in body.cylinders:
            T = T_frame_link @ origin_transform(xyz_m=cylinder.center_m, rpy_rad=cylinder.rpy_rad)
            T.setflags(write=False)
            cylinders.append(
                RobotCylinder(body.link_name, frame_index, T, cylinder.radius_m, cylinder.length_m)
            )
    return tuple(cylinders)


def robot_link_names() -> tuple[str, ...]:
    """Names of the robot links that carry collision geometry, in chain order."""
    return tuple(dict.fromkeys(c.link_name for c in robot_cylinders()))


def _rigid_group() -> frozenset[str]:
    """Links rigidly fixed to wrist_3_link (via tool0's fixed joints) that have geometry."""
    children = {joint.child for joint in gripper_fixed_joints()}
    with_geometry = {b.link_name for b in gripper_link_bodies() if b.cylinders}
    return frozenset({ARM_LINK_NAMES[N_JOINTS], *(children & with_geometry)})


def excluded_self_pairs() -> frozenset[frozenset[str]]:
    """Link pairs never checked for self-collision: adjacent or rigidly joined (see module)."""
    excluded: set[frozenset[str]] = set()
    for parent, child in itertools.pairwise(ARM_LINK_NAMES[: N_JOINTS + 1]):
        excluded.add(frozenset((parent, child)))
    rigid = _rigid_group()
    for a, b in itertools.combinations(sorted(rigid), 2):
        excluded.add(frozenset((a, b)))
    return frozenset(excluded)


def self_check_pairs(cylinders: tuple[RobotCylinder, ...]) -> tuple[tuple[int, int], ...]:
    """Index pairs ``(i, j)``, ``i < j``, of ``cylinders`` checked for self-collision."""
    excluded = excluded_self_pairs()
    return tuple(
        (i, j)
        for (i, a), (j, b) in itertools.combinations(enumerate(cylinders), 2)
        if a.link_name != b.link_name and frozenset((a.link_name, b.link_name)) not in excluded
    )


@dataclass(frozen=True, eq=False)
class ChainKinematics:
    """Precomputed fixed DH transforms: :meth:`frames` poses the chain frames fast."""

    F_fixed: NDArray[np.float64]

    @classmethod
    def ur5e(cls) -> ChainKinematics:
        """The UR5e's six fixed DH parts ``Tz(d_i) Tx(a_i) Rx(alpha_i)`` (m, rad)."""
        F = np.stack([dh_fixed_transform(i) for i in range(N_JOINTS)])
        F.setflags(write=False)
        return cls(F)

    def frames(self, q_rad: ArrayLike) -> NDArray[np.float64]:
        """``T_base_frame`` (8, 4, 4) of :data:`CHAIN_FRAMES` for joint angles ``q_rad`` (rad).

        Equal to :func:`desk_tamp.robot.link_frames` (``base_link`` ... ``tool0``).
        """
        q = as_joint_vector(q_rad)
        c, s = np.cos(q), np.sin(q)
        Rz = np.zeros((N_JOINTS, 4, 4))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
        Rz[:, 2, 2] = Rz[:, 3, 3] = 1.0
        frames = np.empty((N_JOINTS + 2, 4, 4))
        frames[0] = T = np.eye(4)
        for i in range(N_JOINTS):
            frames[i + 1] = link = T @ Rz[i]
            T = link @ self.F_fixed[i]
        frames[N_JOINTS + 1] = T
        return frames

    def frames_many(self, q_rad: ArrayLike) -> NDArray[np.float64]:
        """:meth:`frames` for many joint vectors at once: ``(N, 6)`` rad → ``(N, 8, 4, 4)``.

        A turn about a frame's own z mixes only its first two columns, so each joint
        costs a few vector operations and one (4N, 4) x (4, 4) product.
        """
        q = np.asarray(q_rad, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != N_JOINTS:
            raise InputError("q_rad", f"expected shape (N, {N_JOINTS}), got {q.shape}")
        n = len(q)
        c, s = np.cos(q)[:, None, :], np.sin(q)[:, None, :]
        frames = np.empty((n, N_JOINTS + 2, 4, 4))
        frames[:, 0] = np.eye(4)
        T = frames[:, 0].copy()
        for i in range(N_JOINTS):
            link = T.copy()
            link[:, :, 0] = c[..., i] * T[:, :, 0] + s[..., i] * T[:, :, 1]
            link[:, :, 1] = c[..., i] * T[:, :, 1] - s[..., i] * T[:, :, 0]
            frames[:, i + 1] = link
            T = (link.reshape(4 * n, 4) @ self.F_fixed[i]).reshape(n, 4, 4)
        frames[:, N_JOINTS + 1] = T
        return frames


def cylinder_poses(
    chain: ChainKinematics,
    q_rad: ArrayLike,
    *,
    frame_index: NDArray[np.intp],
    T_frame_cylinder: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``T_base_cylinder`` (n, 4, 4) of n cylinders given their frames and local poses."""
    return np.matmul(chain.frames(q_rad)[frame_index], T_frame_cylinder)
