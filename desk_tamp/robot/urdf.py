"""URDF of the UR5e (and its soft gripper) generated from the DH model.

Joint ``i`` has its origin at the fixed part ``Tz(d) Tx(a) Rx(alpha)`` of DH row ``i-1``
(identity for joint 1) and turns about its local z; the fixed joint to ``tool0`` carries
DH row 6's fixed part. The URDF's forward kinematics is therefore the DH forward
kinematics of :mod:`desk_tamp.robot.ur5e`, link frame by link frame
(:func:`desk_tamp.robot.ur5e.link_frames`,
:func:`desk_tamp.robot.gripper.gripper_link_frames`).

Every physical link has cylinder collision and visual geometry and an inertial in
principal axes (:mod:`desk_tamp.robot.bodies`). The frame links ``tool0`` and ``tcp`` have
a negligible inertial and no geometry: tool0 is the flange face (wrist_3's cylinder ends
there) and a body at the tcp would collide with every grasped object. Joint limits carry
position, velocity (rad/s) and rated effort (N m); URDF has no acceleration field.
Nothing is generated at import time.

With ``compliant_fingers=True`` the fingers become movable (see
:func:`compliant_finger_joint_names`): each finger is a proximal link ``finger_k_base``
on an actuated revolute *bend* joint at its root, turning about tool0's x axis (positive
= closing: fingers 1, 2 at +y tip towards -y, fingers 3, 4 at -y towards +y), and a
distal link ``finger_k`` on a passive prismatic *slide* joint at mid-finger along the
finger's axis, which lets a fingertip pressed against a surface retract up to
``SoftGripper.slide_travel_m`` (a simulator holds it out with a spring). The bend limits
are the Rochu tip deformations as rigid-finger angles (``SoftGripper.open_bend_rad`` =
-asin(Hmax / L) = -asin(33 / 83), ``closed_bend_rad`` = asin(39 / 83)). Both halves are cylinders of
the finger's radius; the distal one's flat end is the straight finger's tip (the tcp
plane), so a fingertip squeezing a thin object on the table touches it with its side,
at the object's own height, with a horizontal contact normal.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from desk_tamp.robot.bodies import Cylinder, LinkBody, ur5e_link_bodies
from desk_tamp.robot.gripper import (
    GRIPPER_BODY_LINK_NAME,
    SOFT_GRIPPER,
    FixedJoint,
    SoftGripper,
    gripper_fixed_joints,
    gripper_link_bodies,
)
from desk_tamp.robot.ur5e import (
    ARM_JOINT_NAMES,
    ARM_LINK_NAMES,
    JOINT_EFFORT_MAX_NM,
    N_JOINTS,
    JointLimits,
    dh_fixed_origin,
)

_ARM_COLOR = ("ur_grey", "0.7 0.7 0.7 1")
_GRIPPER_COLOR = ("gripper_black", "0.15 0.15 0.15 1")
_FINGER_COLOR = ("finger_white", "0.95 0.95 0.92 1")

# Nominal limits written into the URDF; a simulator applies its own force model.
_FINGER_BEND_EFFORT_NM = 1.0
_FINGER_BEND_VELOCITY_RAD_S = 10.0
_FINGER_SLIDE_EFFORT_N = 10.0
_FINGER_SLIDE_VELOCITY_M_S = 1.0


def _num(value: float) -> str:
    """Shortest decimal that round-trips the float exactly."""
    return repr(float(value))


def _vec(values: Iterable[float]) -> str:
    return " ".join(_num(v) for v in values)


def _origin(parent: ET.Element, xyz: Sequence[float], rpy: Sequence[float]) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(xyz), rpy=_vec(rpy))


def _principal_inertial(body: LinkBody) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(com_m, rpy_rad, principal_moments_kg_m2)`` of a body's inertial."""
    com, inertia = body.inertial()
    off_diagonal = inertia - np.diag(np.diag(inertia))
    if np.max(np.abs(off_diagonal)) <= 1e-12 * np.trace(inertia):
        return com, np.zeros(3), np.diag(inertia)
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    # Of the three cyclic orderings of the principal axes (all right-handed), take the one
    # farthest from roll-pitch-yaw's gimbal lock (pitch = +-pi/2, i.e. |R[2, 0]| = 1).
    best = min(range(3), key=lambda k: abs(np.roll(axes, k, axis=1)[2, 0]))
    axes, moments = np.roll(axes, best, axis=1), np.roll(moments, best)
    return com, Rotation.from_matrix(axes).as_euler("xyz"), moments


