"""An RGB-D snapshot on disk: colour PNG, 16-bit depth PNG and a camera JSON.

Layout of a snapshot directory::

    color.png     8-bit RGB (or RGBA, alpha ignored), H x W
    depth.png     16-bit single channel, depth along the optical axis in units of
                  ``depth_unit_m`` (default 0.001: millimetres), 0 = no depth; aligned
                  to the colour image (same H x W, same intrinsics)
    camera.json   {"format": "desk-tamp-rgbd", "version": 1, "depth_unit_m": 0.001,
                   "model": "...", "intrinsics": {"width_px", "height_px", "fx_px",
                   "fy_px", "cx_px", "cy_px"}, "T_base_camera": 4x4 row-major (m),
                   "source": "..." (optional, free text)}

A real D415 capture saved this way (``rs2::align`` to colour, the colour stream's
intrinsics, a hand-eye calibration for ``T_base_camera``) loads the same way. Loading
checks files, image types and sizes, and that the depth's units are plausible
(the median valid depth must be 0.1-10 m), raising :class:`InputError` naming the field.
"""

from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import InputError
from desk_tamp.perception.camera import CameraModel, Intrinsics
from desk_tamp.quiet_stdout import QuietStderr
from desk_tamp.userfile import decode_text, parse_json, path_text, read_bytes, short

FORMAT = "desk-tamp-rgbd"
VERSION = 1
COLOR_FILE = "color.png"
DEPTH_FILE = "depth.png"
CAMERA_FILE = "camera.json"
PLAUSIBLE_DEPTH_M = (0.1, 10.0)
"""Range the median valid depth must fall in (m); outside it the units are wrong."""
MAX_SIDE_PX = 4096
"""Largest image width or height accepted (px): the D415's largest stream is 1920x1080."""
MAX_IMAGE_BYTES = 64 * 1024 * 1024
"""Largest PNG file read (bytes): a 4096x4096 16-bit PNG without compression is 32 MiB."""
MAX_CAMERA_BYTES = 64 * 1024
"""Largest camera JSON read (bytes); a real one is ~600 bytes."""
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PNG_RGB, PNG_RGBA, PNG_GREY = 2, 6, 0
"""PNG colour types (IHDR): truecolour, truecolour with alpha, greyscale."""


@dataclass(frozen=True)
class Snapshot:
    """One aligned RGB-D frame: ``rgb`` (H, W, 3 uint8), ``depth_m`` (H, W float32, m along
    the optical axis, 0 = invalid), the camera, and a free-text ``source`` note."""

    rgb: NDArray[np.uint8] = field(repr=False)
    depth_m: NDArray[np.float32] = field(repr=False)
    camera: CameraModel
    source: str = ""

    def __post_init__(self) -> None:
        rgb = np.array(self.rgb, dtype=np.uint8)
        depth = np.array(self.depth_m, dtype=np.float32)
        i = self.camera.intrinsics
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise InputError("rgb", f"shape {rgb.shape}; valid: (H, W, 3)")
        if rgb.shape[:2] != (i.height_px, i.width_px):
            raise InputError("rgb", f"{rgb.shape[1]}x{rgb.shape[0]} px but the intrinsics say "
                                    f"{i.width_px}x{i.height_px}")
        if depth.shape != rgb.shape[:2]:
            raise InputError("depth_m", f"{depth.shape[1]}x{depth.shape[0]} px; valid: the "
                                        f"colour image's {rgb.shape[1]}x{rgb.shape[0]}")
        depth = np.where(np.isfinite(depth) & (depth > 0.0), depth, 0.0).astype(np.float32)
        rgb.flags.writeable = False
        depth.flags.writeable = False
        object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "depth_m", depth)


