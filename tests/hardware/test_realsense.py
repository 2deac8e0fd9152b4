"""RealSense frames into the snapshot format, the camera pose file, and (with a camera
plugged in and DESK_TAMP_REALSENSE=1) a live capture."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.hardware.realsense import frame_from_arrays, load_camera_pose
from desk_tamp.pinhole import Intrinsics

POSE = [[0.0, -1.0, 0.0, 0.5], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.93], [0, 0, 0, 1]]


def test_a_frame_becomes_a_snapshot_that_loads_back(tmp_path):
    from desk_tamp.cli.observers import realsense_snapshot  # noqa: F401  (the CLI's wiring)
    from desk_tamp.perception.camera import CameraModel
    from desk_tamp.perception.snapshot import Snapshot, load_snapshot, save_snapshot

    rgb = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    raw = np.full((48, 64), 930, dtype=np.uint16)
    raw[0, 0] = 0
    intrinsics = Intrinsics(64, 48, 60.0, 60.0, 31.5, 23.5)
    frame = frame_from_arrays(rgb, raw, depth_scale_m=0.001, intrinsics=intrinsics,
                              device="D415 #123")
    assert frame.depth_m[1, 1] == pytest.approx(0.93) and frame.depth_m[0, 0] == 0.0
    camera = CameraModel(intrinsics=frame.intrinsics, T_base_camera=np.array(POSE),
                         model=frame.device)
    save_snapshot(Snapshot(rgb=frame.rgb, depth_m=frame.depth_m, camera=camera), tmp_path)
    loaded = load_snapshot(tmp_path)
    np.testing.assert_array_equal(loaded.rgb, rgb)
    np.testing.assert_allclose(loaded.depth_m, frame.depth_m, atol=5e-4)
    assert loaded.camera.intrinsics == intrinsics
    np.testing.assert_allclose(loaded.camera.T_base_camera, POSE)


def test_camera_pose_file(tmp_path):
    path = tmp_path / "pose.json"
    path.write_text(json.dumps({"format": "desk-tamp-camera-pose", "version": 1,
                                "T_base_camera": POSE}))
    np.testing.assert_allclose(load_camera_pose(path), POSE)
    for bad, field in (({"format": "other"}, "format"),
                       ({"format": "desk-tamp-camera-pose", "version": 1,
                         "T_base_camera": [[1, 0], [0, 1]]}, "T_base_camera")):
        path.write_text(json.dumps(bad))
        with pytest.raises(InputError) as err:
            load_camera_pose(path)
        assert err.value.field == field


@pytest.mark.hardware
@pytest.mark.skipif(not os.environ.get("DESK_TAMP_REALSENSE"),
                    reason="set DESK_TAMP_REALSENSE=1 with a D415 plugged in")
def test_live_capture_from_a_d415():
    pytest.importorskip("pyrealsense2")
    from desk_tamp.hardware.realsense import capture_d415

    frame = capture_d415()
    assert frame.rgb.shape == (480, 640, 3) and frame.depth_m.shape == (480, 640)
    assert 0.1 < float(np.median(frame.depth_m[frame.depth_m > 0])) < 3.0
