"""The one gripper description: validation, derived values, and every consumer reading it."""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

import pytest

from desk_tamp.errors import InputError
from desk_tamp.robot.gripper import SOFT_GRIPPER, gripper_link_bodies
from desk_tamp.robot.ur5e import TCP_OFFSET_M
from desk_tamp.robot.urdf import ur5e_urdf


def test_the_default_is_the_papers_gripper():
    g = SOFT_GRIPPER
    assert (g.finger_spacing_m, g.finger_length_m) == (0.030, 0.083)          # W0, L
    assert (g.open_deformation_m, g.closed_deformation_m) == (0.033, 0.039)   # Hmax, Hmin
    assert g.root_z_m == pytest.approx(TCP_OFFSET_M - 0.083)
    assert g.open_bend_rad == pytest.approx(-math.asin(33 / 83))
    assert g.closed_bend_rad == pytest.approx(math.asin(39 / 83))
    # A finger held straight at 100 kPa pushes with the tip force: K * closed bend = F * L.
    assert g.bend_stiffness_nm_rad * g.closed_bend_rad == pytest.approx(3.0 * 0.083)
    assert g.open_tip_span_m == pytest.approx(0.096)


@pytest.mark.parametrize("field, value", [
    ("finger_length_m", 0.0), ("finger_radius_m", -0.001), ("fingertip_force_n", math.nan),
    ("open_deformation_m", 0.09), ("fingertip_friction", -1.0), ("finger_length_m", 0.3),
])
def test_an_impossible_gripper_is_rejected_naming_the_field(field, value):
    with pytest.raises(InputError, match=f"SoftGripper.{field}"):
        dataclasses.replace(SOFT_GRIPPER, **{field: value})


def test_a_change_of_finger_is_a_change_of_the_one_value():
    longer = dataclasses.replace(SOFT_GRIPPER, finger_length_m=0.095, finger_radius_m=0.009)
    bodies = {b.link_name: b for b in gripper_link_bodies(longer)}
    assert bodies["finger_1"].cylinders[0].length_m == 0.095
    root = ET.fromstring(ur5e_urdf(compliant_fingers=True, gripper=longer))
    bend = root.find("joint[@name='finger_1_bend_joint']")
    assert float(bend.find("origin").get("xyz").split()[2]) == pytest.approx(longer.root_z_m)
    assert float(bend.find("limit").get("upper")) == pytest.approx(longer.closed_bend_rad)
    radii = {float(c.get("radius")) for c in root.iter("cylinder")
             if c is not None and c.get("radius") is not None}
    assert 0.009 in radii and SOFT_GRIPPER.finger_radius_m not in radii
