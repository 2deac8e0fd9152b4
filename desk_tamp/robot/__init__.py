"""Robot model: UR5e kinematics (DH), analytic IK, joint limits, soft gripper, URDF.

Pure numpy/scipy; no simulator is imported. Frames and conventions are described in
:mod:`desk_tamp.robot.ur5e`; the gripper layout in :mod:`desk_tamp.robot.gripper`.
"""

from desk_tamp.robot.bodies import Cylinder, LinkBody, ur5e_link_bodies
from desk_tamp.robot.gripper import (
    SOFT_GRIPPER,
    SoftGripper,
    gripper_link_bodies,
    gripper_link_frames,
)
from desk_tamp.robot.ik import (
    IkBranch,
    IkResult,
    IkStatus,
    ik_all,
    ik_all_tcp,
    ik_closest,
    ik_closest_tcp,
)
from desk_tamp.robot.ur5e import (
    ARM_JOINT_NAMES,
    ARM_LINK_NAMES,
    TCP_OFFSET_M,
    JointLimits,
    fk,
    fk_tcp,
    link_frames,
)
from desk_tamp.robot.urdf import ur5e_urdf, write_urdf

__all__ = [
    "ARM_JOINT_NAMES",
    "ARM_LINK_NAMES",
    "SOFT_GRIPPER",
    "TCP_OFFSET_M",
    "Cylinder",
    "IkBranch",
    "IkResult",
    "IkStatus",
    "JointLimits",
    "LinkBody",
    "SoftGripper",
    "fk",
    "fk_tcp",
    "gripper_link_bodies",
    "gripper_link_frames",
    "ik_all",
    "ik_all_tcp",
    "ik_closest",
    "ik_closest_tcp",
    "link_frames",
    "ur5e_link_bodies",
    "ur5e_urdf",
    "write_urdf",
]
