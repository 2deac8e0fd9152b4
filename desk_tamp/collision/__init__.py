"""Collision checking with python-fcl: a desk scene, the UR5e and its soft gripper.

Build a :class:`CollisionWorld` from a :class:`~desk_tamp.scene.Scene` and query
configurations with :meth:`CollisionWorld.in_collision` and
:meth:`CollisionWorld.min_distance`. Contact-rich primitives declare the contacts they
need with :class:`AllowedContacts`; everything else must stay clear.
"""

from desk_tamp.collision.allowed import NO_CONTACTS, AllowedContacts
from desk_tamp.collision.environment import (
    TABLE_THICKNESS_M,
    BoxShape,
    CylinderShape,
    PrismShape,
    environment_shapes,
)
from desk_tamp.collision.robot_geometry import excluded_self_pairs, robot_link_names
from desk_tamp.collision.world import (
    ALWAYS_ALLOWED,
    CollisionQueryError,
    CollisionReport,
    CollisionWorld,
    DistanceReport,
)

__all__ = [
    "ALWAYS_ALLOWED",
    "NO_CONTACTS",
    "TABLE_THICKNESS_M",
    "AllowedContacts",
    "BoxShape",
    "CollisionQueryError",
    "CollisionReport",
    "CollisionWorld",
    "CylinderShape",
    "DistanceReport",
    "PrismShape",
    "environment_shapes",
    "excluded_self_pairs",
    "robot_link_names",
]