def _link(robot: ET.Element, body: LinkBody, material: str) -> None:
    link = ET.SubElement(robot, "link", name=body.link_name)
    inertial = ET.SubElement(link, "inertial")
    com, rpy, moments = _principal_inertial(body)
    _origin(inertial, com, rpy)
    ET.SubElement(inertial, "mass", value=_num(body.mass_kg))
    ET.SubElement(
        inertial,
        "inertia",
        ixx=_num(moments[0]),
        ixy="0",
        ixz="0",
        iyy=_num(moments[1]),
        iyz="0",
        izz=_num(moments[2]),
    )
    for tag in ("visual", "collision"):
        for cylinder in body.cylinders:
            element = ET.SubElement(link, tag)
            _origin(element, cylinder.center_m, cylinder.rpy_rad)
            geometry = ET.SubElement(element, "geometry")
            ET.SubElement(
                geometry,
                "cylinder",
                radius=_num(cylinder.radius_m),
                length=_num(cylinder.length_m),
            )
            if tag == "visual":
                ET.SubElement(element, "material", name=material)


def _fixed_joint(robot: ET.Element, joint: FixedJoint) -> None:
    element = ET.SubElement(robot, "joint", name=joint.name, type="fixed")
    _origin(element, joint.xyz_m, joint.rpy_rad)
    ET.SubElement(element, "parent", link=joint.parent)
    ET.SubElement(element, "child", link=joint.child)


def compliant_finger_joint_names(finger: str) -> tuple[str, str]:
    """``(bend joint, slide joint)`` names of ``finger`` ("finger_1" .. "finger_4")."""
    return f"{finger}_bend_joint", f"{finger}_slide_joint"


def _compliant_finger(robot: ET.Element, finger: str, x_m: float, y_m: float, *,
                      gripper: SoftGripper) -> None:
    """Links and joints of one movable finger (see the module docstring)."""
    half = gripper.finger_length_m / 2
    r = gripper.finger_radius_m
    proximal = (Cylinder((0.0, 0.0, half / 2), r, half),)
    base = LinkBody(f"{finger}_base", gripper.finger_mass_kg / 2, proximal)
    _link(robot, base, _FINGER_COLOR[0])
    # Distal half: a cylinder from mid-finger to the flat tip (the straight finger's tcp).
    tip = LinkBody(finger, gripper.finger_mass_kg / 2,
                   (Cylinder((0.0, 0.0, half / 2), r, half),))
    _link(robot, tip, _FINGER_COLOR[0])
    bend_name, slide_name = compliant_finger_joint_names(finger)
    # Positive bend closes: +y fingers turn about +x (tip to -y), -y fingers about -x.
    bend = ET.SubElement(robot, "joint", name=bend_name, type="revolute")
    _origin(bend, (x_m, y_m, gripper.root_z_m), (0.0, 0.0, 0.0))
    ET.SubElement(bend, "parent", link=GRIPPER_BODY_LINK_NAME)
    ET.SubElement(bend, "child", link=base.link_name)
    ET.SubElement(bend, "axis", xyz="1 0 0" if y_m > 0.0 else "-1 0 0")
    ET.SubElement(
        bend,
        "limit",
        lower=_num(gripper.open_bend_rad),
        upper=_num(gripper.closed_bend_rad),
        effort=_num(_FINGER_BEND_EFFORT_NM),
        velocity=_num(_FINGER_BEND_VELOCITY_RAD_S),
    )
    slide = ET.SubElement(robot, "joint", name=slide_name, type="prismatic")
    _origin(slide, (0.0, 0.0, half), (0.0, 0.0, 0.0))
    ET.SubElement(slide, "parent", link=base.link_name)
    ET.SubElement(slide, "child", link=finger)
    ET.SubElement(slide, "axis", xyz="0 0 1")
    ET.SubElement(
        slide,
        "limit",
        lower=_num(-gripper.slide_travel_m),
        upper=_num(0.0),
        effort=_num(_FINGER_SLIDE_EFFORT_N),
        velocity=_num(_FINGER_SLIDE_VELOCITY_M_S),
    )


