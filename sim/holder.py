"""The pen holder: a static, hollow cup (a base disc and a ring of wall boxes).

The scene's ``PenHolder`` gives the cup's OUTER radius and its height above the table.
The cup has a ``CUP_WALL_M`` wall (:mod:`desk_tamp.scene.model`) made of
:data:`WALL_SEGMENTS` boxes whose outer faces are tangent to the outer radius (a 24-gon;
the corners poke out by R (1/cos(pi/24) - 1) = 0.4 mm at R = 45 mm) and a base disc of
``CUP_FLOOR_M``.
Objects dropped in land on the base and lean on the wall.
"""

from __future__ import annotations

import math

import pybullet
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.scene.model import CUP_FLOOR_M, CUP_WALL_M, PenHolder
from desk_tamp.sim.compound import PrimitiveShape, create_compound_body
from desk_tamp.sim.materials import HOLDER_MATERIAL, apply_friction
from desk_tamp.viz.colours import HOLDER_RGBA

WALL_SEGMENTS = 24


def holder_inner_radius_m(holder: PenHolder) -> float:
    """Radius of the cup's inside (m)."""
    return holder.radius_m - CUP_WALL_M


def holder_floor_z_m(holder: PenHolder, table_top_z_m: float) -> float:
    """Height of the cup's inside floor (m)."""
    return table_top_z_m + CUP_FLOOR_M


def holder_shapes(holder: PenHolder) -> tuple[PrimitiveShape, ...]:
    """The cup's shapes in its body frame (origin on the table top at the cup's axis, m):
    the base disc, then the :data:`WALL_SEGMENTS` wall boxes."""
    r_out = holder.radius_m
    half_angle = math.pi / WALL_SEGMENTS
    r_mid = r_out - CUP_WALL_M / 2.0
    tangential_half = r_out * math.tan(half_angle)
    # The walls reach down through the base and the base out to the walls' outer face:
    # no seam at the inside corner for a thin ruler's foot to slip through.
    wall_h = holder.height_m
    shapes = [PrimitiveShape(pybullet.GEOM_CYLINDER, (0.0, 0.0, CUP_FLOOR_M / 2.0),
                             radius_m=r_out, length_m=CUP_FLOOR_M)]
    for i in range(WALL_SEGMENTS):
        a = 2.0 * half_angle * i
        shapes.append(PrimitiveShape(
            pybullet.GEOM_BOX, (r_mid * math.cos(a), r_mid * math.sin(a), wall_h / 2.0),
            orientation=(0.0, 0.0, math.sin(a / 2.0), math.cos(a / 2.0)),
            half_extents_m=(CUP_WALL_M / 2.0, tangential_half, wall_h / 2.0)))
    return tuple(shapes)


def build_holder(bc: BulletClient, holder: PenHolder, *, table_top_z_m: float) -> int:
    """Create the static cup standing on the table top; returns its body id.

    The 25 shapes are split over the base and one fixed link
    (:func:`desk_tamp.sim.compound.create_compound_body`): pybullet keeps at most 16
    shapes per compound, and the read-back count is checked there.
    """
    body = create_compound_body(bc, holder_shapes(holder),
                                base_position_m=(holder.x_m, holder.y_m, table_top_z_m),
                                rgba=HOLDER_RGBA)
    for link in range(-1, bc.getNumJoints(body)):
        apply_friction(bc, body, link, HOLDER_MATERIAL, scale=1.0)
    return body
