"""The experiment harness: perturbations, primitive overrides, a small sweep, its report, resume."""

from __future__ import annotations

import io
import json
import math

import pytest

from desk_tamp.primitives.base import MoveLinear
from desk_tamp.primitives.registry import DEFAULT_PRIMITIVE_PARAMS, sketches_for
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.sim.experiments import primitives_bench as pb
from desk_tamp.sim.experiments import scenes_bench as sb
from desk_tamp.sim.experiments.perturb import perturb_scene, stack_roots
from desk_tamp.sim.experiments.primitives_report import write_primitive_report
from desk_tamp.sim.experiments.report import Table, code_versions_note, markdown_table, pct
from desk_tamp.sim.experiments.sweep import TRIALS_DIR, record_path, run_sweep
from desk_tamp.sim.experiments.trial import Overrides, offset_object
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.planner import PlanStep


def test_perturbation_is_seeded_valid_and_moves_stacks_rigidly():
    base = builtin_scene("C331")  # ruler1 rests on book1
    a = perturb_scene(base, seed=3)
    b = perturb_scene(base, seed=3)
    c = perturb_scene(base, seed=4)
    assert a.scene == b.scene and a.shifts == b.shifts
    assert a.scene != c.scene
    assert not a.skipped
    scene_from_dict(json.loads(json.dumps(_dict(a.scene))))  # still valid
    assert {o.id: o.support for o in a.scene.objects} == {o.id: o.support for o in base.objects}
    shift = {s.root: s for s in a.shifts}["book1"]
    assert 0 < math.hypot(shift.dx_m, shift.dy_m) <= 0.01 * math.sqrt(2) + 1e-12
    assert abs(shift.dyaw_rad) <= math.radians(3.0) + 1e-12
    # The ruler keeps its place on the book: same distance from the book's centre.
    def gap(scene):
        r, bk = scene.get("ruler1").pose, scene.get("book1").pose
        return math.hypot(r.x_m - bk.x_m, r.y_m - bk.y_m)
    assert gap(a.scene) == pytest.approx(gap(base), abs=1e-9)
    assert stack_roots(base) == {"book1": "book1", "ruler1": "book1", "pen1": "pen1"}


def test_an_impossible_perturbation_is_skipped_and_says_so():
    base = builtin_scene("C211")
    p = perturb_scene(base, seed=0, xy_m=5.0, attempts=3)  # always off the table
    assert p.skipped and p.scene == base and p.attempts == 3 and p.shifts == ()
    assert perturb_scene(base, seed=0, xy_m=0.0, yaw_rad=0.0).scene == base


def test_offset_object_moves_in_the_objects_own_frame():
    base = builtin_scene("C211")
    pen = base.get("pen1")
    moved = offset_object(base, "pen1", (0.03, 0.0)).get("pen1")
    assert moved.pose.x_m - pen.pose.x_m == pytest.approx(0.03 * math.cos(pen.pose.yaw_rad))
    assert moved.pose.y_m - pen.pose.y_m == pytest.approx(0.03 * math.sin(pen.pose.yaw_rad))
    assert moved.pose.yaw_rad == pen.pose.yaw_rad


def _dict(scene):
    from desk_tamp.scene.io import scene_to_dict

    return scene_to_dict(scene)


def _grasp_z(scene, obj_id: str, params=DEFAULT_PRIMITIVE_PARAMS) -> float:
    step = PlanStep("contact-grasp", (obj_id, "table", "many", "many"))
    sketch = next(sketches_for(step, scene, ground(scene), params=params))
    return next(s for s in sketch.steps if isinstance(s, MoveLinear)).T_base_tcp[2, 3]


def test_overrides_become_the_primitives_parameters_and_nothing_else():
    scene = scene_from_dict(pb.block_scene(0.012))
    top = scene.get("eraser1").top_z_m
    assert _grasp_z(scene, "eraser1") == pytest.approx(0.0)  # 1.5 x height: clamped at table
    params = Overrides(grasp_depth_factor=0.5, paper_grasp_position_m=0.09,
                       pry_angle_deg=12.0).primitive_params()
    assert _grasp_z(scene, "eraser1", params) == pytest.approx(top - 0.5 * 0.012)
    assert params.paper.grasp_position_m == 0.09
    assert params.pry.angle_rad(0.024) == pytest.approx(math.radians(12.0))
    # The defaults are untouched, and an empty override is the paper's parameters.
    assert _grasp_z(scene, "eraser1") == pytest.approx(0.0)
    assert Overrides().primitive_params() == DEFAULT_PRIMITIVE_PARAMS
    assert DEFAULT_PRIMITIVE_PARAMS.pry.angle_rad(0.015) == pytest.approx(
        math.asin(0.015 / 0.095))


