"""Bodies made of many primitive shapes, built so that pybullet keeps every one of them.

pybullet silently keeps at most 16 shapes of one ``createCollisionShapeArray`` /
``createVisualShapeArray`` call (``MAX_COMPOUND_COLLISION_SHAPES`` in its shared-memory
header) and drops the rest without an error: a 25-shape pen holder once lost 135° of its
wall that way. :func:`create_compound_body` therefore splits a shape list into groups of
at most :data:`MAX_SHAPES_PER_LINK` and gives each group its own link, attached to the
base by a fixed joint at the base's origin (so every shape keeps the position it was
given in the body frame), and then reads the body back and raises if pybullet holds
fewer collision shapes than were asked for.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import pybullet
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.errors import DeskTampError

MAX_SHAPES_PER_LINK = 16
"""pybullet's ``MAX_COMPOUND_COLLISION_SHAPES`` (SharedMemoryPublic.h, pybullet 3.2)."""


@dataclass(frozen=True)
class PrimitiveShape:
    """One box or cylinder of a compound body, in the body frame (m).

    ``half_extents_m`` is used by boxes, ``radius_m`` and ``length_m`` by cylinders
    (axis along the shape frame's z); ``orientation`` is a quaternion (x, y, z, w).
    """

    kind: int  # pybullet.GEOM_BOX or pybullet.GEOM_CYLINDER
    position_m: tuple[float, float, float]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    half_extents_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius_m: float = 0.0
    length_m: float = 0.0


class CompoundBuildError(DeskTampError):
    """pybullet holds fewer shapes than a compound body was built with (the package's
    exception root, :class:`~desk_tamp.errors.DeskTampError`)."""


def _arrays(bc: BulletClient, shapes: Sequence[PrimitiveShape],
            rgba: tuple[float, float, float, float]) -> tuple[int, int]:
    kwargs = {
        "shapeTypes": [s.kind for s in shapes],
        "radii": [s.radius_m for s in shapes],
        "halfExtents": [list(s.half_extents_m) for s in shapes],
        "lengths": [s.length_m for s in shapes],
    }
    col = bc.createCollisionShapeArray(
        **kwargs, collisionFramePositions=[list(s.position_m) for s in shapes],
        collisionFrameOrientations=[list(s.orientation) for s in shapes])
    vis = bc.createVisualShapeArray(
        **kwargs, visualFramePositions=[list(s.position_m) for s in shapes],
        visualFrameOrientations=[list(s.orientation) for s in shapes],
        rgbaColors=[list(rgba)] * len(shapes))
    return col, vis


def collision_shape_count(bc: BulletClient, body_id: int) -> int:
    """Number of collision shapes pybullet holds for ``body_id``, over the base and all links."""
    return sum(len(bc.getCollisionShapeData(body_id, link))
               for link in range(-1, bc.getNumJoints(body_id)))


def create_compound_body(bc: BulletClient, shapes: Sequence[PrimitiveShape], *,
                         base_position_m: Sequence[float],
                         base_orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
                         rgba: tuple[float, float, float, float] = (0.5, 0.5, 0.5, 1.0),
                         ) -> int:
    """A static body (mass 0) made of ``shapes`` (body frame, m); returns its body id.

    Shapes beyond the first :data:`MAX_SHAPES_PER_LINK` go to extra links on fixed joints
    at the base's origin. Raises :class:`CompoundBuildError` when the body read back holds
    fewer collision shapes than ``shapes``.
    """
    if not shapes:
        raise ValueError("a compound body needs at least one shape")
    groups = [shapes[i:i + MAX_SHAPES_PER_LINK]
              for i in range(0, len(shapes), MAX_SHAPES_PER_LINK)]
    base_col, base_vis = _arrays(bc, groups[0], rgba)
    links = [_arrays(bc, group, rgba) for group in groups[1:]]
    n = len(links)
    body = bc.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=base_col, baseVisualShapeIndex=base_vis,
        basePosition=list(base_position_m), baseOrientation=list(base_orientation),
        linkMasses=[0.0] * n,
        linkCollisionShapeIndices=[col for col, _ in links],
        linkVisualShapeIndices=[vis for _, vis in links],
        linkPositions=[[0.0, 0.0, 0.0]] * n,
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
        linkInertialFramePositions=[[0.0, 0.0, 0.0]] * n,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
        linkParentIndices=[0] * n,
        linkJointTypes=[pybullet.JOINT_FIXED] * n,
        linkJointAxis=[[0.0, 0.0, 1.0]] * n,
    )
    held = collision_shape_count(bc, body)
    if held != len(shapes):
        raise CompoundBuildError(f"pybullet holds {held} of the {len(shapes)} shapes of a "
                                 "compound body")
    return body
