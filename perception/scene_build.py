"""Detections + table → a Scene in the core format, with supports inferred.

The scene is built as the core's JSON-style dict and validated by
``desk_tamp.scene.io.scene_from_dict``, exactly as a scene file would be. Poses follow
the scene convention (footprint bounding-box centre, yaw of the length axis):
small objects from the minimum-area rectangle, rulers, paper and books from their
four approxPolyDP corners, triangles from their three. What depth cannot measure is
assumed and said so: a sheet's grammage (:data:`ASSUMED_PAPER_GSM`; its thickness
follows from it) and a triangle's angle, snapped to the nearest of 30 and 45 degrees.

Perception noise of a few millimetres (a pen seen 2 mm wide, an object leaning on the
cup) can make two footprints on the same support overlap, which no real desk has and
the scene format rejects. Such overlaps up to :data:`MAX_NUDGE_M` are resolved by
moving the smaller object out along the shortest separating direction (out of the
cup's footprint for the holder); larger ones are left for the scene check to report.

Objects standing in the pen holder (``DetectorOutput.in_holder``, only those protruding
above the rim) follow the desk objects with ``"on": "holder"``: pose xy the midpoint of
their estimated axis (about the read-back bounding-box centre of a leaning object), yaw
their lean direction, size as measured (``perception.holder_contents``). Their ids
continue the numbering of their class.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from desk_tamp.errors import PerceptionError
from desk_tamp.geometry import Pose2D, rectangle, right_triangle, separating_translation
from desk_tamp.perception.detector import Detection, DetectorOutput
from desk_tamp.perception.keypoints import quad_pose, triangle_pose
from desk_tamp.perception.support import Footprint, infer_supports, support_top_m
from desk_tamp.perception.table import TableEstimate
from desk_tamp.scene.io import FORMAT, SUPPORTING_KINDS, VERSION, scene_from_dict
from desk_tamp.scene.model import HOLDER, TABLE, TRIANGLE_ANGLES_DEG, Kind, PenHolder, Scene

MAX_NUDGE_M = 0.004
"""Largest overlap (m) of same-level footprints resolved by moving one out (noise)."""
NUDGE_CLEARANCE_M = 0.0005
"""Gap left after a nudge (m), within the scene check's 1 mm touching tolerance."""
NUDGE_PASSES = 3
"""Passes over all pairs (a nudge may create a new small overlap)."""
ASSUMED_PAPER_GSM = 80.0
"""Office paper's usual grammage: a camera cannot weigh a sheet."""
MIN_HEIGHT_M = 0.0005
"""Least height written for a measured object (m): the scene format needs > 0."""
QUAD_MIN_FILL = 0.9
"""Below this hull-over-rectangle fill a rectangle's visible part is not the whole of it
(a book's rim around a sheet, L-shaped): its pose is the minimum-area rectangle, which
the visible corners span, not the four approxPolyDP corners of the cut-off hull."""
ID_PREFIX = {Kind.TRIANGLE_RULER: "triangle"}
"""Id prefixes differing from the kind's name (as in the built-in scenes)."""
_KIND_ORDER = tuple(Kind)


def _pose(d: Detection, kind: Kind) -> tuple[tuple[float, float], float, float, float]:
    g = d.geometry
    corners = g.keypoints_xy_m
    if kind is Kind.TRIANGLE_RULER and len(corners) == 3:
        return triangle_pose(corners)
    if kind in (Kind.RULER, Kind.PAPER, Kind.BOOK) and len(corners) == 4 \
            and g.fill >= QUAD_MIN_FILL:
        return quad_pose(corners)
    return g.centre_xy_m, g.yaw_rad, g.length_m, g.width_m


def build_scene(output: DetectorOutput, table: TableEstimate, *, name: str = "perceived",
                paper_gsm: float = ASSUMED_PAPER_GSM) -> tuple[Scene, tuple[Detection, ...]]:
    """The perceived Scene and the detections behind its objects (same order).

    Raises ``SceneError`` (an InputError) when the perceived scene is inconsistent,
    and ``PerceptionError`` when no pen holder was detected.
    """
    if output.holder is None:
        raise PerceptionError("no pen holder (a tall round cup) in view")
    objects = [d for d in output.detections if d.kind is not None]
    objects.sort(key=lambda d: (_KIND_ORDER.index(d.kind), round(d.geometry.centre_xy_m[0], 3),
                                round(d.geometry.centre_xy_m[1], 3)))
    position = {id(d): k for k, d in enumerate(objects)}
    below = [tuple(position[id(output.detections[j])] for j in d.over
                   if id(output.detections[j]) in position) for d in objects]
    feet = [Footprint(d.geometry.centre_xy_m, d.top_m, d.geometry.hull_xy_m,
                      d.kind in SUPPORTING_KINDS, below[k]) for k, d in enumerate(objects)]
    supports = infer_supports(feet)
    counts: dict[str, int] = {}
    ids = []
    for d in objects:
        prefix = ID_PREFIX.get(d.kind, d.kind.value)
        counts[prefix] = counts.get(prefix, 0) + 1
        ids.append(f"{prefix}{counts[prefix]}")
    raws: list[dict[str, Any]] = []
    for i, d in enumerate(objects):
        kind = d.kind
        (x, y), yaw, length, width = _pose(d, kind)
        if width > length and kind is not Kind.TRIANGLE_RULER:
            length, width, yaw = width, length, yaw + math.pi / 2.0
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        height = max(MIN_HEIGHT_M, d.top_m - support_top_m(feet, supports, i))
        raw: dict[str, Any] = {"id": ids[i], "kind": kind.value,
                               "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw},
                               "size": {"length_m": length, "width_m": width,
                                        "height_m": height},
                               "on": TABLE if supports[i] is None else ids[supports[i]]}
        if kind is Kind.PAPER:
            raw["gsm"] = paper_gsm
            del raw["size"]["height_m"]
        if kind is Kind.TRIANGLE_RULER:
            angle = math.degrees(math.atan2(width, length))
            raw["angle_deg"] = min(TRIANGLE_ANGLES_DEG, key=lambda a: abs(a - angle))
            del raw["size"]["width_m"]
        raws.append(raw)
    h = output.holder
    holder = PenHolder(x_m=h.x_m, y_m=h.y_m, radius_m=h.radius_m, height_m=h.height_m)
    nudge_apart(raws, holder=holder)
    nudge_onto_table(raws, outline_xy_m=np.asarray(table.outline_xy_m))
    for item in output.in_holder:
        prefix = ID_PREFIX.get(item.kind, item.kind.value)
        counts[prefix] = counts.get(prefix, 0) + 1
        raws.append({"id": f"{prefix}{counts[prefix]}", "kind": item.kind.value,
                     "pose": {"x_m": item.centre_xy_m[0], "y_m": item.centre_xy_m[1],
                              "yaw_rad": item.yaw_rad},
                     "size": {"length_m": item.length_m, "width_m": item.width_m,
                              "height_m": max(MIN_HEIGHT_M, item.thickness_m)},
                     "on": HOLDER})
    data = {
        "format": FORMAT, "version": VERSION, "name": name,
        "description": f"perceived by the {output.name} detector",
        "table": {"top_z_m": table.top_z_m,
                  "outline_m": [list(p) for p in table.outline_xy_m]},
        "pen_holder": {"x_m": h.x_m, "y_m": h.y_m, "radius_m": h.radius_m,
                       "height_m": h.height_m},
        "objects": raws,
    }
    return scene_from_dict(data, source="perceived scene"), tuple(objects)