def save_snapshot(snapshot: Snapshot, directory: str | Path, *,
                  depth_unit_m: float = 0.001) -> Path:
    """Write ``snapshot`` into ``directory`` (created if needed); returns the directory.

    Depth is rounded to ``depth_unit_m`` and stored as uint16 (max 65.535 m in mm).
    """
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise InputError("--save", f"{str(d)!r} exists and is not a directory")
    d.mkdir(parents=True, exist_ok=True)
    depth_units = np.round(np.asarray(snapshot.depth_m, np.float64) / depth_unit_m)
    depth_png = np.clip(depth_units, 0, 65535).astype(np.uint16)
    for name, image in ((COLOR_FILE, np.ascontiguousarray(snapshot.rgb[:, :, ::-1])),
                        (DEPTH_FILE, depth_png)):
        tmp = d / f".{name}.tmp.png"
        if not cv2.imwrite(str(tmp), image):
            raise InputError(name, f"could not write {str(d / name)!r}")
        tmp.replace(d / name)
    meta = {"format": FORMAT, "version": VERSION, "depth_unit_m": depth_unit_m,
            **snapshot.camera.to_dict(), "source": snapshot.source}
    tmp = d / f".{CAMERA_FILE}.tmp"
    tmp.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    tmp.replace(d / CAMERA_FILE)
    return d


def _number(raw: dict[str, Any], key: str, where: str) -> float:
    if key not in raw:
        raise InputError(f"{where}.{key}", "missing; valid: a number")
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{where}.{key}", f"{value!r}; valid: a finite number")
    return float(value)


def camera_from_dict(raw: Any, *, source: str = CAMERA_FILE) -> tuple[CameraModel, float]:
    """Parse the camera JSON's content: the camera model and the depth unit (m)."""
    if not isinstance(raw, dict):
        raise InputError("camera", "not a JSON object", source=source)
    try:
        if raw.get("format", FORMAT) != FORMAT:
            raise InputError("format", f"{raw.get('format')!r}; valid: {FORMAT!r}")
        if raw.get("version", VERSION) != VERSION:
            raise InputError("version", f"{raw.get('version')!r}; valid: {VERSION}")
        intr = raw.get("intrinsics")
        if not isinstance(intr, dict):
            raise InputError("intrinsics", "missing or not an object; valid: {width_px, "
                                           "height_px, fx_px, fy_px, cx_px, cy_px}")
        sizes = {}
        for key in ("width_px", "height_px"):
            value = _number(intr, key, "intrinsics")
            if value != int(value) or not 2 <= value <= MAX_SIDE_PX:
                raise InputError(f"intrinsics.{key}", f"{value}; valid: an integer from 2 to "
                                                      f"{MAX_SIDE_PX}")
            sizes[key] = int(value)
        intrinsics = Intrinsics(**sizes, **{k: _number(intr, k, "intrinsics")
                                            for k in ("fx_px", "fy_px", "cx_px", "cy_px")})
        if "T_base_camera" not in raw:
            raise InputError("T_base_camera", "missing; valid: a 4x4 rigid transform (m)")
        try:
            matrix = np.array(raw["T_base_camera"], dtype=float)
        except (TypeError, ValueError):
            raise InputError("T_base_camera", "not a 4x4 array of numbers") from None
        unit = _number(raw, "depth_unit_m", "camera") if "depth_unit_m" in raw else 0.001
        if not 1e-5 <= unit <= 0.01:
            raise InputError("depth_unit_m", f"{unit}; valid: 1e-5 to 0.01 (0.001 = mm)")
        model_name = raw.get("model", "generic pinhole")
        if not isinstance(model_name, str) or len(model_name) > 200:
            raise InputError("model", f"{short(model_name)}; valid: a text of at most 200 "
                                      "characters")
        model = CameraModel(intrinsics=intrinsics, T_base_camera=matrix, model=model_name)
    except InputError as err:
        raise err.with_source(source) from None
    return model, unit


def _png_header(data: bytes, name: str) -> tuple[int, int, int, int]:
    """(width px, height px, bit depth, colour type) from a PNG's IHDR chunk."""
    if len(data) < 33 or data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise InputError(name, "not a PNG image (no PNG signature and IHDR header); valid: "
                               "a PNG file")
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    return width, height, depth, colour


