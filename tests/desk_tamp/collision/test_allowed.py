"""Allowed contacts: glob matching, and they suppress exactly the declared pairs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from desk_tamp.collision import NO_CONTACTS, AllowedContacts, CollisionWorld
from desk_tamp.errors import DeskTampError
from desk_tamp.robot import ik_closest_tcp
from desk_tamp.scene import Scene

FINGERS = ("finger_1", "finger_2", "finger_3", "finger_4")
Q_SEED = np.array([0.4, -1.9, -1.9, -0.9, math.pi / 2, 0.0])


def _tool_down_q(x_m: float, y_m: float, z_m: float, *, yaw_rad: float = 0.0) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.0, -1, -1])
    T[:3, 3] = (x_m, y_m, z_m)
    result = ik_closest_tcp(T, Q_SEED)
    assert result.q is not None, result.detail
    return result.q


def test_patterns_match_links_and_ids() -> None:
    allowed = AllowedContacts.of(("finger_*", "table"), ("gripper_body", "pen?"))
    assert allowed.allows("finger_3", "table")
    assert not allowed.allows("finger_3", "tablecloth")
    assert allowed.allows("gripper_body", "pen1")
    assert not allowed.allows("gripper_body", "pen12")
    assert not allowed.allows("wrist_3_link", "table")
    assert not AllowedContacts.none() and not NO_CONTACTS.allows("finger_1", "table")
    assert AllowedContacts.none() == NO_CONTACTS
    union = AllowedContacts.of(("finger_1", "ruler1")) | AllowedContacts.of(("finger_2", "book1"))
    assert union.allows("finger_1", "ruler1") and union.allows("finger_2", "book1")
    assert not union.allows("finger_1", "book1")
    assert AllowedContacts.of(("a", "b")) == AllowedContacts.of(("a", "b"), ("a", "b"))
    assert hash(AllowedContacts.of(("a", "b"))) == hash(AllowedContacts.of(("a", "b")))


@pytest.mark.parametrize("bad", [("finger_1",), ("finger_1", ""), ("finger_1", 3), "ab"])
def test_malformed_pairs_raise_a_package_error(bad: object) -> None:
    with pytest.raises(DeskTampError, match=r"AllowedContacts\.pairs"):
        AllowedContacts.of(bad)  # type: ignore[arg-type]


def test_contact_grasp_on_the_eraser(desk: Scene) -> None:
    """Fingertips pressed 5 mm into the table around and on the eraser (top 10 mm)."""
    world = CollisionWorld.from_scene(desk)
    q = _tool_down_q(0.30, 0.0, -0.005)
    every = set(world.in_collision(q).pairs)
    assert every == {(f, env) for f in FINGERS for env in ("table", "eraser1")}
    grasp = AllowedContacts.of(("finger_*", "table"), ("finger_*", "eraser1"))
    assert not world.in_collision(q, allowed=grasp).collides
    table_only = AllowedContacts.of(("finger_*", "table"))
    assert set(world.in_collision(q, allowed=table_only).pairs) == {
        (f, "eraser1") for f in FINGERS
    }
    one_finger = AllowedContacts.of(("finger_1", "eraser1"))
    assert set(world.in_collision(q, allowed=one_finger).pairs) == every - {
        ("finger_1", "eraser1")
    }
    unrelated = AllowedContacts.of(("finger_*", "book1"), ("gripper_body", "eraser1"))
    assert set(world.in_collision(q, allowed=unrelated).pairs) == every


def test_allowed_contacts_suppress_exactly_the_declared_pairs(every_kind_desk: Scene) -> None:
    """Over many contact-rich configurations: report(allowed) == report(none) - allowed."""
    world = CollisionWorld.from_scene(every_kind_desk)
    declarations = [
        AllowedContacts.of(("finger_*", "table")),
        AllowedContacts.of(("finger_*", "table"), ("finger_*", "pen2")),
        AllowedContacts.of(("finger_1", "ruler1")),
        AllowedContacts.of(("finger_?", "book1"), ("gripper_body", "*")),
        AllowedContacts.of(("*", "tri1"), ("finger_4", "table")),
    ]
    rng = np.random.default_rng(21)
    suppressed_any = [0] * len(declarations)
    for _ in range(150):
        q = _tool_down_q(rng.uniform(0.25, 0.75), rng.uniform(-0.42, 0.42),
                         rng.uniform(-0.03, 0.03), yaw_rad=rng.uniform(-math.pi, math.pi))
        base = world.in_collision(q)
        for n, allowed in enumerate(declarations):
            report = world.in_collision(q, allowed=allowed)
            expected = tuple(p for p in base.environment_pairs if not allowed.allows(*p))
            assert report.environment_pairs == expected
            assert report.self_pairs == base.self_pairs  # self contacts are never allowed
            suppressed_any[n] += len(expected) < len(base.environment_pairs)
    assert all(count > 0 for count in suppressed_any), suppressed_any