def _footprint(raw: dict[str, Any]) -> Any:
    pose = Pose2D(raw["pose"]["x_m"], raw["pose"]["y_m"], raw["pose"]["yaw_rad"])
    length = raw["size"]["length_m"]
    if raw["kind"] == Kind.TRIANGLE_RULER.value:
        width = length * math.tan(math.radians(raw["angle_deg"]))
        return pose.to_world(right_triangle(length, width))
    return pose.to_world(rectangle(length, raw["size"]["width_m"]))


def _area(raw: dict[str, Any]) -> float:
    return raw["size"]["length_m"] * raw["size"].get("width_m", raw["size"]["length_m"])


def _move(raw: dict[str, Any], shift_xy_m: Any) -> None:
    raw["pose"]["x_m"] += float(shift_xy_m[0])
    raw["pose"]["y_m"] += float(shift_xy_m[1])


def nudge_apart(raws: list[dict[str, Any]], *, holder: PenHolder,
                max_nudge_m: float = MAX_NUDGE_M) -> None:
    """Resolve overlaps up to ``max_nudge_m`` (m) between scene-file object dicts in place.

    Two objects on the same support: the one with the smaller footprint moves out along
    the shortest separating translation, to ``NUDGE_CLEARANCE_M`` apart. An object on
    the table overlapping ``holder``'s footprint moves out of it. Deeper overlaps are
    left as they are (the scene check reports them).
    """
    for _ in range(NUDGE_PASSES):
        moved = False
        for i, a in enumerate(raws):
            if a["on"] == TABLE:
                shift = separating_translation(holder.footprint, _footprint(a))
                depth = float(np.hypot(*shift))
                if 0.0 < depth <= max_nudge_m:
                    _move(a, shift * (1.0 + NUDGE_CLEARANCE_M / depth))
                    moved = True
            for b in raws[i + 1:]:
                if a["on"] != b["on"]:
                    continue
                big, small = (a, b) if _area(a) >= _area(b) else (b, a)
                shift = separating_translation(_footprint(big), _footprint(small))
                depth = float(np.hypot(*shift))
                if 0.0 < depth <= max_nudge_m:
                    _move(small, shift * (1.0 + NUDGE_CLEARANCE_M / depth))
                    moved = True
        if not moved:
            return


def nudge_onto_table(raws: list[dict[str, Any]], *, outline_xy_m: Any,
                     max_nudge_m: float = MAX_NUDGE_M) -> None:
    """Move objects lying on the table whose footprint reaches up to ``max_nudge_m`` (m)
    past its outline (any winding, convex) back onto it, in place; farther is left for
    the scene check to report (perception noise at a table edge is a few millimetres)."""
    outline = np.asarray(outline_xy_m, dtype=float)
    area = float(np.sum(outline[:, 0] * np.roll(outline[:, 1], -1)
                        - np.roll(outline[:, 0], -1) * outline[:, 1]))
    if area < 0.0:
        outline = outline[::-1]
    for raw in raws:
        if raw["on"] != TABLE:
            continue
        corners = np.asarray(_footprint(raw))
        shift = np.zeros(2)
        for k in range(len(outline)):
            a, b = outline[k], outline[(k + 1) % len(outline)]
            d = (b - a) / max(float(np.linalg.norm(b - a)), 1e-12)
            inward = np.array([-d[1], d[0]])
            out = float(np.max(-(corners - a) @ inward))
            if out > 0.0:
                shift += inward * (out + NUDGE_CLEARANCE_M)
        if 0.0 < float(np.hypot(*shift)) <= max_nudge_m + NUDGE_CLEARANCE_M:
            _move(raw, shift)


def unknown_detections(output: DetectorOutput) -> Sequence[Detection]:
    """Detections that fit no class (left out of the scene, kept for reports)."""
    return [d for d in output.detections if d.kind is None]
