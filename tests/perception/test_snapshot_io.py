"""Snapshots on disk: the round trip and one-line errors for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.perception.snapshot import load_snapshot, save_snapshot

from .synthetic import synthetic_snapshot


@pytest.fixture
def snapshot_dir(tmp_path: Path) -> Path:
    return save_snapshot(synthetic_snapshot(noise_m=0.001), tmp_path / "snap")


def test_round_trip_keeps_pixels_millimetre_depth_and_camera(tmp_path: Path) -> None:
    snap = synthetic_snapshot(noise_m=0.001)
    loaded = load_snapshot(save_snapshot(snap, tmp_path / "s"))
    assert np.array_equal(loaded.rgb, snap.rgb)
    assert np.max(np.abs(loaded.depth_m - snap.depth_m)) < 1e-6
    assert np.allclose(loaded.camera.T_base_camera, snap.camera.T_base_camera)
    assert loaded.camera.intrinsics == snap.camera.intrinsics
    depth_png = cv2.imread(str(tmp_path / "s" / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert depth_png.dtype == np.uint16
    assert 900 < int(np.median(depth_png)) < 1000  # millimetres


def _error(directory: Path) -> str:
    with pytest.raises(InputError) as info:
        load_snapshot(directory)
    text = str(info.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize("name", ["color.png", "depth.png", "camera.json"])
def test_a_missing_file_is_named(snapshot_dir: Path, name: str) -> None:
    (snapshot_dir / name).unlink()
    assert f"{name}: missing" in _error(snapshot_dir)


def test_a_missing_directory_is_named(tmp_path: Path) -> None:
    assert "no such directory" in _error(tmp_path / "nope")


def test_wrong_image_size_is_named(snapshot_dir: Path) -> None:
    small = cv2.imread(str(snapshot_dir / "color.png"))[:240, :320]
    cv2.imwrite(str(snapshot_dir / "color.png"), small)
    assert "color.png: 320x240 px; valid: 640x480" in _error(snapshot_dir)


def test_depth_in_metres_is_caught(snapshot_dir: Path) -> None:
    depth = cv2.imread(str(snapshot_dir / "depth.png"), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(snapshot_dir / "depth.png"), np.round(depth / 1000.0).astype(np.uint16))
    assert "wrong units" in _error(snapshot_dir)


def test_eight_bit_depth_is_rejected(snapshot_dir: Path) -> None:
    depth = cv2.imread(str(snapshot_dir / "depth.png"), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(snapshot_dir / "depth.png"), (depth // 8).astype(np.uint8))
    assert "depth.png: PNG of bit depth 8" in _error(snapshot_dir)  # checked before decoding


@pytest.mark.parametrize(("edit", "field"), [
    (lambda d: d["intrinsics"].pop("fx_px"), "intrinsics.fx_px: missing"),
    (lambda d: d.pop("T_base_camera"), "T_base_camera: missing"),
    (lambda d: d.__setitem__("T_base_camera", [[1, 0], [0, 1]]), "T_base_camera"),
    (lambda d: d.__setitem__("depth_unit_m", 1.0), "depth_unit_m"),
    (lambda d: d["intrinsics"].__setitem__("width_px", 641), "color.png: 640x480 px; valid: 641"),
])
def test_bad_camera_json_fields_are_named(snapshot_dir: Path, edit, field: str) -> None:
    path = snapshot_dir / "camera.json"
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    assert field in _error(snapshot_dir)


def test_camera_json_that_is_not_json(snapshot_dir: Path) -> None:
    (snapshot_dir / "camera.json").write_text("{nope")
    assert "camera.json: not valid JSON" in _error(snapshot_dir)
