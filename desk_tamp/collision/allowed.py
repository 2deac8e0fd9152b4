"""Allowed contacts: the robot-environment pairs a primitive may press together.

The primitives are contact-rich on purpose, so a validity check cannot simply demand
clearance everywhere. Each primitive declares, for each motion segment, exactly which
contacts it needs and nothing more, for example:

- contact grasp: ``AllowedContacts.of(("finger_*", "table"), ("finger_*", target_id))``,
  the fingertips sliding on the table and closing on the target;
- push-grasp of a ruler: ``AllowedContacts.of(("finger_1", ruler_id), ("finger_*", "table"))``,
  the pushing finger on the ruler;
- pry-grasp of a book: ``AllowedContacts.of(("finger_*", book_id), ("finger_*", "table"))``,
  a finger under the book's spine.

A pair is ``(robot_link_pattern, environment_id_pattern)``: shell-style glob patterns
(:mod:`fnmatch`, case-sensitive) on a robot link name (``"finger_1"``, ``"gripper_body"``,
``"wrist_3_link"``, ...) and on an environment id (``"table"``, ``"holder"`` or an object
id). A matching pair is ignored by :meth:`desk_tamp.collision.CollisionWorld.in_collision`
however deep the overlap: the rigid model of a soft finger cannot say how far it may be
pressed in, so a declaration is only as narrow as its link pattern. Everything not
declared must stay clear. Robot self-contacts can never be allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
from fnmatch import fnmatchcase

from desk_tamp.errors import InputError

ContactPair = tuple[str, str]
"""``(robot_link_pattern, environment_id_pattern)``."""


@dataclass(frozen=True)
class AllowedContacts:
    """A frozen set of ``(robot_link_pattern, environment_id_pattern)`` glob pairs."""

    pairs: frozenset[ContactPair] = frozenset()

    def __post_init__(self) -> None:
        pairs = frozenset(self.pairs)
        for pair in pairs:
            if (
                not isinstance(pair, tuple)
                or len(pair) != 2
                or not all(isinstance(p, str) and p for p in pair)
            ):
                raise InputError(
                    "AllowedContacts.pairs",
                    f"{pair!r} is not a (robot_link_pattern, environment_id_pattern) pair of "
                    "non-empty strings",
                )
        object.__setattr__(self, "pairs", pairs)

    @classmethod
    def none(cls) -> AllowedContacts:
        """No allowed contacts: every touch counts as a collision."""
        return cls()

    @classmethod
    def of(cls, *pairs: ContactPair) -> AllowedContacts:
        """Allowed contacts from ``(robot_link_pattern, environment_id_pattern)`` pairs."""
        return cls(frozenset(pairs))

    def union(self, other: AllowedContacts) -> AllowedContacts:
        """The contacts allowed by either set."""
        return AllowedContacts(self.pairs | other.pairs)

    def __or__(self, other: AllowedContacts) -> AllowedContacts:
        return self.union(other)

    def allows(self, link_name: str, environment_id: str) -> bool:
        """Whether robot link ``link_name`` may touch environment geometry ``environment_id``."""
        return any(
            fnmatchcase(link_name, link_pattern) and fnmatchcase(environment_id, env_pattern)
            for link_pattern, env_pattern in self.pairs
        )

    def __bool__(self) -> bool:
        return bool(self.pairs)


NO_CONTACTS = AllowedContacts()
"""The empty (immutable) set: the default of every query."""
