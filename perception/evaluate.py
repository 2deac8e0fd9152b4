"""Scoring a perceived scene against the scene it was rendered from (tests and benchmark).

This module compares two Scenes; it is never used by perception itself. Objects are
matched greedily by centre distance (nearest pairs first, within :data:`MATCH_RADIUS_M`).
Yaw errors respect each shape's symmetry: 180 degrees for rectangles, 360 for the
right triangle. Support relations compare the KIND of the support ("table", "book",
"paper"), then the matched identity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from desk_tamp.scene.io import scene_from_dict, scene_to_dict
from desk_tamp.scene.model import HOLDER, TABLE, Kind, Scene

MATCH_RADIUS_M = 0.05
"""Farthest a perceived object may be from a true one and still be matched to it (m)."""


@dataclass(frozen=True)
class ObjectScore:
    """One true object and its match: kinds, errors (m, deg), support agreement."""

    true_id: str
    true_kind: Kind
    perceived_id: str | None
    perceived_kind: Kind | None
    position_error_m: float
    yaw_error_deg: float
    support_ok: bool

    @property
    def class_ok(self) -> bool:
        """Found, with the right class."""
        return self.perceived_kind is self.true_kind


@dataclass(frozen=True)
class SceneScore:
    """All object scores, perceived objects with no true match, and the id mapping."""

    objects: tuple[ObjectScore, ...]
    spurious: tuple[str, ...]
    id_map: dict[str, str]


def yaw_error_deg(kind: Kind, yaw_a_rad: float, yaw_b_rad: float) -> float:
    """Absolute yaw difference (deg) modulo the shape's symmetry period."""
    period = 2.0 * math.pi if kind is Kind.TRIANGLE_RULER else math.pi
    d = (yaw_a_rad - yaw_b_rad + period / 2.0) % period - period / 2.0
    return abs(math.degrees(d))


def _support_name(scene: Scene, support: str, id_map: dict[str, str] | None = None) -> str:
    if support in (TABLE, HOLDER):
        return support
    if id_map is not None:
        return id_map.get(support, f"?{support}")
    return scene.get(support).kind.value


def score_scene(perceived: Scene, truth: Scene) -> SceneScore:
    """Match ``perceived`` to ``truth`` and score every true object."""
    pairs = sorted(((math.hypot(p.pose.x_m - t.pose.x_m, p.pose.y_m - t.pose.y_m), t.id, p.id)
                    for t in truth.objects for p in perceived.objects), key=lambda x: x[0])
    matched: dict[str, str] = {}
    used: set[str] = set()
    for dist, tid, pid in pairs:
        if dist > MATCH_RADIUS_M or tid in matched or pid in used:
            continue
        matched[tid] = pid
        used.add(pid)
    id_map = {pid: tid for tid, pid in matched.items()}
    scores = []
    for t in truth.objects:
        pid = matched.get(t.id)
        if pid is None:
            scores.append(ObjectScore(t.id, t.kind, None, None, math.inf, math.inf, False))
            continue
        p = perceived.get(pid)
        support_ok = _support_name(perceived, p.support, id_map) == t.support
        scores.append(ObjectScore(
            t.id, t.kind, pid, p.kind,
            math.hypot(p.pose.x_m - t.pose.x_m, p.pose.y_m - t.pose.y_m),
            yaw_error_deg(t.kind, p.pose.yaw_rad, t.pose.yaw_rad), support_ok))
    spurious = tuple(o.id for o in perceived.objects if o.id not in used)
    return SceneScore(objects=tuple(scores), spurious=spurious, id_map=id_map)


def renamed(perceived: Scene, id_map: dict[str, str]) -> Scene:
    """``perceived`` with its ids replaced by the matched true ids (unmatched keep theirs)."""
    data: dict[str, Any] = scene_to_dict(perceived)
    for raw in data["objects"]:
        raw["id"] = id_map.get(raw["id"], raw["id"])
        if raw["on"] not in (TABLE, HOLDER):
            raw["on"] = id_map.get(raw["on"], raw["on"])
    return scene_from_dict(data)


def plan_keys(scene: Scene) -> tuple[tuple[str, ...], ...] | None:
    """The symbolic plan of a scene as action keys (None when no valid plan)."""
    from desk_tamp.symbolic.solve import plan_scene

    result = plan_scene(scene)
    if not result.result.solved or result.replay is None or not result.replay.goal_reached:
        return None
    return tuple(step.key for step in result.result.plan)