HULL_MARGIN_M = 0.001
"""How far pybullet's collision shape of a URDF cylinder reaches beyond the cylinder (m):
pybullet loads it as a convex hull with its URDF importer's default collision margin of
1 mm; measured, a finger's closest points lie at its radius + 1 mm and 1 mm beyond its
end face."""


def pad_joint_name(finger: str) -> str:
    """The curl joint of ``finger``'s fingertip pad."""
    return f"{finger}_pad_joint"


def _pad(robot: ET.Element, finger: str, y_m: float, *, gripper: SoftGripper) -> None:
    """The fingertip pad (``SoftGripper``): a thin plate on the distal link, hinged at the
    palm-side edge of the round tip's end, straight along the finger at zero curl, curling
    palm-ward about the bend axis up to its stop. The hinge line lies on the end face as
    pybullet collides it (the cylinder's end plus :data:`HULL_MARGIN_M`), so at no curl
    between its stops does the plate reach into its finger's cylinder (curled square it
    reaches half its thickness into the margin). A child link does not collide with its
    parent: with the hinge inside the cylinder's end (as it was) the curled plate
    overlapped it, and a block pinched at the lip's hinge stayed held longer after the
    release (issue 12, ``docs/pry.md``)."""
    g = gripper
    palm = -1.0 if y_m > 0.0 else 1.0
    axis = 1.0 if y_m > 0.0 else -1.0
    link = ET.SubElement(robot, "link", name=f"{finger}_pad")
    inertial = ET.SubElement(link, "inertial")
    _origin(inertial, (0.0, 0.0, g.pad_length_m / 2), (0.0, 0.0, 0.0))
    ET.SubElement(inertial, "mass", value=_num(g.pad_mass_kg))
    w, t, length = g.pad_width_m, g.pad_thickness_m, g.pad_length_m
    ET.SubElement(inertial, "inertia", ixx=_num(g.pad_mass_kg * (length ** 2 + t ** 2) / 12),
                  ixy="0", ixz="0", iyy=_num(g.pad_mass_kg * (length ** 2 + w ** 2) / 12),
                  iyz="0", izz=_num(g.pad_mass_kg * (w ** 2 + t ** 2) / 12))
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        _origin(element, (0.0, 0.0, length / 2), (0.0, 0.0, 0.0))
        geometry = ET.SubElement(element, "geometry")
        ET.SubElement(geometry, "box", size=_vec((w, t, length)))
        if tag == "visual":
            ET.SubElement(element, "material", name=_FINGER_COLOR[0])
    joint = ET.SubElement(robot, "joint", name=pad_joint_name(finger), type="revolute")
    _origin(joint, (axis * g.pad_offset_m, palm * (g.finger_radius_m - t / 2),
                    g.finger_length_m / 2 + HULL_MARGIN_M),
            (0.0, 0.0, 0.0))
    ET.SubElement(joint, "parent", link=finger)
    ET.SubElement(joint, "child", link=f"{finger}_pad")
    ET.SubElement(joint, "axis", xyz=_vec((axis, 0.0, 0.0)))
    ET.SubElement(joint, "limit", lower="0", upper=_num(g.pad_curl_stop_rad),
                  effort=_num(g.pad_stop_torque_nm), velocity=_num(_FINGER_BEND_VELOCITY_RAD_S))


def _material_name(link_name: str) -> str:
    if link_name.startswith("finger"):
        return _FINGER_COLOR[0]
    if link_name in ARM_LINK_NAMES:
        return _ARM_COLOR[0]
    return _GRIPPER_COLOR[0]


