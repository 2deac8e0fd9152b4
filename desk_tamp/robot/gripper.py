"""The soft four-finger gripper (Rochu GC-4FMA6V5/LS1) mounted on tool0.

Layout, in tool0's frame (z out of the flange, towards the fingertips):

- ``gripper_body``: mounting adapter plus finger hub, a cylinder from the flange
  (z = 0) to the finger roots at ``FINGER_ROOT_Z_M`` = TCP offset - finger length
  = 0.22 - 0.083 = 0.137 m. The frame coincides with tool0.
- ``finger_1`` .. ``finger_4``: two opposing pairs. The pairs close along tool0's y
  (the paper's push-grasp fingertip offset is along y); their centrelines are
  ``FINGER_SPACING_M`` = W0 = 30 mm apart across y. The two fingers of a pair sit
  ``FINGER_PAIR_PITCH_M`` apart along x; the datasheet gives no value, 30 mm is our
  assumption. Each finger's frame is at its root, axes parallel to tool0's, and the
  finger is a cylinder of length L = 83 mm along +z.
- ``tcp``: ``TCP_OFFSET_M`` = 0.22 m along tool0's z, the centre of the fingertips of
  the straight (unpressurised) fingers.

The fingers are rigid and attached by fixed joints: this is the kinematic and collision
model of relaxed, straight fingers. Their pneumatic bending (open up to Hmax = 33 mm at
-80 kPa, closed up to Hmin = 39 mm at 100 kPa) belongs to the simulator, which may give
them compliant joints of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.robot.bodies import FRAME_LINK_MASS_KG, Cylinder, LinkBody
from desk_tamp.robot.ur5e import TCP_LINK_NAME, TCP_OFFSET_M, origin_transform

FINGER_SPACING_M = 0.030  # W0: between the two opposing pairs, across tool0's y
FINGER_PAIR_PITCH_M = 0.030  # along tool0's x within a pair (assumed, not published)
FINGER_LENGTH_M = 0.083  # L
FINGER_RADIUS_M = 0.008
FINGER_OPEN_DEFORMATION_M = 0.033  # Hmax, -80 kPa
FINGER_CLOSED_DEFORMATION_M = 0.039  # Hmin, 100 kPa
FINGER_ROOT_Z_M = TCP_OFFSET_M - FINGER_LENGTH_M
GRIPPER_BODY_RADIUS_M = 0.04
GRIPPER_BODY_MASS_KG = 0.5  # adapter + hub, estimated
FINGER_MASS_KG = 0.02  # each, estimated

PAD_LENGTH_M = 0.012  # fingertip pad, beyond the round tip when straight
PAD_THICKNESS_M = 0.0015
PAD_WIDTH_M = 0.0055
PAD_OFFSET_M = 0.00325  # along the bend axis: opposing pads interleave
PAD_MASS_KG = 0.005
PAD_CURL_STOP_RAD = 1.5708  # the pad's stop: at most square to the finger

GRIPPER_BODY_LINK_NAME = "gripper_body"
# (link name, x, y) of each finger root in tool0's frame (m): fingers 1, 2 at +y.
FINGER_ROOTS_XY_TOOL0_M: tuple[tuple[str, float, float], ...] = (
    ("finger_1", FINGER_PAIR_PITCH_M / 2, FINGER_SPACING_M / 2),
    ("finger_2", -FINGER_PAIR_PITCH_M / 2, FINGER_SPACING_M / 2),
    ("finger_3", FINGER_PAIR_PITCH_M / 2, -FINGER_SPACING_M / 2),
    ("finger_4", -FINGER_PAIR_PITCH_M / 2, -FINGER_SPACING_M / 2),
)


@dataclass(frozen=True)
class FixedJoint:
    """A fixed joint: ``child``'s frame at ``xyz_m`` / ``rpy_rad`` in ``parent``'s frame."""

    name: str
    parent: str
    child: str
    xyz_m: tuple[float, float, float]
    rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)


def gripper_fixed_joints() -> tuple[FixedJoint, ...]:
    """The gripper's fixed joints, parents before children, all rooted at ``tool0``."""
    joints = [FixedJoint("gripper_mount_joint", "tool0", GRIPPER_BODY_LINK_NAME, (0.0, 0.0, 0.0))]
    joints += [
        FixedJoint(f"{name}_joint", GRIPPER_BODY_LINK_NAME, name, (x, y, FINGER_ROOT_Z_M))
        for name, x, y in FINGER_ROOTS_XY_TOOL0_M
    ]
    joints.append(FixedJoint("tcp_joint", "tool0", TCP_LINK_NAME, (0.0, 0.0, TCP_OFFSET_M)))
    return tuple(joints)


def gripper_link_bodies() -> tuple[LinkBody, ...]:
    """Collision/inertial bodies of gripper_body, the four fingers and the tcp frame."""
    body = LinkBody(
        GRIPPER_BODY_LINK_NAME,
        GRIPPER_BODY_MASS_KG,
        (Cylinder((0.0, 0.0, FINGER_ROOT_Z_M / 2), GRIPPER_BODY_RADIUS_M, FINGER_ROOT_Z_M),),
    )
    finger = (Cylinder((0.0, 0.0, FINGER_LENGTH_M / 2), FINGER_RADIUS_M, FINGER_LENGTH_M),)
    fingers = tuple(
        LinkBody(name, FINGER_MASS_KG, finger) for name, _, _ in FINGER_ROOTS_XY_TOOL0_M
    )
    return (body, *fingers, LinkBody(TCP_LINK_NAME, FRAME_LINK_MASS_KG))


def gripper_link_frames(T_base_tool0: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """``T_base_link`` (4x4, m) of every gripper link (and tcp) given ``T_base_tool0``.

    Arrays are fresh and read-only.
    """
    T_tool0 = np.asarray(T_base_tool0, dtype=np.float64)
    frames: dict[str, NDArray[np.float64]] = {"tool0": T_tool0}
    for joint in gripper_fixed_joints():
        frames[joint.child] = frames[joint.parent] @ origin_transform(
            xyz_m=joint.xyz_m, rpy_rad=joint.rpy_rad
        )
    del frames["tool0"]
    for T in frames.values():
        T.setflags(write=False)
    return frames
