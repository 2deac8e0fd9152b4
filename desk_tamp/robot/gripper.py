"""The soft four-finger gripper (Rochu GC-4FMA6V5/LS1) mounted on tool0: one frozen value.

:class:`SoftGripper` holds every fact about the gripper — geometry, bend range, the
pneumatic finger's force and stiffness, friction, axial compliance — and everything
else reads it: the URDF (:mod:`desk_tamp.robot.urdf`), the FCL robot geometry
(:mod:`desk_tamp.collision.robot_geometry`), the primitives (through their ``Params``)
and the pybullet dynamics (:mod:`desk_tamp.sim.gripper_model`). :data:`SOFT_GRIPPER`
is the gripper of the paper; a change of finger is a change of that value (or another
``SoftGripper`` passed where an API takes one).

Layout, in tool0's frame (z out of the flange, towards the fingertips):

- ``gripper_body``: mounting adapter plus finger hub, a cylinder from the flange
  (z = 0) to the finger roots at :attr:`SoftGripper.root_z_m` = TCP offset - finger
  length = 0.22 - 0.083 = 0.137 m. The frame coincides with tool0.
- ``finger_1`` .. ``finger_4``: two opposing pairs. The pairs close along tool0's y
  (the paper's push-grasp fingertip offset is along y); their centrelines are
  ``finger_spacing_m`` = W0 = 30 mm apart across y. The two fingers of a pair sit
  ``finger_pair_pitch_m`` apart along x; the datasheet gives no value, 30 mm is our
  assumption. Each finger's frame is at its root, axes parallel to tool0's, and the
  finger is a cylinder of length L = 83 mm along +z.
- ``tcp``: ``TCP_OFFSET_M`` = 0.22 m along tool0's z (the paper's tool centre point),
  the centre of the fingertips of the straight (unpressurised) fingers.

In the kinematic and collision model (planning) the fingers are rigid, straight and
fixed; their pneumatic bending (open up to Hmax = 33 mm at -80 kPa, closed up to
Hmin = 39 mm at 100 kPa) is simulated by :mod:`desk_tamp.sim.gripper_model` with the
dynamics fields below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.robot.bodies import FRAME_LINK_MASS_KG, Cylinder, LinkBody
from desk_tamp.robot.ur5e import TCP_LINK_NAME, TCP_OFFSET_M, origin_transform

GRIPPER_BODY_LINK_NAME = "gripper_body"
FINGER_NAMES: tuple[str, ...] = ("finger_1", "finger_2", "finger_3", "finger_4")
"""Fingers 1, 2 at +y of tool0 (closing towards -y), 3, 4 at -y; 1 and 3 at +x."""


@dataclass(frozen=True)
class SoftGripper:
    """The soft four-finger gripper: geometry (m, kg), bend range and dynamics (SI units).

    Geometry (the paper's figure and Rochu's datasheet unless noted):
    ``finger_spacing_m`` W0 = 30 mm between the opposing pairs; ``finger_pair_pitch_m``
    between the two fingers of a pair (30 mm, our assumption: not published);
    ``finger_length_m`` L = 83 mm; ``finger_radius_m`` 8 mm, the round cross-section of
    the collision model (the real finger is a ~16 mm wide bellows); ``open_deformation_m``
    Hmax = 33 mm at -80 kPa and ``closed_deformation_m`` Hmin = 39 mm at 100 kPa, the tip
    travel of a free finger; ``body_radius_m`` 40 mm hub; masses estimated
    (``body_mass_kg`` 0.5 for adapter + hub, ``finger_mass_kg`` 20 g each).

    Dynamics (used by the simulator; see :mod:`desk_tamp.sim.gripper_model` for the
    model): ``fingertip_force_n`` 3.0 N, the tip force of a finger held straight at
    100 kPa (Rochu publish none for this finger; 2-5 N is reported for pneumatic silicone
    fingers of ~80 mm at ~100 kPa); ``fingertip_friction`` 1.4, the Bullet friction
    factor of the silicone links (Bullet multiplies two bodies' factors: 1.4 x 0.63 =
    0.88 on paper, 1.4 x 0.5 = 0.70 on plastic, 1.4 x 0.7 = 0.98 on the table, silicone
    rubber's physical 0.7-0.9); ``fill_time_s`` 0.08 s, the first-order time constant of
    the fingers' pressure after a command (a full close in ~0.2-0.3 s, a soft gripper's
    actuation time); ``bend_damping_ratio`` 0.7 of the bend's critical damping (silicone
    is lossy; estimate). Axial compliance of the distal half: it slides up to
    ``slide_travel_m`` 15 mm into the finger against a spring of ``slide_stiffness_n_m``
    300 N/m preloaded by ``slide_preload_m`` 2 mm (0.6 N, more than the 0.1 N weight of
    the distal half, so the tip never droops), damped by ``slide_damping_n_s_m`` 1.5 N s/m
    (damping ratio ~0.4 for the 10 g distal half): a tip pressed 8 mm in pushes back with
    3 N, the finger's own actuation force, as a soft finger buckles rather than standing
    stiff.

    The fingertip pad (:attr:`has_pads`, off in :data:`SOFT_GRIPPER`, on in
    :data:`PADDED_GRIPPER`; the pry's "curling distal pad"): a thin silicone
    lip extending the round tip, ``pad_length_m`` 12 mm beyond it when straight,
    ``pad_thickness_m`` 1.5 mm (it must enter the paper's 3-7 mm spine gap),
    ``pad_width_m`` 5.5 mm on one side of the finger's width, ``pad_offset_m`` 3.25 mm
    from its centre along the bend axis (the four fingers are one part turned to face the
    centre, so opposing pads interleave and pass each other under a small object). It is
    hinged at the palm-side edge of the round tip's end (on the end face, so the lip
    never reaches into its own finger: :func:`desk_tamp.robot.urdf.ur5e_urdf`) and curls
    palm-ward under the pressure's bending moment, the same moment ``tau_p`` that bends
    the finger at its root (a pneumatic finger's pressure moment is uniform along it, and
    its last chambers curl its tip), against the lip's own elasticity
    (:attr:`pad_stiffness_nm_rad`, from ``silicone_modulus_pa`` 1.5 MPa, a Shore-40A
    silicone's Young's modulus): 100 kPa curls it to its stop square to the finger
    (``pad_curl_stop_rad``), -80 kPa holds it straight against the other stop, relaxed it
    yields to any touch. The stops are stiff (``pad_stop_torque_nm`` 1 N m, four times
    the pressure moment). ``pad_mass_kg`` 5 g: the lip itself weighs 0.1 g; ten times the
    finger links' mass ratio makes Bullet's solver drive the light lip through its stop,
    so the pad carries the mass of the silicone around its hinge (a numerical choice, it
    adds 1 % to a finger's weight).
    """

    finger_spacing_m: float = 0.030
    finger_pair_pitch_m: float = 0.030
    finger_length_m: float = 0.083
    finger_radius_m: float = 0.008
    open_deformation_m: float = 0.033
    closed_deformation_m: float = 0.039
    body_radius_m: float = 0.04
    body_mass_kg: float = 0.5
    finger_mass_kg: float = 0.02
    fingertip_force_n: float = 3.0
    fingertip_friction: float = 1.4
    fill_time_s: float = 0.08
    bend_damping_ratio: float = 0.7
    slide_travel_m: float = 0.015
    slide_stiffness_n_m: float = 300.0
    slide_preload_m: float = 0.002
    slide_damping_n_s_m: float = 1.5
    has_pads: bool = False
    pad_length_m: float = 0.012
    pad_thickness_m: float = 0.0015
    pad_width_m: float = 0.0055
    pad_offset_m: float = 0.00325
    pad_mass_kg: float = 0.005
    pad_curl_stop_rad: float = math.pi / 2
    silicone_modulus_pa: float = 1.5e6
    pad_stop_torque_nm: float = 1.0

    def __post_init__(self) -> None:
        for name in ("finger_spacing_m", "finger_pair_pitch_m", "finger_length_m",
                     "finger_radius_m", "open_deformation_m", "closed_deformation_m",
                     "body_radius_m", "body_mass_kg", "finger_mass_kg", "fingertip_force_n",
                     "fill_time_s", "slide_stiffness_n_m", "pad_length_m", "pad_thickness_m",
                     "pad_width_m", "pad_mass_kg", "pad_curl_stop_rad", "silicone_modulus_pa",
                     "pad_stop_torque_nm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"SoftGripper.{name}", f"{value}; valid: a positive number")
        for name in ("fingertip_friction", "bend_damping_ratio", "slide_travel_m",
                     "slide_preload_m", "slide_damping_n_s_m", "pad_offset_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"SoftGripper.{name}", f"{value}; valid: >= 0")
        for name in ("open_deformation_m", "closed_deformation_m"):
            if getattr(self, name) >= self.finger_length_m:
                raise InputError(f"SoftGripper.{name}",
                                 f"{getattr(self, name)} m; valid: below the finger length "
                                 f"{self.finger_length_m} m")
        if self.finger_length_m >= TCP_OFFSET_M:
            raise InputError("SoftGripper.finger_length_m",
                             f"{self.finger_length_m} m; valid: below the TCP offset "
                             f"{TCP_OFFSET_M} m")

    @property
    def root_z_m(self) -> float:
        """Height of the finger roots along tool0's z (m): TCP offset - finger length."""
        return TCP_OFFSET_M - self.finger_length_m

    @property
    def open_bend_rad(self) -> float:
        """Bend of a fully opened finger as a rigid-finger angle: -asin(Hmax / L) (rad)."""
        return -math.asin(self.open_deformation_m / self.finger_length_m)

    @property
    def closed_bend_rad(self) -> float:
        """Bend of a fully closed free finger: asin(Hmin / L) (rad)."""
        return math.asin(self.closed_deformation_m / self.finger_length_m)

    @property
    def bend_stiffness_nm_rad(self) -> float:
        """Elastic stiffness of the bend (N m / rad): a finger held straight at 100 kPa
        pushes with ``fingertip_force_n`` at its tip, and free it rests at the closed bend,
        so K = F L / asin(Hmin / L)."""
        return self.fingertip_force_n * self.finger_length_m / self.closed_bend_rad

    @property
    def pad_stiffness_nm_rad(self) -> float:
        """Elastic stiffness of the pad's curl (N m / rad): a silicone plate bent over its
        length, E w t³ / (12 l)."""
        return (self.silicone_modulus_pa * self.pad_width_m * self.pad_thickness_m ** 3
                / (12.0 * self.pad_length_m))

    @property
    def pad_under_tip_m(self) -> float:
        """How far a curled (square) pad stands the round tip's end off a surface (m)."""
        return self.pad_thickness_m if self.has_pads else 0.0

    @property
    def open_tip_span_m(self) -> float:
        """Distance between the two open (splayed) fingertips across the closing axis (m):
        W0 + 2 L sin(open bend) = W0 + 2 Hmax."""
        return self.finger_spacing_m + 2.0 * self.open_deformation_m

    @property
    def finger_roots_xy_tool0_m(self) -> tuple[tuple[str, float, float], ...]:
        """(link name, x, y) of each finger root in tool0's frame (m); fingers 1, 2 at +y."""
        px, sy = self.finger_pair_pitch_m / 2, self.finger_spacing_m / 2
        return ((FINGER_NAMES[0], px, sy), (FINGER_NAMES[1], -px, sy),
                (FINGER_NAMES[2], px, -sy), (FINGER_NAMES[3], -px, -sy))


SOFT_GRIPPER = SoftGripper()
"""The paper's gripper (Rochu GC-4FMA6V5/LS1 as the fields' defaults document)."""
PADDED_GRIPPER = SoftGripper(has_pads=True)
"""The same gripper with the fingertip pads the pry needs (see ``has_pads``): it pries
books in physics, and costs the rulers their holder placement (``docs/pry.md``)."""


@dataclass(frozen=True)
class FixedJoint:
    """A fixed joint: ``child``'s frame at ``xyz_m`` / ``rpy_rad`` in ``parent``'s frame."""

    name: str
    parent: str
    child: str
    xyz_m: tuple[float, float, float]
    rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)


def gripper_fixed_joints(gripper: SoftGripper = SOFT_GRIPPER) -> tuple[FixedJoint, ...]:
    """The gripper's fixed joints, parents before children, all rooted at ``tool0``."""
    joints = [FixedJoint("gripper_mount_joint", "tool0", GRIPPER_BODY_LINK_NAME, (0.0, 0.0, 0.0))]
    joints += [
        FixedJoint(f"{name}_joint", GRIPPER_BODY_LINK_NAME, name, (x, y, gripper.root_z_m))
        for name, x, y in gripper.finger_roots_xy_tool0_m
    ]
    joints.append(FixedJoint("tcp_joint", "tool0", TCP_LINK_NAME, (0.0, 0.0, TCP_OFFSET_M)))
    return tuple(joints)


def gripper_link_bodies(gripper: SoftGripper = SOFT_GRIPPER) -> tuple[LinkBody, ...]:
    """Collision/inertial bodies of gripper_body, the four fingers and the tcp frame."""
    root = gripper.root_z_m
    body = LinkBody(
        GRIPPER_BODY_LINK_NAME,
        gripper.body_mass_kg,
        (Cylinder((0.0, 0.0, root / 2), gripper.body_radius_m, root),),
    )
    length = gripper.finger_length_m
    finger = (Cylinder((0.0, 0.0, length / 2), gripper.finger_radius_m, length),)
    fingers = tuple(LinkBody(name, gripper.finger_mass_kg, finger) for name in FINGER_NAMES)
    return (body, *fingers, LinkBody(TCP_LINK_NAME, FRAME_LINK_MASS_KG))


def gripper_link_frames(T_base_tool0: ArrayLike, gripper: SoftGripper = SOFT_GRIPPER,
                        ) -> dict[str, NDArray[np.float64]]:
    """``T_base_link`` (4x4, m) of every gripper link (and tcp) given ``T_base_tool0``.

    Arrays are fresh and read-only.
    """
    T_tool0 = np.asarray(T_base_tool0, dtype=np.float64)
    frames: dict[str, NDArray[np.float64]] = {"tool0": T_tool0}
    for joint in gripper_fixed_joints(gripper):
        frames[joint.child] = frames[joint.parent] @ origin_transform(
            xyz_m=joint.xyz_m, rpy_rad=joint.rpy_rad
        )
    del frames["tool0"]
    for T in frames.values():
        T.setflags(write=False)
    return frames