def test_markdown_table_renders_every_cell():
    text = markdown_table(Table("T", ("a", "b"), (("x", 0.5), ("y", None)), "note"))
    assert "| x | 0.5 |" in text and "| y | — |" in text and text.rstrip().endswith("note")
    assert pct(1, 4) == "1/4 (25.0 %)" and pct(0, 0) == "—"
    assert code_versions_note([{"code": "a"}, {"code": "a"}]) == ""
    assert "2 versions" in code_versions_note([{"code": "a"}, {"code": "b"}])


def _small_specs():
    scenes = sb.scene_trials(names=("C211",), seeds=1)
    prims = pb.primitive_trials(trials=1, heights_m=(0.012,), gsms=(80.0,), positions_m=(0.07,),
                                thicknesses_m=(0.009,), angles_deg=(9.0,),
                                rulers=("straight",), surfaces=("table",))
    return scenes + prims


def _row(table: Table, first: object) -> tuple:
    return next(r for r in table.rows if r[0] == first)


@pytest.mark.slow
def test_small_sweep_report_matches_records_and_resume_skips_finished(tmp_path):
    specs = _small_specs()
    assert [s.study for s in specs].count("contact") == 6  # 5 contact offsets + non-contact
    records = run_sweep(specs, out_dir=tmp_path, workers=2, progress=None)
    assert [r["key"] for r in records] == [s.key for s in specs]
    assert all(r["status"] != "error" for r in records), [r.get("reason") for r in records]
    for r in records:
        assert record_path(tmp_path, r["key"]).is_file()
        assert r["scene_score"] == sum(o["goal_met"] for o in r["objects"]) / len(r["objects"])
        assert r["code"] == records[0]["code"]

    scene_records = [r for r in records if r["study"] == "scenes"]
    tables = {t.title: t for t in sb.scene_tables(scene_records)}
    (c211,) = scene_records
    assert _row(tables["Success per combination"], "C21")[3] == pct(int(c211["tidy"]), 1)
    assert _row(tables["Per scene"], "C211")[1] == f"{int(c211['tidy'])}/1"
    assert _row(tables["Success by group"], "overall")[2] == pct(int(c211["tidy"]), 1)
    assert _row(tables["Success by group"], "without a ruler")[2] == pct(int(c211["tidy"]), 1)

    prim = [r for r in records if r["study"] != "scenes"]
    ptables = {t.title.split(":")[0]: t for t in pb.primitive_tables(prim)}
    contact = [r for r in prim if r["study"] == "contact"]
    centre = [r for r in contact if r["labels"]["grasp"] == "contact"
              and r["labels"]["offset"] == "centre"]
    row = _row(ptables["Contact vs non-contact grasp of small blocks (by height)"], 12.0)
    assert row[1] == pct(sum(map(pb.lifted, centre)), 1)
    assert row[2] == pct(sum(pb.outcome(r) == "success" for r in centre), 1)
    (pry,) = [r for r in prim if r["study"] == "pry"]
    assert pb.pry_grid(prim)[2] == [[1.0 if pb.pry_succeeded(pry) else 0.0]]
    (paper,) = [r for r in prim if r["study"] == "paper"]
    assert pb.critical_gsm(prim, 70) == (80.0 if pb.paper_succeeded(paper) else None)
    (ruler,) = [r for r in prim if r["study"] == "rulers"]
    ruler_row = _row(ptables["Rulers"], "straight")
    assert ruler_row[2] == pct(int(pb.outcome(ruler) == "success"), 1)
    assert sum(ruler_row[3:7]) + int(pb.outcome(ruler) == "success") == 1

    md = write_primitive_report(prim, tmp_path)
    sb.write_scene_report(scene_records, tmp_path)
    assert "Book pry" in md.read_text() and (tmp_path / "scenes.md").is_file()
    for png in ("scenes_combinations", "primitives_contact", "primitives_paper",
                "primitives_pry", "primitives_rulers"):
        assert (tmp_path / f"{png}.png").stat().st_size > 1000

    # Resume: nothing is run again; a changed spec (another seed) runs alone.
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / TRIALS_DIR).glob("*.json")}
    bar = io.StringIO()
    again = run_sweep(specs, out_dir=tmp_path, workers=1, progress=bar)
    assert again == records
    assert f"resuming: {len(specs)}/{len(specs)}" in bar.getvalue()
    assert {p.name: p.stat().st_mtime_ns
            for p in (tmp_path / TRIALS_DIR).glob("*.json")} == stamps
    changed = [specs[0], *sb.scene_trials(names=("C211",), seeds=1, base_seed=7)]
    bar = io.StringIO()
    run_sweep(changed, out_dir=tmp_path, workers=1, progress=bar)
    assert "resuming: 1/2" in bar.getvalue() and bar.getvalue().count("scenes-C211-s7") == 1
    assert record_path(tmp_path, specs[0].key).stat().st_mtime_ns == stamps[
        f"{specs[0].key}.json"]


