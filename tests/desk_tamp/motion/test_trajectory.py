"""Trajectories: chaining segments and gripper events on one clock, JSON round trip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from desk_tamp.motion import (
    GripperEvent,
    Trajectory,
    TrajectoryFileError,
    load,
    time_parameterize,
)
from desk_tamp.robot import ARM_JOINT_NAMES, JointLimits

LIMITS = JointLimits.ur5e_default()
Q0 = np.array([np.pi, -1.5, 1.5, -1.5, -1.5, 0.0])
Q1 = Q0 + np.array([0.4, -0.2, 0.3, 0.1, 0.0, -0.5])
Q2 = Q1 + np.array([0.0, 0.05, -0.05, 0.0, 0.0, 0.0])


def _segment(a: np.ndarray, b: np.ndarray):
    result = time_parameterize(np.stack([a, b]), limits=LIMITS)
    assert result.segment is not None
    return result.segment


def _pick() -> Trajectory:
    return (
        Trajectory.empty()
        .then_gripper("open")
        .then_segment(_segment(Q0, Q1), kind="free", label="to pre-grasp")
        .then_segment(_segment(Q1, Q2), kind="cartesian", label="approach")
        .then_gripper("close", dwell_s=0.5)
        .then_segment(_segment(Q2, Q1), kind="cartesian", label="lift")
    )


def test_segments_and_events_share_one_clock() -> None:
    traj = _pick()
    free, approach, lift = traj.segments
    assert free.start_s == 0.0
    assert approach.start_s == free.end_s
    assert [e.command for e in traj.gripper_events] == ["open", "close"]
    close = traj.gripper_events[1]
    assert close.time_s == approach.end_s
    assert lift.start_s == pytest.approx(approach.end_s + 0.5)  # the arm holds during the dwell
    assert traj.duration_s == lift.end_s
    assert all(np.all(np.diff(s.t_s) > 0) for s in traj.segments)


def test_concatenation_shifts_the_second_trajectory() -> None:
    first = _pick()
    back = Trajectory.empty().then_segment(_segment(Q1, Q0), kind="free").then_gripper("relax")
    both = first.then(back)
    assert both.duration_s == pytest.approx(first.duration_s + back.duration_s)
    assert both.segments[-1].start_s == pytest.approx(first.duration_s)
    assert both.gripper_events[-1] == GripperEvent(both.duration_s, "relax")


def test_segments_must_join() -> None:
    traj = Trajectory.empty().then_segment(_segment(Q0, Q1), kind="free")
    with pytest.raises(TrajectoryFileError) as info:
        traj.then_segment(_segment(Q0, Q2), kind="free")
    assert info.value.field == "segments[1].q_rad"


def test_unknown_kind_and_command_are_rejected() -> None:
    with pytest.raises(TrajectoryFileError, match="kind"):
        Trajectory.empty().then_segment(_segment(Q0, Q1), kind="teleport")
    with pytest.raises(TrajectoryFileError, match="open, close, relax"):
        Trajectory.empty().then_gripper("squeeze")


def test_json_round_trip_is_exact(tmp_path: Path) -> None:
    traj = _pick()
    path = traj.save(tmp_path / "pick.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pick.json"]  # no temp file left
    data = json.loads(path.read_text())
    assert data["format"] == "desk-tamp-trajectory" and data["version"] == 1
    assert data["joint_names"] == list(ARM_JOINT_NAMES)
    assert [s["kind"] for s in data["segments"]] == ["free", "cartesian", "cartesian"]
    loaded = load(path)
    assert loaded.duration_s == traj.duration_s
    assert loaded.gripper_events == traj.gripper_events
    for a, b in zip(loaded.segments, traj.segments, strict=True):
        assert (a.kind, a.label) == (b.kind, b.label)
        for name in ("t_s", "q_rad", "qd_rad_s", "qdd_rad_s2"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
            assert not getattr(a, name).flags.writeable


def test_save_overwrites_atomically(tmp_path: Path) -> None:
    target = tmp_path / "t.json"
    target.write_text("old")
    _pick().save(target)
    assert load(target).duration_s == pytest.approx(_pick().duration_s)
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d.update(format="scene"), "format"),
        (lambda d: d.update(version=2), "version"),
        (lambda d: d.update(joint_names=["a"] * 6), "joint_names"),
        (lambda d: d["segments"][1].update(q_rad=[[0.0] * 5]), "segments[1].q_rad"),
        (lambda d: d["segments"][0].pop("qd_rad_s"), "segments[0].qd_rad_s"),
        (lambda d: d["segments"][0].update(kind="jump"), "segments[0].kind"),
        (lambda d: d["gripper_events"][0].update(command="grab"), "gripper_events[0]"),
        (lambda d: d.update(duration_s=0.1), "duration_s"),
    ],
)
def test_bad_files_name_the_field(tmp_path: Path, mutate, field: str) -> None:
    data = _pick().to_dict()
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(TrajectoryFileError) as info:
        load(path)
    assert info.value.field == field
    assert str(path) in str(info.value)


def test_not_json_is_a_file_error(tmp_path: Path) -> None:
    path = tmp_path / "x.json"
    path.write_text("{not json")
    with pytest.raises(TrajectoryFileError, match="not valid JSON"):
        load(path)
