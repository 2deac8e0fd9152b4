"""One aligned colour + depth frame from a RealSense D415 (pyrealsense2), and the camera
pose file.

:func:`capture_d415` starts colour (RGB8) and depth (Z16) at the same resolution, lets
auto-exposure settle for ``warmup_frames``, aligns one depth frame to the colour stream
(``rs.align``) and returns the arrays with the *colour* stream's intrinsics, as the
snapshot format wants (``perception.snapshot``: depth aligned to colour, same
intrinsics). Depth comes out in metres (the device's depth scale), 0 where invalid.
The camera's pose in the robot base frame is not the device's to know: it comes from the
user's hand-eye calibration, :func:`load_camera_pose`. pyrealsense2 is imported only
when a frame is captured.

Camera pose file ``desk-tamp-camera-pose`` version 1 (JSON)::

    {"format": "desk-tamp-camera-pose", "version": 1,
     "T_base_camera": [[r11, r12, r13, x], [r21, r22, r23, y], [r31, r32, r33, z],
                       [0, 0, 0, 1]],                  # m, OpenCV camera axes
     "source": "how it was calibrated"}                 # optional
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.pinhole import Intrinsics

POSE_FORMAT = "desk-tamp-camera-pose"
POSE_VERSION = 1
D415_WIDTH_PX = 640
D415_HEIGHT_PX = 480
D415_FPS = 30
"""A D415 mode with both streams at the same size (Intel's D400 datasheet lists it)."""
WARMUP_FRAMES = 30
"""Frames dropped before the one kept (1 s at 30 fps) while auto-exposure settles."""


class CameraError(DeskTampError):
    """No RealSense camera, or it delivered no frame."""


@dataclass(frozen=True, eq=False)
class RgbdFrame:
    """One aligned frame: ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W) float32 in metres
    along the optical axis (0 = no depth), the colour stream's intrinsics, the device."""

    rgb: NDArray[np.uint8] = field(repr=False)
    depth_m: NDArray[np.float32] = field(repr=False)
    intrinsics: Intrinsics
    device: str


def frame_from_arrays(rgb: NDArray[np.uint8], depth_raw: NDArray[np.uint16], *,
                      depth_scale_m: float, intrinsics: Intrinsics,
                      device: str) -> RgbdFrame:
    """An :class:`RgbdFrame` from the device's arrays (depth in units of ``depth_scale_m``)."""
    if not depth_scale_m > 0.0:
        raise InputError("depth_scale_m", f"{depth_scale_m}; valid: > 0 m per unit")
    depth = np.asarray(depth_raw, dtype=np.float32) * np.float32(depth_scale_m)
    return RgbdFrame(np.array(rgb, dtype=np.uint8), depth, intrinsics, device)


def capture_d415(*, width_px: int = D415_WIDTH_PX, height_px: int = D415_HEIGHT_PX,
                 fps: int = D415_FPS, warmup_frames: int = WARMUP_FRAMES) -> RgbdFrame:
    """Capture one aligned frame from the first RealSense camera (module docstring)."""
    try:
        import pyrealsense2 as rs
    except ImportError as err:
        raise CameraError("pyrealsense2 is not installed; install the extra: "
                          "pip install '.[hardware]'") from err
    pipeline, config = rs.pipeline(), rs.config()
    config.enable_stream(rs.stream.depth, width_px, height_px, rs.format.z16, fps)
    config.enable_stream(rs.stream.color, width_px, height_px, rs.format.rgb8, fps)
    try:
        profile = pipeline.start(config)
    except RuntimeError as err:
        raise CameraError(f"no RealSense camera could be started: {err}") from err
    try:
        device = profile.get_device()
        name = (f"{device.get_info(rs.camera_info.name)} "
                f"#{device.get_info(rs.camera_info.serial_number)}")
        scale = device.first_depth_sensor().get_depth_scale()
        for _ in range(warmup_frames):
            pipeline.wait_for_frames()
        frames = rs.align(rs.stream.color).process(pipeline.wait_for_frames())
        color, depth = frames.get_color_frame(), frames.get_depth_frame()
        if not color or not depth:
            raise CameraError("the camera delivered no aligned colour and depth frame")
        i = color.profile.as_video_stream_profile().get_intrinsics()
        intrinsics = Intrinsics(i.width, i.height, i.fx, i.fy, i.ppx, i.ppy)
        return frame_from_arrays(np.asanyarray(color.get_data()).copy(),
                                 np.asanyarray(depth.get_data()).copy(), depth_scale_m=scale,
                                 intrinsics=intrinsics, device=name)
    finally:
        pipeline.stop()


def load_camera_pose(path: str | Path) -> NDArray[np.float64]:
    """``T_base_camera`` (4x4, m) from a camera pose file; errors name the file and field."""
    source = str(path)
    try:
        data: Any = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError("--camera-pose", f"cannot read {source!r}: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != POSE_FORMAT:
        raise InputError("format", f"expected {POSE_FORMAT!r}", source=source)
    if data.get("version") != POSE_VERSION:
        raise InputError("version", f"unsupported {data.get('version')!r}; this reads "
                                    f"{POSE_VERSION}", source=source)
    try:
        T = np.array(data["T_base_camera"], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise InputError("T_base_camera", "missing or not numbers; valid: a 4x4 rigid "
                                          "transform (m)", source=source) from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError("T_base_camera", f"shape {T.shape}; valid: 4x4 finite numbers",
                         source=source)
    return T
