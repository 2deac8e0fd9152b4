"""Physics of the soft four-finger gripper (Rochu GC-4FMA6V5/LS1) in pybullet.

The URDF (``ur5e_urdf(compliant_fingers=True)``) gives each finger two joints; this
module drives them:

- The *bend* joint at the finger root is the pneumatic bending actuator, applied as a
  torque by a step hook: the pressure's torque ``tau_p`` against the silicone's elastic
  torque, ``tau = tau_p - K_b * bend - C_b * bend_rate``. The stiffness ``K_b`` is
  fixed by the datasheet: a free finger at 100 kPa bends to ``asin(Hmin / L)`` where the
  two balance, and a finger held straight pushes with ``FINGERTIP_FORCE_N`` at its tip,
  so ``K_b = FINGERTIP_FORCE_N * L / asin(Hmin / L)``; -80 kPa rests at
  ``-asin(Hmax / L)`` and relaxed at 0 (straight). A finger blocked short of its rest
  angle pushes harder the further it is held back, as a real soft finger does; that
  restoring stiffness is what centres an object between the two pairs. The pressure
  follows a command with the valve's fill time ``FILL_TIME_S`` (first order).
- The *slide* joint at mid-finger is the passive axial compliance: a preloaded spring
  (applied by a step hook) holds the tip out against its upper limit; a tip pressed
  against the table retracts into the finger instead of jamming the arm.

The fingers collide with each other (the robot is loaded with self-collision, parent
links excluded): closing on nothing, the opposing tips meet after half the 14 mm gap
between the straight fingers and press on each other, as the real fingers do; they do
not pass through one another.

Constants (SI units):

``FINGERTIP_FORCE_N`` = 3.0 N per finger at 100 kPa. Rochu publish no blocked tip force
for this finger; 3 N is an estimate in the 2-5 N range reported for pneumatic silicone
fingers of ~80 mm length at ~100 kPa, and the same value is used for the vacuum-opened
and the relaxed (elastic return) finger. Four fingers at 3 N and friction 0.5 hold
~6 N, far above the desk objects' weights (< 2 N), so the estimate is not what makes
grasps succeed or fail; geometry and friction are.

``FINGERTIP_FRICTION`` = 1.4 on every finger link. Bullet multiplies the two bodies'
coefficients at a contact (``btManifoldResult::calculateCombinedFriction``); the desk
objects' factors (:mod:`desk_tamp.sim.materials`) are set so that their products match
physical pair coefficients, and 1.4 puts silicone rubber at its physical 0.7-0.9
against the desk materials (1.4 x 0.63 = 0.88 on paper and book covers, 1.4 x 0.5 =
0.70 on plastic and acrylic, 1.4 x 0.7 = 0.98 on the table top), as that module notes.

``ARM_LINK_FRICTION`` = 0.5 on the arm and gripper housing: painted aluminium / plastic
on the desk materials (~0.3-0.6); the arm is not meant to touch anything.

``FILL_TIME_S`` = 0.08 s: time constant of the fingers' pressure after a command (a
full close takes ~0.2-0.3 s, the order of a soft gripper's actuation time; the valve
fills the fingers in a few tenths of a second). ``BEND_DAMPING_RATIO`` = 0.7 of the
bend joint's critical damping (silicone is lossy; an estimate).

Former note on the speed cap: a full close (0.49 rad) takes
~0.16 s, the order of a soft gripper's actuation time (the valve fills the fingers in a
few tenths of a second).

Slide spring: ``SLIDE_STIFFNESS_N_M`` = 300 N/m with ``SLIDE_PRELOAD_M`` = 2 mm beyond
the limit (0.6 N preload, more than the 0.1 N weight of the distal half, so the tip
never droops) and ``SLIDE_DAMPING_N_S_M`` = 1.5 N s/m (damping ratio ~0.4 for the
10 g distal half). A tip pressed 8 mm into the finger pushes back with 3.0 N: the same
order as the finger's actuation force, as a soft finger buckles rather than standing
stiff. Explicit spring at 240 Hz: omega dt = sqrt(300 / 0.01) / 240 = 0.72 < 2, stable.
"""

from __future__ import annotations

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.errors import InputError
from desk_tamp.robot.gripper import FINGER_LENGTH_M
from desk_tamp.robot.gripper import (
    PAD_CURL_STOP_RAD,
    PAD_LENGTH_M,
    PAD_THICKNESS_M,
    PAD_WIDTH_M,
)
from desk_tamp.robot.urdf import FINGER_CLOSED_BEND_RAD, FINGER_OPEN_BEND_RAD

