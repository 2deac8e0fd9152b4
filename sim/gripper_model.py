"""Physics of the soft four-finger gripper (Rochu GC-4FMA6V5/LS1) in pybullet.

The URDF (``ur5e_urdf(compliant_fingers=True)``) gives each finger two joints; this
module drives them:

- The *bend* joint at the finger root is the pneumatic bending actuator, applied as a
  torque by a step hook: the pressure's torque ``tau_p`` against the silicone's elastic
  torque, ``tau = tau_p - K_b * bend - C_b * bend_rate``. The stiffness ``K_b`` is
  fixed by the datasheet: a free finger at 100 kPa bends to ``asin(Hmin / L)`` where the
  two balance, and a finger held straight pushes with ``fingertip_force_n`` at its tip,
  so ``K_b = fingertip_force_n * L / asin(Hmin / L)``; -80 kPa rests at
  ``-asin(Hmax / L)`` and relaxed at 0 (straight). A finger blocked short of its rest
  angle pushes harder the further it is held back, as a real soft finger does; that
  restoring stiffness is what centres an object between the two pairs. The pressure
  follows a command with the valve's fill time ``fill_time_s`` (first order).
- The *slide* joint at mid-finger is the passive axial compliance: a preloaded spring
  (applied by a step hook) holds the tip out against its upper limit; a tip pressed
  against the table retracts into the finger instead of jamming the arm.

The fingers collide with each other (the robot is loaded with self-collision, parent
links excluded): closing on nothing, the opposing tips meet after half the 14 mm gap
between the straight fingers and press on each other, as the real fingers do; they do
not pass through one another.

Every constant is a field of the one gripper description,
:class:`desk_tamp.robot.gripper.SoftGripper` (documented with its source there): the
tip force and the bend stiffness derived from it, the fingertip friction, the valve's
fill time, the bend damping ratio and the slide spring. Explicit slide spring at
240 Hz: omega dt = sqrt(300 / 0.01) / 240 = 0.72 < 2, stable.

``ARM_LINK_FRICTION`` = 0.5 on the arm and gripper housing: painted aluminium / plastic
on the desk materials (~0.3-0.6); the arm is not meant to touch anything.
"""

from __future__ import annotations

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.errors import InputError
from desk_tamp.robot.gripper import SOFT_GRIPPER, SoftGripper

ARM_LINK_FRICTION = 0.5
GRIP_COMMANDS = ("open", "close", "relax")


def grip_target_rad(gripper: SoftGripper, command: str) -> float:
    """The rest bend (rad) the pressure of ``command`` drives a free finger to."""
    return {"open": gripper.open_bend_rad, "close": gripper.closed_bend_rad,
            "relax": 0.0}[command]


class SoftGripperModel:
    """Drives the bend motors and the slide springs of one robot body's four fingers."""

    def __init__(
        self, bc: BulletClient, *, body_id: int, bend_joints: tuple[int, ...],
        slide_joints: tuple[int, ...], dt_s: float, gripper: SoftGripper = SOFT_GRIPPER,
    ) -> None:
        self._bc = bc
        self.gripper = gripper
        self._body = body_id
        self._bend = list(bend_joints)
        self._slide = list(slide_joints)
        self._dt_s = dt_s
        self.command = "relax"
        self.pressure_scale = 1.0
        self._tau_target_nm = 0.0
        self._tau_nm = 0.0
        # Both joints are torque-driven: switch off pybullet's default velocity motors.
        joints = self._bend + self._slide
        bc.setJointMotorControlArray(
            body_id, joints, bc.VELOCITY_CONTROL,
            targetVelocities=[0.0] * len(joints), forces=[0.0] * len(joints),
        )
        inertia = _bend_inertia_kg_m2(bc, body_id, self._bend[0])
        self._bend_damping = 2.0 * gripper.bend_damping_ratio * float(
            np.sqrt(gripper.bend_stiffness_nm_rad * inertia))
        self.grip("relax")

    def grip(self, command: str) -> None:
        """Set the fingers' pressure for ``command`` ("open"/"close"/"relax")."""
        if command not in GRIP_COMMANDS:
            raise InputError("command", f"{command!r}; valid: {', '.join(GRIP_COMMANDS)}")
        self.command = command
        self._tau_target_nm = (self.pressure_scale * self.gripper.bend_stiffness_nm_rad
                               * grip_target_rad(self.gripper, command))

    def set_pressure_scale(self, scale: float) -> None:
        """Scale the supplied pressure (1 = nominal; 0 = vented to the atmosphere), for
        fault injection: the pressure torque follows with the valve's fill time."""
        if not 0.0 <= scale <= 1.0:
            raise InputError("pressure_scale", f"{scale}; valid: 0 to 1")
        self.pressure_scale = float(scale)
        self.grip(self.command)

    def apply_springs(self) -> None:
        """Step hook: bend torques (N m) and slide spring forces (N) from the joint states."""
        g = self.gripper
        self._tau_nm += (self._tau_target_nm - self._tau_nm) * min(1.0, self._dt_s / g.fill_time_s)
        bend = self._bc.getJointStates(self._body, self._bend)
        theta = np.array([s[0] for s in bend])
        omega = np.array([s[1] for s in bend])
        tau = self._tau_nm - g.bend_stiffness_nm_rad * theta - self._bend_damping * omega
        states = self._bc.getJointStates(self._body, self._slide)
        x_m = np.array([s[0] for s in states])
        v_m_s = np.array([s[1] for s in states])
        force_n = (-g.slide_stiffness_n_m * (x_m - g.slide_preload_m)
                   - g.slide_damping_n_s_m * v_m_s)
        self._bc.setJointMotorControlArray(
            self._body, self._bend + self._slide, self._bc.TORQUE_CONTROL,
            forces=tau.tolist() + force_n.tolist(),
        )

    def bend_rad(self) -> np.ndarray:
        """Current bend angles (rad, positive = closed) of fingers 1..4."""
        return np.array([s[0] for s in self._bc.getJointStates(self._body, self._bend)])

    def slide_m(self) -> np.ndarray:
        """Current slide positions (m, 0 = extended, negative = tip pushed in), fingers 1..4."""
        return np.array([s[0] for s in self._bc.getJointStates(self._body, self._slide)])


def _bend_inertia_kg_m2(bc: BulletClient, body_id: int, bend_joint: int) -> float:
    """Moment of inertia (kg m²) of one finger (both links) about its bend axis, straight."""
    # The finger's links follow the bend joint in the URDF: the proximal link is the
    # bend joint's child, the distal link the next one.
    total = 0.0
    parent_pos = np.array(bc.getLinkState(body_id, bend_joint)[4])
    for link in (bend_joint, bend_joint + 1):
        mass = bc.getDynamicsInfo(body_id, link)[0]
        com = np.array(bc.getLinkState(body_id, link)[0])
        total += mass * float(np.sum((com - parent_pos) ** 2))
    return total
