"""Scene files: validation messages, exit codes, support derivation and round trips."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from desk_tamp.cli import main
from desk_tamp.errors import SceneError
from desk_tamp.scene import dumps, load, loads, scene_from_dict, scene_to_dict


def _objects(d):
    return {o["id"]: o for o in d["objects"]}


def test_valid_scene_resolves_supports_and_heights(scene_dict):
    scene = scene_from_dict(scene_dict)
    assert scene.get("pen1").support == "book1"  # derived: centre over the book
    assert scene.get("pen1").z_m == pytest.approx(0.015)
    assert scene.get("paper1").size.height_m == pytest.approx(1e-4)  # 80 GSM
    assert scene.get("eraser1").support == "table"


def test_round_trip_through_json(scene_dict, tmp_path):
    scene = scene_from_dict(scene_dict)
    path = tmp_path / "s.json"
    path.write_text(dumps(scene))
    assert load(path) == scene
    assert scene_from_dict(scene_to_dict(scene)) == scene


def test_a_book_spine_is_optional_and_round_trips(scene_dict):
    assert scene_from_dict(scene_dict).get("book1").spine is None  # absent: unknown
    objs = _objects(scene_dict)
    objs["book1"]["spine"] = "-y"
    scene = scene_from_dict(scene_dict)
    assert scene.get("book1").spine == "-y"
    assert scene_to_dict(scene)["objects"][0]["spine"] == "-y"
    assert scene_from_dict(scene_to_dict(scene)) == scene


def test_z_m_picks_the_support(scene_dict):
    objs = _objects(scene_dict)
    objs["eraser1"]["pose"] = {"x_m": 0.62, "y_m": 0.15, "yaw_rad": 0.0}
    objs["eraser1"]["z_m"] = 0.0001  # the paper's top, not the table's
    assert scene_from_dict(scene_dict).get("eraser1").support == "paper1"


def _mutations():
    def malformed(d):
        return "{not json"

    def unknown_kind(d):
        d["objects"][2]["kind"] = "stapler"

    def missing_size(d):
        del d["objects"][2]["size"]["height_m"]

    def zero_size(d):
        d["objects"][2]["size"]["length_m"] = 0

    def negative_size(d):
        d["objects"][3]["size"]["width_m"] = -0.02

    def nan_size(d):
        d["objects"][3]["size"]["height_m"] = math.nan

    def duplicate_id(d):
        d["objects"][3]["id"] = "pen1"

    def unknown_support(d):
        d["objects"][2]["on"] = "book9"

    def cycle(d):
        d["objects"].append({"id": "book2", "kind": "book", "on": "book1",
                             "pose": {"x_m": 0.5, "y_m": -0.2, "yaw_rad": 0.2},
                             "size": {"length_m": 0.2, "width_m": 0.15, "height_m": 0.01}})
        d["objects"][0]["on"] = "book2"

    def off_table(d):
        d["objects"][3]["pose"]["x_m"] = 0.79

    def interpenetrate(d):
        d["objects"][3]["pose"] = {"x_m": 0.62, "y_m": 0.15, "yaw_rad": 0.0}
        d["objects"][3]["on"] = "table"  # the paper lies there at the same level

    def out_of_reach(d):
        d["table"]["outline_m"] = [[0.2, -0.45], [1.2, -0.45], [1.2, 0.45], [0.2, 0.45]]
        d["objects"][3]["pose"]["x_m"] = 0.95

    def support_not_a_sheet(d):
        d["objects"][3]["on"] = "pen1"

    def wrong_version(d):
        d["version"] = 2

    def unknown_field(d):
        d["objects"][0]["colour"] = "red"

    def bad_triangle_angle(d):
        d["objects"].append({"id": "tri1", "kind": "triangle_ruler", "angle_deg": 60,
                             "pose": {"x_m": 0.4, "y_m": 0.2, "yaw_rad": 0.0},
                             "size": {"length_m": 0.15, "height_m": 0.002}})

    def bad_spine(d):
        d["objects"][0]["spine"] = "north"

    def spine_on_a_pen(d):
        d["objects"][2]["spine"] = "+y"

    return [
        (malformed, "json", "not valid JSON"),
        (bad_spine, "objects[0].spine", "valid: +y, -y"),
        (spine_on_a_pen, "objects[2].spine", "only a book has a spine"),
        (unknown_kind, "objects[2].kind", "valid: pen, eraser, lead_case"),
        (missing_size, "objects[2].size.height_m", "is required"),
        (zero_size, "objects[2].size.length_m", "positive"),
        (negative_size, "objects[3].size.width_m", "positive"),
        (nan_size, "objects[3].size.height_m", "nan"),
        (duplicate_id, "objects[3].id", "already used by objects[2]"),
        (unknown_support, "objects[2].on", "valid: table, holder, book1, paper1"),
        (cycle, "objects[0].on", "support cycle"),
        (off_table, "objects[3].pose", "past the table edge"),
        (interpenetrate, "objects[3]", "interpenetrates"),
        (out_of_reach, "objects[3].pose", "reaches 0.85 m"),
        (support_not_a_sheet, "objects[3].on", "cannot hold objects"),
        (wrong_version, "version", "must be 1"),
        (unknown_field, "objects[0].colour", "unknown field"),
        (bad_triangle_angle, "objects[4].angle_deg", "valid: 30, 45"),
    ]


@pytest.mark.parametrize(("mutate", "field", "hint"), _mutations(),
                         ids=[m[0].__name__ for m in _mutations()])
def test_bad_input_one_line_and_exit_2(mutate, field, hint, scene_dict, write_scene, capsys,
                                       tmp_path):
    replaced = mutate(scene_dict)
    path = write_scene(replaced if replaced is not None else scene_dict)
    with pytest.raises(SceneError) as info:
        load(path)
    assert info.value.field == field
    assert hint in str(info.value)
    out_dir = tmp_path / "pddl"
    code = main(["plan", str(path), "--emit-pddl", str(out_dir)])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and str(path) in lines[0]
    assert not out_dir.exists()  # nothing written half-way


def test_console_script_prints_no_traceback(write_scene):
    path = write_scene("[1, 2")
    proc = subprocess.run([sys.executable, "-P", "-m", "desk_tamp.cli", "plan", str(path)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and "not valid JSON" in proc.stderr


def test_missing_file_and_unknown_builtin(capsys):
    assert main(["plan", "/nonexistent/scene.json"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["plan", "C999"]) == 2
    assert "desk-tamp scenes" in capsys.readouterr().err


def test_loads_reports_json_position():
    with pytest.raises(SceneError, match="line 1 column"):
        loads('{"format": }')


def test_ids_are_case_blind_and_reserved_names_rejected(scene_dict):
    scene_dict["objects"][3]["id"] = "PEN1"
    with pytest.raises(SceneError, match="ignoring case"):
        scene_from_dict(scene_dict)
    scene_dict["objects"][3]["id"] = "l2"
    with pytest.raises(SceneError, match="reserved"):
        scene_from_dict(scene_dict)


def test_goal_override_is_checked(scene_dict, capsys, write_scene):
    scene_dict["goal"] = [["in-holder", "pen1"], ["flying", "eraser1"]]
    assert main(["plan", str(write_scene(scene_dict))]) == 2
    err = capsys.readouterr().err
    assert "goal[1]" in err and "unknown predicate 'flying'" in err


def test_schema_file_is_valid_json_schema():
    from jsonschema import Draft202012Validator

    from desk_tamp.scene.io import schema

    Draft202012Validator.check_schema(schema())
    assert json.dumps(schema())