def _read_png(path: Path, name: str, *, size_px: tuple[int, int],
              formats: dict[tuple[int, int], str]) -> NDArray[Any]:
    """Decode the PNG at ``path`` after checking its header: ``size_px`` = (width, height)
    and (bit depth, colour type) one of ``formats`` (whose values describe them)."""
    if not path.exists() and not path.is_symlink():
        raise InputError(name, f"missing: no file {path_text(path)!r}")
    data = read_bytes(path, field=name, max_bytes=MAX_IMAGE_BYTES)
    width, height, depth, colour = _png_header(data, name)
    valid = " or ".join(formats.values())
    if (depth, colour) not in formats:
        raise InputError(name, f"PNG of bit depth {depth}, colour type {colour}; valid: "
                               f"{valid}")
    if (width, height) != size_px:
        raise InputError(name, f"{width}x{height} px; valid: {size_px[0]}x{size_px[1]} as "
                               "camera.json's intrinsics")
    with QuietStderr():  # libpng prints its own error line; ours follows
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.shape[:2] != (height, width):
        raise InputError(name, f"{path_text(path)!r} is a corrupt PNG (it does not decode); "
                               f"valid: a {valid} PNG")
    return image


def load_snapshot(directory: str | Path) -> Snapshot:
    """Read and validate a snapshot directory (see the module note for the layout)."""
    d = Path(directory)
    if not d.is_dir():
        raise InputError("snapshot", f"no such directory {str(d)!r}; valid: a directory with "
                                     f"{COLOR_FILE}, {DEPTH_FILE} and {CAMERA_FILE}")
    cam_path = d / CAMERA_FILE
    if not cam_path.exists() and not cam_path.is_symlink():
        raise InputError(CAMERA_FILE, f"missing: no file {path_text(cam_path)!r}")
    text = decode_text(read_bytes(cam_path, field=CAMERA_FILE, max_bytes=MAX_CAMERA_BYTES),
                       field=CAMERA_FILE)
    raw = parse_json(text, field=CAMERA_FILE)
    camera, unit = camera_from_dict(raw, source=path_text(cam_path))
    i = camera.intrinsics
    size = (i.width_px, i.height_px)
    color = _read_png(d / COLOR_FILE, COLOR_FILE, size_px=size,
                      formats={(8, PNG_RGB): "8-bit RGB", (8, PNG_RGBA): "8-bit RGBA"})
    depth = _read_png(d / DEPTH_FILE, DEPTH_FILE, size_px=size,
                      formats={(16, PNG_GREY): "16-bit single channel in units of "
                                               "depth_unit_m (mm)"})
    if color.dtype != np.uint8 or color.ndim != 3 or color.shape[2] not in (3, 4):
        raise InputError(COLOR_FILE, f"{color.dtype} with shape {color.shape}; valid: 8-bit "
                                     "RGB or RGBA")
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise InputError(DEPTH_FILE, f"{depth.dtype} with shape {depth.shape}; valid: 16-bit "
                                     "single channel in units of depth_unit_m (mm)")
    for name, image in ((COLOR_FILE, color), (DEPTH_FILE, depth)):
        if image.shape[:2] != (i.height_px, i.width_px):
            raise InputError(name, f"{image.shape[1]}x{image.shape[0]} px; valid: "
                                   f"{i.width_px}x{i.height_px} as camera.json's intrinsics")
    valid = depth[depth > 0]
    if valid.size < 0.05 * depth.size:
        raise InputError(DEPTH_FILE, f"only {valid.size} of {depth.size} pixels have depth; "
                                     "valid: a depth image aligned to colour")
    median_m = float(np.median(valid)) * unit
    lo, hi = PLAUSIBLE_DEPTH_M
    if not lo <= median_m <= hi:
        raise InputError(DEPTH_FILE, f"median depth {median_m:.4g} m with depth_unit_m {unit}; "
                                     f"valid: {lo}-{hi} m (wrong units? depth.png must be in "
                                     "depth_unit_m, default millimetres)")
    rgb = cv2.cvtColor(color[:, :, :3], cv2.COLOR_BGR2RGB)
    return Snapshot(rgb=rgb, depth_m=(depth.astype(np.float32) * np.float32(unit)),
                    camera=camera, source=str(raw.get("source", "")))