@pytest.mark.slow
def test_a_trial_repeats_exactly_with_its_seed():
    from desk_tamp.sim.experiments.trial import run_trial

    (spec,) = [s for s in pb.primitive_trials(studies=("contact",), trials=1, heights_m=(0.009,))
               if s.labels[2] == ("offset", "lat+")]
    first, second = run_trial(spec), run_trial(spec)
    for key in ("status", "objects", "sim_time_s", "outcome"):
        assert first[key] == second[key]
    assert [a["target_max_rise_m"] for a in first["actions"]] == [
        a["target_max_rise_m"] for a in second["actions"]]


@pytest.mark.slow
def test_the_cli_writes_the_report_and_prints_its_tables(tmp_path, capsys):
    import argparse

    from desk_tamp.cli.bench_sweeps import add_bench_primitives_arguments, cmd_bench_primitives

    parser = argparse.ArgumentParser()
    add_bench_primitives_arguments(parser)
    args = parser.parse_args(["--studies", "contact", "--heights-mm", "12", "--trials", "1",
                              "--out", str(tmp_path), "--reports"])
    assert cmd_bench_primitives(args) == 0
    out = capsys.readouterr().out
    assert "### Contact vs non-contact grasp" in out and "| 12 |" in out
    assert (tmp_path / "primitives.md").is_file()
    assert (tmp_path / "primitives_contact.png").is_file()
    assert len(list((tmp_path / TRIALS_DIR).glob("*.json"))) == 6
    reports = sorted(p.parent.name for p in (tmp_path / "reports").glob("*/report.md"))
    assert reports == sorted(p.stem for p in (tmp_path / TRIALS_DIR).glob("*.json"))


def test_the_paper_placement_table_counts_judged_and_exact_placements():
    def action(status: str, error_mm: float | None, error_deg: float = 1.0) -> dict:
        a = {"action": "place-paper", "status": status, "objects": ["paper1", "table", "book1"]}
        if error_mm is not None:
            a.update(placement_error_m=error_mm / 1000, placement_error_deg=error_deg)
        return a

    records = [{"status": "tidy", "actions": [action("succeeded", 3.0)]},
               {"status": "tidy", "actions": [action("succeeded", 4.0, error_deg=4.0)]},
               {"status": "action failed", "actions": [action("failed", 2.0)]},
               {"status": "action failed", "actions": [action("failed", 300.0, 30.0),
                                                       {"action": "reorient", "status": "x",
                                                        "objects": ["book1"]}]},
               {"status": "error", "actions": [action("succeeded", 1.0)]}]
    table = sb.paper_place_table(records)
    rows = dict(table.rows)
    assert rows["executions"] == 4
    assert rows["succeeded (judge)"] == pct(2, 4)
    assert rows["within 5 mm and 3° of the planned pose"] == pct(2, 4)  # 3 mm and 2 mm
    assert rows["both"] == pct(1, 4)