FINGERTIP_FORCE_N = 3.0
FINGER_BEND_TORQUE_NM = FINGERTIP_FORCE_N * FINGER_LENGTH_M
FINGER_BEND_SPEED_RAD_S = 3.0
BEND_STIFFNESS_NM_RAD = FINGER_BEND_TORQUE_NM / FINGER_CLOSED_BEND_RAD
FILL_TIME_S = 0.08
BEND_DAMPING_RATIO = 0.7
FINGERTIP_FRICTION = 1.4
ARM_LINK_FRICTION = 0.5
SLIDE_STIFFNESS_N_M = 300.0
SLIDE_PRELOAD_M = 0.002
SLIDE_DAMPING_N_S_M = 1.5
SILICONE_MODULUS_PA = 1.5e6
PAD_STIFFNESS_NM_RAD = (SILICONE_MODULUS_PA * PAD_WIDTH_M * PAD_THICKNESS_M ** 3 / 12.0
                        / PAD_LENGTH_M)
PAD_HOLD_NM = 0.001
PAD_STOP_TORQUE_NM = 1.0
PAD_POSITION_GAIN = 0.3

GRIP_TARGETS_RAD: dict[str, float] = {
    "open": FINGER_OPEN_BEND_RAD,
    "close": FINGER_CLOSED_BEND_RAD,
    "relax": 0.0,
}


class SoftGripperModel:
    """Drives the bend motors and the slide springs of one robot body's four fingers."""

    def __init__(
        self, bc: BulletClient, *, body_id: int, bend_joints: tuple[int, ...],
        slide_joints: tuple[int, ...], dt_s: float, pad_joints: tuple[int, ...] = ()
    ) -> None:
        self._bc = bc
        self._body = body_id
        self._bend = list(bend_joints)
        self._slide = list(slide_joints)
        self._pad = list(pad_joints)
        self._dt_s = dt_s
        self.command = "relax"
        self._tau_target_nm = 0.0
        self._tau_nm = 0.0
        # Both joints are torque-driven: switch off pybullet's default velocity motors.
        joints = self._bend + self._slide
        bc.setJointMotorControlArray(
            body_id, joints, bc.VELOCITY_CONTROL,
            targetVelocities=[0.0] * len(joints), forces=[0.0] * len(joints),
        )
        inertia = _bend_inertia_kg_m2(bc, body_id, self._bend[0])
        self._bend_damping = 2.0 * BEND_DAMPING_RATIO * float(
            np.sqrt(BEND_STIFFNESS_NM_RAD * inertia))
        self.grip("relax")

    def grip(self, command: str) -> None:
        """Set the fingers' pressure for ``command`` ("open"/"close"/"relax")."""
        if command not in GRIP_TARGETS_RAD:
            raise InputError("command", f"{command!r}; valid: {', '.join(GRIP_TARGETS_RAD)}")
        self.command = command
        self._tau_target_nm = BEND_STIFFNESS_NM_RAD * GRIP_TARGETS_RAD[command]

    def apply_springs(self) -> None:
        """Step hook: bend torques (N m) and slide spring forces (N) from the joint states."""
        self._tau_nm += (self._tau_target_nm - self._tau_nm) * min(1.0, self._dt_s / FILL_TIME_S)
        bend = self._bc.getJointStates(self._body, self._bend)
        theta = np.array([s[0] for s in bend])
        omega = np.array([s[1] for s in bend])
        tau = self._tau_nm - BEND_STIFFNESS_NM_RAD * theta - self._bend_damping * omega
        states = self._bc.getJointStates(self._body, self._slide)
        x_m = np.array([s[0] for s in states])
        v_m_s = np.array([s[1] for s in states])
        force_n = -SLIDE_STIFFNESS_N_M * (x_m - SLIDE_PRELOAD_M) - SLIDE_DAMPING_N_S_M * v_m_s
        self._bc.setJointMotorControlArray(
            self._body, self._bend + self._slide, self._bc.TORQUE_CONTROL,
            forces=tau.tolist() + force_n.tolist(),
        )
        if self._pad:
            self._drive_pads()

    def _drive_pads(self) -> None:
        """Pad curl: the pressure's moment (the root's, ``tau_p``) against the lip's own
        elasticity, as a position motor toward the rest curl whose force is capped at the
        net torque; a stiff stop outside [0, PAD_CURL_STOP_RAD]."""
        rest = float(np.clip(self._tau_nm / PAD_STIFFNESS_NM_RAD, 0.0, PAD_CURL_STOP_RAD))
        phi = np.array([s[0] for s in self._bc.getJointStates(self._body, self._pad)])
        outside = (phi < 0.0) | (phi > PAD_CURL_STOP_RAD)
        net = np.abs(self._tau_nm - PAD_STIFFNESS_NM_RAD * phi)
        force = np.where(outside, PAD_STOP_TORQUE_NM, net + PAD_HOLD_NM)
        self._bc.setJointMotorControlArray(
            self._body, self._pad, self._bc.POSITION_CONTROL,
            targetPositions=[rest] * len(self._pad), targetVelocities=[0.0] * len(self._pad),
            forces=force.tolist(), positionGains=[PAD_POSITION_GAIN] * len(self._pad),
            velocityGains=[1.0] * len(self._pad))

    def pad_curl_rad(self) -> np.ndarray:
        """Current pad curl angles (rad, positive = palm-ward), fingers 1..4."""
        return np.array([s[0] for s in self._bc.getJointStates(self._body, self._pad)])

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
