"""``desk-tamp run``'s executor, safety and hardware options: clear one-line errors (exit 2),
and a refused trajectory ending the run with exit 2 before it moves."""

from __future__ import annotations

import json

import pytest

from desk_tamp.cli import main


def run(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(("argv", "field"), [
    (["run", "C211", "--robot-host", "10.0.0.2"], "--robot-host"),
    (["run", "C211", "--gripper-port", "/dev/ttyUSB0"], "--gripper-port"),
    (["run", "C211", "--camera", "realsense"], "--camera"),
    (["run", "C211", "--dry-run"], "--dry-run"),
    (["run", "C211", "--urscript", "x.script"], "--urscript"),
    (["run", "C211", "--executor", "ur5e"], "--robot-host"),
    (["run", "C211", "--executor", "ur5e", "--robot-host", "h", "--gripper-port", "p"],
     "--camera"),
    (["run", "C211", "--executor", "ur5e", "--robot-host", "h", "--gripper-port", "p",
      "--camera", "realsense"], "--camera-pose"),
    (["run", "C211", "--executor", "ur5e", "--dry-run"], "--urscript"),
    (["run", "C211", "--executor", "ur5e", "--dry-run", "--urscript", "x", "--robot-host", "h"],
     "--robot-host"),
    (["run", "C211", "--executor", "ur5e", "--gui", "--dry-run", "--urscript", "x"], "--gui"),
    (["run", "C211", "--executor", "ur5e", "--perception", "--dry-run", "--urscript", "x"],
     "--perception"),
    (["run", "C211", "--executor", "ur5e", "--urscript", "x", "--robot-host", "h",
      "--gripper-port", "p", "--camera", "realsense", "--camera-pose", "c"], "--urscript"),
    (["run", "C211", "--speed", "1.5"], "--speed"),
    (["run", "C211", "--speed", "0"], "--speed"),
    (["run", "C211", "--workspace", "/no/such/workspace.json"], "(file)"),
])
def test_options_that_do_not_go_together_are_one_line_errors(argv, field, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and field in err and "Traceback" not in err


def test_speed_above_the_first_run_limit_is_refused_before_planning(tmp_path, capsys):
    script = tmp_path / "x.script"
    code, _, err = run(["run", "C211", "--executor", "ur5e", "--dry-run", "--urscript",
                        str(script), "--speed", "0.5"], capsys)
    assert code == 2 and "max_speed_fraction 0.25" in err and not script.exists()


def test_a_dry_run_writes_the_program_and_says_what_it_checked(tmp_path, capsys):
    script = tmp_path / "c211.script"
    code, out, _ = run(["run", "C211", "--executor", "ur5e", "--dry-run", "--urscript",
                        str(script)], capsys)
    assert code == 0
    assert "pre-flight passed every trajectory" in out and "speed 0.25" in out
    assert script.read_text().startswith("# desk-tamp dry run of scene 'C211'")


def test_a_dry_run_refused_by_the_workspace_writes_nothing(tmp_path, capsys):
    tiny = tmp_path / "ws.json"
    tiny.write_text(json.dumps({"format": "desk-tamp-workspace", "version": 1,
                                "min_xyz_m": [0.3, -0.2, 0.0], "max_xyz_m": [0.7, 0.2, 0.5]}))
    script = tmp_path / "x.script"
    code, _, err = run(["run", "C211", "--executor", "ur5e", "--dry-run", "--urscript",
                        str(script), "--workspace", str(tiny)], capsys)
    assert code == 2 and not script.exists()
    assert err.count("\n") == 1 and "pre-flight refused: sample" in err
    assert "outside the workspace box" in err


@pytest.mark.slow
def test_a_sim_run_refused_by_pre_flight_moves_nothing_and_exits_2(tmp_path, capsys):
    tiny = tmp_path / "ws.json"
    tiny.write_text(json.dumps({"format": "desk-tamp-workspace", "version": 1,
                                "min_xyz_m": [0.3, -0.2, 0.0], "max_xyz_m": [0.7, 0.2, 0.5]}))
    code, out, _ = run(["run", "C211", "--workspace", str(tiny), "--json"], capsys)
    record = json.loads(out)
    assert code == 2 and record["status"] == "refused by pre-flight"
    assert record["actions"] == [] and record["sim_time_s"] == 0.0
    assert "pre-flight refused: sample" in record["reason"]


def test_perceive_realsense_options(capsys):
    code, _, err = run(["perceive", "--realsense"], capsys)
    assert code == 2 and "--camera-pose" in err
    code, _, err = run(["perceive", "--realsense", "--from-sim", "C211"], capsys)
    assert code == 2 and "exactly one of" in err
    code, _, err = run(["perceive", "snapdir", "--camera-pose", "c.json"], capsys)
    assert code == 2 and "--camera-pose" in err
