"""``desk-tamp bench perception``: per-frame perception time and per-class accuracy.

For every built-in scene and seed a snapshot is rendered (by the ``render`` function
the caller passes: perception itself never touches the simulator), perceived, and
scored against the scene it came from (``perception.evaluate``). Printed: the
perception time per frame (median, 90th percentile, max; rendering excluded), per class
the share found with the right class and within 5 mm / 3 deg, support-relation accuracy,
table-edge error, and whether the perceived scene plans to the same symbolic plan.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from desk_tamp.errors import PerceptionError
from desk_tamp.perception.evaluate import plan_keys, renamed, score_scene
from desk_tamp.perception.pipeline import perceive_scene
from desk_tamp.perception.snapshot import Snapshot
from desk_tamp.scene.model import HOLDER, TABLE, Kind, Scene

POSITION_TOL_M = 0.005
YAW_TOL_DEG = 3.0


@dataclass(frozen=True)
class FrameRecord:
    """One scene x seed: timings (ms), per-object outcomes, table and plan agreement."""

    scene: str
    seed: int
    perception_ms: float
    render_ms: float
    error: str
    objects: list[dict[str, Any]]
    spurious: int
    table_edge_error_mm: float
    same_plan: bool | None
    perceived: list[dict[str, Any]] = field(default_factory=list)
    unknown_regions: int = 0


def table_edge_error_m(perceived: Scene, truth: Scene) -> float:
    """Largest distance (m) from a perceived table corner to the true outline's nearest
    corner (both outlines are convex quadrilaterals in the built-in scenes)."""
    worst = 0.0
    for p in perceived.table.outline_m:
        worst = max(worst, min(math.dist(p, t) for t in truth.table.outline_m))
    return worst


def perceive_frame(scene: Scene, seed: int, render: Callable[[Scene, int], Snapshot], *,
                   plan: bool = True) -> FrameRecord:
    """Render, perceive and score one frame."""
    t0 = time.perf_counter()
    snapshot = render(scene, seed)
    t1 = time.perf_counter()
    try:
        result = perceive_scene(snapshot)
    except PerceptionError as err:
        missed = [{"id": o.id, "kind": o.kind.value, "found_kind": None,
                   "position_error_mm": math.inf, "yaw_error_deg": math.inf,
                   "size_error_mm": math.inf, "support_ok": False,
                   "on": o.support if o.support in (TABLE, HOLDER)
                   else scene.get(o.support).kind.value} for o in scene.objects]
        return FrameRecord(scene.name, seed, math.nan, 1000 * (t1 - t0), str(err), missed, 0,
                           math.nan, None if not plan else False)
    score = score_scene(result.scene, scene)
    same = None
    if plan:
        try:
            same = plan_keys(renamed(result.scene, score.id_map)) == plan_keys(scene)
        except Exception as err:  # a renamed scene that fails validation counts as different
            same = False
            del err
    objects = []
    for o in score.objects:
        t = scene.get(o.true_id)
        size_mm = math.inf
        if o.perceived_id is not None:
            p = result.scene.get(o.perceived_id)
            size_mm = 1000 * abs(p.size.length_m - t.size.length_m)
            if t.kind is not Kind.TRIANGLE_RULER:
                size_mm = max(size_mm, 1000 * abs(p.size.width_m - t.size.width_m))
        objects.append({
            "id": o.true_id, "kind": o.true_kind.value,
            "found_kind": None if o.perceived_kind is None else o.perceived_kind.value,
            "position_error_mm": 1000 * o.position_error_m, "yaw_error_deg": o.yaw_error_deg,
            "size_error_mm": size_mm, "support_ok": o.support_ok,
            "on": t.support if t.support in (TABLE, HOLDER) else scene.get(t.support).kind.value})
    matched = {pid: tid for tid, pid in ((s.true_id, s.perceived_id) for s in score.objects)
               if pid is not None}
    perceived = [{"kind": p.kind.value,
                  "true_kind": scene.get(matched[p.id]).kind.value if p.id in matched else None}
                 for p in result.scene.objects]
    unknown = sum(d.kind is None for d in result.output.detections)
    return FrameRecord(scene.name, seed, 1000 * result.timings.total_s, 1000 * (t1 - t0), "",
                       objects, len(score.spurious),
                       1000 * table_edge_error_m(result.scene, scene), same, perceived, unknown)


def _p95(values: Sequence[float]) -> float:
    finite = sorted(v for v in values if math.isfinite(v))
    return finite[min(len(finite) - 1, math.ceil(0.95 * len(finite)) - 1)] if finite \
        else math.nan


def summarize(records: Sequence[FrameRecord]) -> dict[str, Any]:
    """Aggregate figures over frames: timing, per-class accuracy, supports, table, plans."""
    times = sorted(r.perception_ms for r in records if not r.error)
    per_class: dict[str, dict[str, int]] = {}
    supports_ok = supports = 0
    for r in records:
        for o in r.objects:
            c = per_class.setdefault(o["kind"], {"objects": 0, "class_ok": 0, "pose_ok": 0})
            c["objects"] += 1
            if o["found_kind"] == o["kind"]:
                c["class_ok"] += 1
                if (o["position_error_mm"] <= 1000 * POSITION_TOL_M
                        and o["yaw_error_deg"] <= YAW_TOL_DEG):
                    c["pose_ok"] += 1
            supports += 1
            supports_ok += o["support_ok"]
    for r in records:
        for p in r.perceived:
            c = per_class.setdefault(p["kind"], {"objects": 0, "class_ok": 0, "pose_ok": 0})
            c["reported"] = c.get("reported", 0) + 1
            c["reported_ok"] = c.get("reported_ok", 0) + (p["true_kind"] == p["kind"])
    found = [o for r in records for o in r.objects if o["found_kind"] == o["kind"]]
    for kind, c in per_class.items():
        mine = [o for o in found if o["kind"] == kind]
        c["recall"] = c["class_ok"] / c["objects"] if c["objects"] else math.nan
        c["precision"] = (c.get("reported_ok", 0) / c["reported"] if c.get("reported")
                          else math.nan)
        c["position_p95_mm"] = _p95([o["position_error_mm"] for o in mine])
        c["yaw_p95_deg"] = _p95([o["yaw_error_deg"] for o in mine])
        c["size_p95_mm"] = _p95([o.get("size_error_mm", math.nan) for o in mine])
    stacked = [o for r in records for o in r.objects
               if o["kind"] == Kind.PAPER.value and o.get("on") in (Kind.BOOK.value,
                                                                    Kind.PAPER.value)]
    plans = [r.same_plan for r in records if r.same_plan is not None]
    edges = [r.table_edge_error_mm for r in records if not r.error]
    return {
        "position_p95_mm": _p95([o["position_error_mm"] for o in found]),
        "yaw_p95_deg": _p95([o["yaw_error_deg"] for o in found]),
        "size_p95_mm": _p95([o.get("size_error_mm", math.nan) for o in found]),
        "stacked_sheets": len(stacked),
        "stacked_sheets_found": sum(o["found_kind"] == o["kind"] and o["support_ok"]
                                    for o in stacked),
        "unknown_regions": sum(r.unknown_regions for r in records),
        "frames": len(records),
        "failed_frames": sum(bool(r.error) for r in records),
        "perception_ms": {"median": statistics.median(times) if times else math.nan,
                          "p90": times[int(0.9 * (len(times) - 1))] if times else math.nan,
                          "max": times[-1] if times else math.nan},
        "per_class": per_class,
        "support_accuracy": supports_ok / supports if supports else math.nan,
        "table_corner_error_mm_max": max(edges) if edges else math.nan,
        "same_plan": f"{sum(plans)}/{len(plans)}",
        "spurious_objects": sum(r.spurious for r in records),
    }


def run_perception_bench(*, render: Callable[[Scene, int], Snapshot],
                         names: Sequence[str] | None = None, seeds: Sequence[int] = (0, 1, 2),
                         plan: bool = True, as_json: bool = False,
                         frames: Sequence[tuple[Scene, int]] | None = None,
                         title: str = "") -> int:
    """Run the benchmark and print its figures; returns the exit code (0).

    ``render(scene, seed)`` must return a snapshot of ``scene`` (the CLI passes
    ``desk_tamp.sim.desk_snapshot.render_snapshot``); ``names`` default to the 36 paper scenes.
    ``frames`` (scene, seed) pairs replace the built-in scenes (the random desks), and
    ``title`` says what they are. Progress goes to stderr, one line per frame.
    """
    from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene

    if frames is None:
        chosen = list(names) if names else [n for n in BUILTIN_NAMES if n.startswith("C")]
        frames = [(builtin_scene(n), s) for n in chosen for s in seeds]
        title = f"{len(chosen)} scenes x seeds {list(seeds)}"
    records = []
    for k, (scene, seed) in enumerate(frames):
        records.append(perceive_frame(scene, seed, render, plan=plan))
        print(f"[{k + 1}/{len(frames)}] {scene.name}: {records[-1].error or 'ok'}",
              file=sys.stderr)
    summary = summarize(records)
    if as_json:
        print(json.dumps({"summary": summary, "frames": [asdict(r) for r in records]},
                         indent=2))
        return 0
    t = summary["perception_ms"]
    print(f"perception over {summary['frames']} frames ({title}), failed "
          f"{summary['failed_frames']}")
    print(f"time per frame (ms, rendering excluded): median {t['median']:.1f}, "
          f"p90 {t['p90']:.1f}, max {t['max']:.1f}")
    print(f"{'class':<16}{'objects':>8}{'recall':>8}{'precis.':>8}{'pose ok':>8}"
          f"{'p95 mm':>8}{'p95 deg':>8}{'size p95':>9}")
    for kind in Kind:
        c = summary["per_class"].get(kind.value)
        if c and c["objects"]:
            print(f"{kind.value:<16}{c['objects']:>8}{c['recall']:>8.1%}{c['precision']:>8.1%}"
                  f"{c['pose_ok'] / c['objects']:>8.1%}{c['position_p95_mm']:>8.1f}"
                  f"{c['yaw_p95_deg']:>8.1f}{c['size_p95_mm']:>9.1f}")
    print(f"pose error p95 (objects found with the right class): "
          f"{summary['position_p95_mm']:.1f} mm, {summary['yaw_p95_deg']:.1f} deg; size "
          f"error p95 {summary['size_p95_mm']:.1f} mm")
    if summary["stacked_sheets"]:
        print(f"stacked sheets found (right class, on the right support): "
              f"{summary['stacked_sheets_found']}/{summary['stacked_sheets']}")
    print(f"regions reported unknown (left out of the scene): {summary['unknown_regions']}")
    print(f"support relations right: {summary['support_accuracy']:.1%}; spurious objects: "
          f"{summary['spurious_objects']}; table corner error max "
          f"{summary['table_corner_error_mm_max']:.2f} mm")
    if plan:
        print(f"same symbolic plan as the ground truth: {summary['same_plan']}")
    for r in records:
        bad = [o for o in r.objects if o["found_kind"] != o["kind"]
               or o["position_error_mm"] > 1000 * POSITION_TOL_M
               or o["yaw_error_deg"] > YAW_TOL_DEG or not o["support_ok"]]
        if r.error or bad or r.same_plan is False or r.spurious:
            what = r.error or ", ".join(
                f"{o['id']}: {o['found_kind']} {o['position_error_mm']:.1f} mm "
                f"{o['yaw_error_deg']:.1f} deg support {'ok' if o['support_ok'] else 'wrong'}"
                for o in bad)
            print(f"  {r.scene} seed {r.seed}: {what or 'objects ok'}"
                  f"{'; spurious ' + str(r.spurious) if r.spurious else ''}"
                  f"{'; different plan' if r.same_plan is False else ''}")
    return 0
