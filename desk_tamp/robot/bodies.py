"""Collision and inertial bodies of the UR5e links, as link-frame cylinders.

Each physical link is a small union of solid cylinders expressed in its URDF link frame
(see :mod:`desk_tamp.robot.ur5e` for where those frames sit). The same cylinders are the
URDF's collision (and visual) geometry and, with the link's published mass spread over
them by volume, its inertia; a collision checker can reuse them directly.

The envelopes are approximate but conservative: housing radii 60 mm (shoulder, elbow)
and 45 mm (wrists), following the arm's real side offsets (upper-arm tube 0.138 m along
joint 2's axis, forearm 7 mm, as in UR's ``ur_description`` model) rather than the DH
skeleton, which puts every link in one plane.

Masses (kg) are Universal Robots' published link masses (3.761, 8.058, 2.846, 1.37, 1.3,
0.365); the base gets 2.9 kg so the arm totals the datasheet's 20.6 kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import InputError
from desk_tamp.robot.ur5e import DH_A_M, DH_D_M

# A frame-only link (tool0, tcp) still needs an inertial for simulators: this much.
FRAME_LINK_MASS_KG = 1e-3
_FRAME_LINK_INERTIA_KG_M2 = 1e-8

_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder in a link frame: centre (m), radius (m), length (m), axis.

    ``axis`` names the link-frame axis the cylinder runs along: ``"x"``, ``"y"`` or ``"z"``.
    """

    center_m: tuple[float, float, float]
    radius_m: float
    length_m: float
    axis: str = "z"

    def __post_init__(self) -> None:
        if self.axis not in _AXES:
            raise InputError("Cylinder.axis", f"{self.axis!r} is not one of {_AXES}")
        if self.radius_m <= 0.0 or self.length_m <= 0.0:
            raise InputError("Cylinder.radius_m", "radius_m and length_m must be positive")

    @property
    def rpy_rad(self) -> tuple[float, float, float]:
        """URDF roll-pitch-yaw (rad) turning a z-aligned cylinder onto ``axis``."""
        return {"x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}[
            self.axis
        ]

    @property
    def volume_m3(self) -> float:
        """Volume in m^3."""
        return math.pi * self.radius_m**2 * self.length_m

    def inertia_about_center(self, mass_kg: float) -> NDArray[np.float64]:
        """3x3 inertia tensor (kg m^2) about the centre, in link-frame axes."""
        axial = 0.5 * mass_kg * self.radius_m**2
        transverse = mass_kg * (3.0 * self.radius_m**2 + self.length_m**2) / 12.0
        diagonal = [transverse, transverse, transverse]
        diagonal[_AXES.index(self.axis)] = axial
        return np.diag(diagonal)


@dataclass(frozen=True)
class LinkBody:
    """A link's mass (kg) and its cylinders; no cylinders means a frame-only link."""

    link_name: str
    mass_kg: float
    cylinders: tuple[Cylinder, ...] = ()

    def inertial(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(com_m, inertia_kg_m2)``: centre of mass (3,) and 3x3 tensor about it.

        Mass is spread over the cylinders in proportion to their volumes (overlaps are
        counted twice, an acceptable approximation for a rigid link's dynamics).
        """
        if not self.cylinders:
            return np.zeros(3), np.eye(3) * _FRAME_LINK_INERTIA_KG_M2
        volumes = np.array([c.volume_m3 for c in self.cylinders])
        masses = self.mass_kg * volumes / volumes.sum()
        centers = np.array([c.center_m for c in self.cylinders])
        com = masses @ centers / self.mass_kg
        inertia = np.zeros((3, 3))
        for cylinder, mass, center in zip(self.cylinders, masses, centers, strict=True):
            d = center - com
            inertia += cylinder.inertia_about_center(mass) + mass * (
                np.dot(d, d) * np.eye(3) - np.outer(d, d)
            )
        return com, inertia


def ur5e_link_bodies() -> tuple[LinkBody, ...]:
    """Bodies of the arm links base_link ... wrist_3_link and the frame link tool0.

    Geometry in each URDF link frame (z along the link's own joint axis):
    base and shoulder are vertical housings around joint 1; the shoulder also holds joint
    2's housing (along its -y, which is joint 2's axis); upper arm and forearm are tubes
    along -x to the next joint, offset along z by the real arm's side offsets, with the
    elbow housing on the upper arm; the wrists are housings along their own joint axes.
    """
    d1, d5, d6 = DH_D_M[0], DH_D_M[4], DH_D_M[5]
    a2, a3 = abs(DH_A_M[1]), abs(DH_A_M[2])  # the tubes run along -x
    shoulder_offset, elbow_offset = 0.138, 0.007
    return (
        LinkBody("base_link", 2.9, (Cylinder((0.0, 0.0, 0.045), 0.076, 0.09),)),
        LinkBody(
            "shoulder_link",
            3.761,
            (
                Cylinder((0.0, 0.0, 0.125), 0.06, 0.07),
                Cylinder((0.0, -0.065, d1), 0.06, 0.25, "y"),
            ),
        ),
        LinkBody(
            "upper_arm_link",
            8.058,
            (
                Cylinder((-a2 / 2, 0.0, shoulder_offset), 0.054, a2 - 0.1, "x"),
                Cylinder((-a2, 0.0, 0.075), 0.06, 0.25),
            ),
        ),
        LinkBody(
            "forearm_link",
            2.846,
            (Cylinder((-a3 / 2 - 0.02, 0.0, elbow_offset), 0.042, a3 - 0.1, "x"),),
        ),
        LinkBody("wrist_1_link", 1.37, (Cylinder((0.0, 0.0, 0.085), 0.045, 0.19),)),
        LinkBody("wrist_2_link", 1.3, (Cylinder((0.0, 0.0, d5 / 2), 0.045, d5 + 0.09),)),
        LinkBody("wrist_3_link", 0.365, (Cylinder((0.0, 0.0, d6 / 2 + 0.01), 0.04, d6 - 0.02),)),
        LinkBody("tool0", FRAME_LINK_MASS_KG),
    )
