"""The simulated UR5e with its compliant soft gripper.

The body is ``ur5e_urdf(compliant_fingers=True)`` with a fixed base at the world origin
(the UR5e base frame is the world frame). The arm is driven like the real controller's
joint servo: every step a position target with a velocity feed-forward, through
pybullet's joint motors, each joint's force capped at its rated torque
(``JOINT_EFFORT_MAX_NM``). The gripper physics is :mod:`desk_tamp.sim.gripper_model`.

Arm gains (pybullet's motor: ``v_target = kd * qd_ref + kp * (q_ref - q) / dt`` solved as
a velocity constraint): ``ARM_POSITION_GAIN`` = 0.2 corrects a fifth of the position
error per 1/240 s step (a ~48 rad/s, i.e. ~8 Hz, position loop) and
``ARM_VELOCITY_GAIN`` = 1.0 follows the velocity feed-forward fully. Measured on the
refined C211 plan (robot + table, joint speeds up to 2.98 rad/s): max tracking error
2.1e-4 rad, rms 9e-5 rad (kp 0.05: 8e-4 rad; kp 1.0: 4e-5 rad); see
tests/sim/test_executor.py. 0.2 leaves the loop well damped when the arm is in contact.
While a step is divided into sub-steps (:mod:`desk_tamp.sim.precision`) the gain is
rescaled per sub-step (:func:`desk_tamp.sim.simulation.per_substep_gain`; pybullet's
``dt`` is the sub-step), so the loop keeps its rate (a command issued in the step the
sub-steps switch uses the previous step's setting).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.robot.gripper import FINGER_NAMES, SOFT_GRIPPER, SoftGripper
from desk_tamp.robot.ur5e import (
    ARM_JOINT_NAMES,
    JOINT_EFFORT_MAX_NM,
    TCP_LINK_NAME,
    as_joint_vector,
)
from desk_tamp.robot.urdf import compliant_finger_joint_names, pad_joint_name, ur5e_urdf
from desk_tamp.sim.gripper_model import ARM_LINK_FRICTION, SoftGripperModel
from desk_tamp.sim.simulation import Simulation, per_substep_gain

ARM_POSITION_GAIN = 0.2
ARM_VELOCITY_GAIN = 1.0
__all__ = ["FINGER_NAMES", "SimRobot"]


class SimRobot:
    """A loaded robot body: arm joint servo, gripper commands and link poses (world frame)."""

    def __init__(self, sim: Simulation, *, body_id: int,
                 gripper: SoftGripper = SOFT_GRIPPER) -> None:
        """Wrap an already loaded body (built from ``gripper``); use :meth:`load` to create one."""
        self.sim = sim
        self.gripper = gripper
        self.body_id = body_id
        bc = sim.bc
        joints: dict[str, int] = {}
        links: dict[str, int] = {}
        for j in range(bc.getNumJoints(body_id)):
            info = bc.getJointInfo(body_id, j)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        self.arm_joint_indices: tuple[int, ...] = tuple(joints[n] for n in ARM_JOINT_NAMES)
        self.tcp_link_index = links[TCP_LINK_NAME]
        #: Link indices of the fingertip-side links finger_1..finger_4.
        self.finger_link_indices: tuple[int, ...] = tuple(links[n] for n in FINGER_NAMES)
        finger_links = {links[n] for f in FINGER_NAMES for n in (f, f"{f}_base", f"{f}_pad")
                        if n in links}
        for link in range(-1, bc.getNumJoints(body_id)):
            friction = gripper.fingertip_friction if link in finger_links else ARM_LINK_FRICTION
            bc.changeDynamics(body_id, link, lateralFriction=friction, rollingFriction=0.0,
                              spinningFriction=0.0)
        self._gripper = SoftGripperModel(
            bc, body_id=body_id,
            bend_joints=tuple(joints[compliant_finger_joint_names(f)[0]] for f in FINGER_NAMES),
            slide_joints=tuple(joints[compliant_finger_joint_names(f)[1]] for f in FINGER_NAMES),
            dt_s=sim.dt_s, gripper=gripper,
            pad_joints=tuple(joints[pad_joint_name(f)] for f in FINGER_NAMES
                             if pad_joint_name(f) in joints),
            substeps_of=lambda: sim.substeps,
        )
        sim.add_hook(self._gripper.apply_springs)

    @classmethod
    def load(cls, sim: Simulation, *, q_rad: ArrayLike,
             gripper: SoftGripper = SOFT_GRIPPER) -> SimRobot:
        """Load the robot (fixed base at the world origin) with its arm at ``q_rad`` (rad).

        This is the only place joints are reset; afterwards the arm holds ``q_rad`` under
        its servo and the fingers are relaxed. The URDF goes to a temporary file that is
        removed once pybullet has parsed it.
        """
        q = as_joint_vector(q_rad)
        bc = sim.bc
        with tempfile.TemporaryDirectory(prefix="desk_tamp_robot_") as folder:
            path = Path(folder) / "ur5e_compliant.urdf"
            path.write_text(ur5e_urdf(compliant_fingers=True, gripper=gripper),
                            encoding="utf-8")
            body = bc.loadURDF(str(path), basePosition=(0.0, 0.0, 0.0), useFixedBase=True,
                               flags=bc.URDF_USE_INERTIA_FROM_FILE | bc.URDF_USE_SELF_COLLISION
                               | bc.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS)
        robot = cls(sim, body_id=body, gripper=gripper)
        for j, angle in zip(robot.arm_joint_indices, q, strict=True):
            bc.resetJointState(body, j, float(angle), 0.0)
        robot.command_arm(q_rad=q, qd_rad_s=np.zeros(len(q)))
        return robot

    def arm_q_rad(self) -> NDArray[np.float64]:
        """Measured arm joint angles (rad), ARM_JOINT_NAMES order."""
        states = self.sim.bc.getJointStates(self.body_id, self.arm_joint_indices)
        return np.array([s[0] for s in states])

    def arm_qd_rad_s(self) -> NDArray[np.float64]:
        """Measured arm joint velocities (rad/s)."""
        states = self.sim.bc.getJointStates(self.body_id, self.arm_joint_indices)
        return np.array([s[1] for s in states])

    def command_arm(self, *, q_rad: ArrayLike, qd_rad_s: ArrayLike) -> None:
        """Servo target for the next steps: joint positions (rad) and velocities (rad/s)."""
        n = len(self.arm_joint_indices)
        self.sim.bc.setJointMotorControlArray(
            self.body_id, self.arm_joint_indices, self.sim.bc.POSITION_CONTROL,
            targetPositions=[float(v) for v in q_rad],
            targetVelocities=[float(v) for v in qd_rad_s],
            forces=list(JOINT_EFFORT_MAX_NM),
            positionGains=[per_substep_gain(ARM_POSITION_GAIN, self.sim.substeps)] * n,
            velocityGains=[ARM_VELOCITY_GAIN] * n,
        )

    def grip(self, command: str) -> None:
        """Gripper command "open", "close" or "relax" (takes effect over the next steps)."""
        self._gripper.grip(command)

    def set_pressure_scale(self, scale: float) -> None:
        """Scale the gripper's supply pressure (fault injection; 1 = nominal, 0 = vented)."""
        self._gripper.set_pressure_scale(scale)

    @property
    def gripper_command(self) -> str:
        """The last gripper command."""
        return self._gripper.command

    def finger_bend_rad(self) -> NDArray[np.float64]:
        """Bend angles of fingers 1..4 (rad, positive = closing)."""
        return self._gripper.bend_rad()

    def finger_slide_m(self) -> NDArray[np.float64]:
        """Slide positions of fingers 1..4 (m; 0 = extended, negative = tip pushed in)."""
        return self._gripper.slide_m()

    def pad_curl_rad(self) -> NDArray[np.float64]:
        """Curl of the fingertip pads 1..4 (rad, positive = palm-ward; empty without pads)."""
        return self._gripper.pad_curl_rad()

    def link_pose(self, link_index: int) -> NDArray[np.float64]:
        """``T_world_link`` (4x4, m) of a link's URDF frame."""
        state = self.sim.bc.getLinkState(self.body_id, link_index,
                                         computeForwardKinematics=True)
        T = np.eye(4)
        T[:3, :3] = np.array(self.sim.bc.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        T[:3, 3] = state[4]
        return T

    def T_world_tcp(self) -> NDArray[np.float64]:
        """Pose of the tcp link (4x4, m) in the world (= UR5e base) frame."""
        return self.link_pose(self.tcp_link_index)