def ur5e_urdf(
    *,
    with_gripper: bool = True,
    limits: JointLimits | None = None,
    robot_name: str = "ur5e",
    compliant_fingers: bool = False,
    gripper: SoftGripper = SOFT_GRIPPER,
) -> str:
    """URDF text of the UR5e built from its DH parameters, optionally with the gripper.

    Links: base_link, shoulder_link, upper_arm_link, forearm_link, wrist_1_link,
    wrist_2_link, wrist_3_link, tool0 and, ``with_gripper``, gripper_body, finger_1..4
    (fixed joints) and tcp (0.22 m along tool0's z). Revolute joint limits come from
    ``limits`` (default :meth:`JointLimits.ur5e_default`); lengths in m, angles in rad.
    ``compliant_fingers`` (with the gripper only) replaces each fixed finger by a bend
    joint, a proximal link ``finger_k_base``, a slide joint and the distal ``finger_k``
    (module docstring); the default output is unchanged. ``gripper`` is the gripper's
    one description (:class:`desk_tamp.robot.gripper.SoftGripper`).
    """
    lim = JointLimits.ur5e_default() if limits is None else limits
    compliant = with_gripper and compliant_fingers
    movable = {name for name, _, _ in gripper.finger_roots_xy_tool0_m} if compliant else set()
    robot = ET.Element("robot", name=robot_name)
    colors = [_ARM_COLOR] + ([_GRIPPER_COLOR, _FINGER_COLOR] if with_gripper else [])
    for name, rgba in colors:
        ET.SubElement(ET.SubElement(robot, "material", name=name), "color", rgba=rgba)
    bodies = list(ur5e_link_bodies()) + (list(gripper_link_bodies(gripper)) if with_gripper
                                         else [])
    for body in bodies:
        if body.link_name not in movable:
            _link(robot, body, _material_name(body.link_name))
    for i in range(N_JOINTS):
        joint = ET.SubElement(robot, "joint", name=ARM_JOINT_NAMES[i], type="revolute")
        xyz, rpy = dh_fixed_origin(i - 1) if i > 0 else ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        _origin(joint, xyz, rpy)
        ET.SubElement(joint, "parent", link=ARM_LINK_NAMES[i])
        ET.SubElement(joint, "child", link=ARM_LINK_NAMES[i + 1])
        ET.SubElement(joint, "axis", xyz="0 0 1")
        ET.SubElement(
            joint,
            "limit",
            lower=_num(lim.position_min[i]),
            upper=_num(lim.position_max[i]),
            effort=_num(JOINT_EFFORT_MAX_NM[i]),
            velocity=_num(lim.velocity_max[i]),
        )
    xyz, rpy = dh_fixed_origin(N_JOINTS - 1)
    _fixed_joint(robot, FixedJoint("tool0_joint", ARM_LINK_NAMES[-2], ARM_LINK_NAMES[-1], xyz, rpy))
    if with_gripper:
        for fixed in gripper_fixed_joints(gripper):
            if fixed.child not in movable:
                _fixed_joint(robot, fixed)
    if compliant:
        for name, x, y in gripper.finger_roots_xy_tool0_m:
            _compliant_finger(robot, name, x, y, gripper=gripper)
            if gripper.has_pads:
                _pad(robot, name, y, gripper=gripper)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_urdf(
    path: str | Path, *, with_gripper: bool = True, limits: JointLimits | None = None
) -> Path:
    """Write :func:`ur5e_urdf` to ``path`` (parent folders created); return the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(ur5e_urdf(with_gripper=with_gripper, limits=limits), encoding="utf-8")
    return out


def packaged_urdf_path() -> Path:
    """Path of the checked-in copy of ``ur5e_urdf()`` (with gripper, default limits).

    Regenerate it with ``python -c "from desk_tamp.robot.urdf import *;
    write_urdf(packaged_urdf_path())"``; a test keeps it in sync.
    """
    return Path(__file__).with_name("ur5e_soft_gripper.urdf")
