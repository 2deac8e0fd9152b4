"""The plan command's refinement options."""

from __future__ import annotations

import json

import pytest

from desk_tamp.cli import main
from desk_tamp.motion.trajectory import load


def test_symbolic_only_prints_the_plan_without_refining(capsys):
    assert main(["plan", "C221", "--symbolic-only", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["status"] == "solved" and "refinement" not in record
    assert [s["action"] for s in record["plan"]][-1] in {"pry-and-stack", "contact-grasp"}


@pytest.mark.slow
def test_plan_refines_and_writes_the_trajectory(tmp_path, capsys):
    out = tmp_path / "traj.json"
    assert main(["plan", "C221", "--out", str(out), "--speed", "0.8"]) == 0
    text = capsys.readouterr().out
    assert "refinement: solved" in text and "segments" in text
    trajectory = load(out)
    assert trajectory.duration_s > 1.0 and trajectory.gripper_events


@pytest.mark.parametrize("value", ["1.5", "0", "nan", "fast"])
def test_bad_speed_exits_2_in_one_line(value, capsys):
    with pytest.raises(SystemExit) as info:
        main(["plan", "C221", "--speed", value])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--speed" in err[0]


def test_out_without_refinement_is_rejected(capsys, tmp_path):
    out = tmp_path / "x.json"
    assert main(["plan", "C221", "--symbolic-only", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]
    assert not out.exists()
