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
- The *pad* joint at the round tip (when the gripper has pads) curls the fingertip pad:
  the pressure moment ``tau_p`` (positive pressure only: a vacuum does not act on the
  lip) against the silicone lip's elasticity. An explicit spring on the light pad is
  unstable at 240 Hz, so each pad is a position motor aiming at the pad's rest curl
  (``tau_p / K_pad`` within its stops, 0 unpressurised) whose force is capped at the net
  elastic torque ``|tau_p - K_pad * curl|`` plus :data:`PAD_HOLD_NM`: pressurised it
  pushes as the pressure does when something holds the pad back; unpressurised the lip's
  own elasticity returns it to straight, yielding to any touch. Outside its range
  [0, stop] the motor is the stop, with ``pad_stop_torque_nm`` (pybullet's joint limit
  alone lets contacts push a light link through it).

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

from collections.abc import Callable

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.errors import InputError
from desk_tamp.robot.gripper import SOFT_GRIPPER, SoftGripper
from desk_tamp.sim.simulation import per_substep_gain

ARM_LINK_FRICTION = 0.5
PAD_HOLD_NM = 0.001
"""The pad motor's force floor (N m): a relaxed pad holds against a touch this light (a
thousandth of a newton-metre, a 0.1 N push at its end), so it does not chatter, and its
own weight (5 g, 3e-4 N m) does not swing it."""
PAD_POSITION_GAIN = 0.3
"""The pad motor's position gain (fraction of the curl error corrected per base step;
rescaled per sub-step with :func:`desk_tamp.sim.simulation.per_substep_gain`)."""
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
        pad_joints: tuple[int, ...] = (), substeps_of: Callable[[], int] = lambda: 1,
    ) -> None:
        """``substeps_of``: the physics sub-steps of the coming step (the pad motors'
        per-step gain is rescaled by it; :attr:`desk_tamp.sim.simulation.Simulation.substeps`)."""
        self._bc = bc
        self.gripper = gripper
        self._body = body_id
        self._bend = list(bend_joints)
        self._slide = list(slide_joints)
        self._pad = list(pad_joints)
        self._dt_s = dt_s
        self._substeps_of = substeps_of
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
        if self._pad:
            self._drive_pads()

    def _drive_pads(self) -> None:
        """Pad motors: toward the rest curl, force capped at the net torque; the stops."""
        g = self.gripper
        k = g.pad_stiffness_nm_rad
        moment = max(self._tau_nm, 0.0)
        rest = float(np.clip(moment / k, 0.0, g.pad_curl_stop_rad))
        curl = self.pad_curl_rad()
        outside = (curl < 0.0) | (curl > g.pad_curl_stop_rad)
        force = np.where(outside, g.pad_stop_torque_nm,
                         np.abs(moment - k * curl) + PAD_HOLD_NM)
        n = len(self._pad)
        gain = per_substep_gain(PAD_POSITION_GAIN, self._substeps_of())
        self._bc.setJointMotorControlArray(
            self._body, self._pad, self._bc.POSITION_CONTROL, targetPositions=[rest] * n,
            targetVelocities=[0.0] * n, forces=force.tolist(),
            positionGains=[gain] * n, velocityGains=[1.0] * n)

    def pad_curl_rad(self) -> np.ndarray:
        """Current pad curls (rad, positive = palm-ward) of fingers 1..4 (empty: no pads)."""
        if not self._pad:
            return np.zeros(0)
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
