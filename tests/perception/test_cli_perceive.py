"""The ``perceive`` subcommand's handler, and that perception never imports pybullet."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from desk_tamp.cli.perceive import add_perceive_arguments, cmd_perceive
from desk_tamp.errors import InputError
from desk_tamp.perception.snapshot import save_snapshot
from desk_tamp.scene.io import load

from .synthetic import Box, synthetic_snapshot


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="desk-tamp perceive")
    add_perceive_arguments(parser)
    return cmd_perceive(parser.parse_args(argv))


@pytest.mark.slow
def test_from_sim_saves_perceives_writes_scene_and_overlay(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture) -> None:
    snap, out, overlay = tmp_path / "snap", tmp_path / "scene.json", tmp_path / "ov.png"
    rc = _run(["--from-sim", "C331", "--seed", "1", "--save", str(snap), "--out", str(out),
               "--overlay", str(overlay), "--json"])
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    assert sorted(o["kind"] for o in printed["objects"]) == ["book", "pen", "ruler"]
    assert {p.name for p in snap.iterdir()} >= {"color.png", "depth.png", "camera.json"}
    assert "pybullet tiny render" in json.loads((snap / "camera.json").read_text())["source"]
    scene = load(out)
    ruler = next(o for o in scene.objects if o.kind.value == "ruler")
    assert scene.get(ruler.support).kind.value == "book"
    assert overlay.stat().st_size > 10_000
    # The saved snapshot perceives to the same scene (Open3D's parallel RANSAC is not
    # bit-repeatable, so within 0.2 mm and 0.05 deg).
    assert _run([str(snap), "--out", str(tmp_path / "again.json")]) == 0
    again = load(tmp_path / "again.json")
    assert [(o.id, o.kind, o.support) for o in again.objects] == [
        (o.id, o.kind, o.support) for o in scene.objects]
    for a, b in zip(again.objects, scene.objects, strict=True):
        assert abs(a.pose.x_m - b.pose.x_m) < 2e-4 and abs(a.pose.y_m - b.pose.y_m) < 2e-4
        assert abs(a.pose.yaw_rad - b.pose.yaw_rad) < 1e-3


@pytest.mark.parametrize("argv", [
    ["/no/such/snapshot"],
    [],
    ["--from-sim", "C331"],                                  # no --save
    ["--from-sim", "no-such-scene", "--save", "/tmp/x"],
])
def test_bad_input_raises_a_one_line_input_error(argv: list[str]) -> None:
    with pytest.raises(InputError) as info:
        _run(argv)
    assert "\n" not in str(info.value)


def test_a_desk_without_a_pen_holder_fails_with_exit_1(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture) -> None:
    book = Box(x_m=(0.40, 0.64), y_m=(-0.30, -0.13), top_m=0.009, rgb=(150, 40, 30))
    save_snapshot(synthetic_snapshot(boxes=(book,), noise_m=0.00125), tmp_path / "s")
    assert _run([str(tmp_path / "s")]) == 1
    assert "no pen holder" in capsys.readouterr().err


def test_perception_never_imports_pybullet() -> None:
    code = ("import sys; import desk_tamp.perception.pipeline, desk_tamp.perception.overlay, "
            "desk_tamp.sim.experiments.perception_bench, desk_tamp.perception.evaluate, "
            "desk_tamp.cli.perceive, desk_tamp.cli.observers; "
            "sys.exit(1 if 'pybullet' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-P", "-c", code], check=False).returncode == 0
