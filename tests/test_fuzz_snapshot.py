"""The fuzzed front door, part 2: RGB-D snapshot folders given to ``desk-tamp perceive``.

Each generated folder breaks one documented rule of ``perception.snapshot`` (a missing
or corrupt PNG, the wrong bit depth or colour type, a size that disagrees with the
camera JSON, a broken camera JSON: non-finite or non-rigid pose, bad intrinsics, bad
units). Each must be rejected with exit 2 and one line (C libraries' own lines, such as
libpng's, count), no traceback, nothing written, within 5 s; a PNG that declares a
huge image is refused from its header, before any pixel is decoded.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import struct
import tempfile
import zlib
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from desk_tamp.perception.camera import d415_desk_camera
from desk_tamp.perception.snapshot import Snapshot, save_snapshot

from .fuzz_helpers import (
    COLD_START_S,
    MAX_PEAK_RSS_MB,
    assert_rejected,
    call_cli,
    listing,
    run_child,
)

WIDTH_PX, HEIGHT_PX = 64, 48
DEPTH_M = 0.93


@pytest.fixture(scope="module")
def valid_snapshot(tmp_path_factory) -> Path:
    """A small valid snapshot folder (64 x 48 px, flat depth at 0.93 m)."""
    import desk_tamp.perception.pipeline  # noqa: F401  (warm imports: time the rejection)

    camera = d415_desk_camera(width_px=WIDTH_PX, height_px=HEIGHT_PX)
    rgb = np.random.default_rng(0).integers(0, 255, (HEIGHT_PX, WIDTH_PX, 3), dtype=np.uint8)
    depth = np.full((HEIGHT_PX, WIDTH_PX), DEPTH_M, dtype=np.float32)
    return save_snapshot(Snapshot(rgb=rgb, depth_m=depth, camera=camera),
                         tmp_path_factory.mktemp("valid") / "snap")


def _png(image: np.ndarray) -> bytes:
    ok, buffer = cv2.imencode(".png", image)
    assert ok
    return buffer.tobytes()


def _png_declaring(width: int, height: int, *, depth: int = 8, colour: int = 2) -> bytes:
    """A tiny PNG whose header declares ``width x height`` (its data is one empty row)."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(b"\x00")) + chunk(b"IEND", b""))


BAD_CAMERA_VALUES: dict[str, list[Any]] = {
    "width_px": [0, 1, -64, 64.5, 5000, 10**6, math.nan, "64", None, True],
    "height_px": [0, -48, 48.5, 5000, math.inf, "48", None],
    "fx_px": [0, -10, math.nan, math.inf, "f", None],
    "fy_px": [0, -10, math.nan, -math.inf, [], None],
    "cx_px": [math.nan, math.inf, "c", None],
    "cy_px": [math.nan, -math.inf, {}, None],
    "depth_unit_m": [0, -0.001, 1.0, 1e-9, math.nan, "mm", None],
    "format": ["desk-tamp-rgb", 1, None],
    "version": [2, 0, "1"],
}


@st.composite
def snapshot_mutations(draw: st.DrawFn) -> tuple[str, str, Any]:
    """(what, which file, how): one rule of the snapshot layout broken."""
    how = draw(st.sampled_from(["missing", "garbage", "truncated", "corrupt", "format", "size",
                                "declared", "camera", "pose", "camera-json", "units"]))
    target = draw(st.sampled_from(["color.png", "depth.png"]))
    if how == "missing":
        return f"no {target}", draw(st.sampled_from(["color.png", "depth.png",
                                                     "camera.json"])), None
    if how == "garbage":
        return f"garbage {target}", target, draw(st.binary(max_size=2000))
    if how == "truncated":
        return f"{target} truncated", target, ("cut", draw(st.floats(0.0, 0.95)))
    if how == "corrupt":
        return f"{target} bytes flipped", target, ("flip", draw(st.integers(40, 400)))
    if how == "format":
        rng = np.random.default_rng(draw(st.integers(0, 9)))
        image = draw(st.sampled_from([
            rng.integers(0, 255, (HEIGHT_PX, WIDTH_PX), dtype=np.uint8),
            rng.integers(0, 65535, (HEIGHT_PX, WIDTH_PX, 3), dtype=np.uint16),
            rng.integers(90, 95, (HEIGHT_PX, WIDTH_PX, 3), dtype=np.uint8)
            if target == "depth.png" else rng.integers(0, 255, (HEIGHT_PX, WIDTH_PX),
                                                       dtype=np.uint16)]))
        return f"{target} as {image.dtype} {image.shape}", target, _png(image)
    if how == "size":
        dw, dh = draw(st.sampled_from([(1, 0), (0, -1), (-32, -24), (64, 48)]))
        dtype = np.uint8 if target == "color.png" else np.uint16
        shape = (HEIGHT_PX + dh, WIDTH_PX + dw) + ((3,) if target == "color.png" else ())
        return f"{target} {shape}", target, _png(np.full(shape, 200, dtype=dtype))
    if how == "declared":
        side = draw(st.sampled_from([60_000, 2**31 - 1, 100_000]))
        return (f"{target} declares {side}x{side}", target,
                _png_declaring(side, side, depth=8 if target == "color.png" else 16,
                               colour=2 if target == "color.png" else 0))
    if how == "camera":
        key = draw(st.sampled_from(sorted(BAD_CAMERA_VALUES)))
        return f"camera {key}", "camera.json", ("value", key,
                                                draw(st.sampled_from(BAD_CAMERA_VALUES[key])))
    if how == "pose":
        kind = draw(st.sampled_from(["nan", "inf", "scaled", "mirrored", "sheared",
                                     "last-row", "shape", "strings"]))
        return f"T_base_camera {kind}", "camera.json", ("pose", kind,
                                                        draw(st.integers(0, 3)))
    if how == "camera-json":
        kind = draw(st.sampled_from(["garbage", "truncated", "duplicate", "deep", "list",
                                     "missing-intrinsics", "missing-pose"]))
        return f"camera.json {kind}", "camera.json", ("json", kind, draw(st.binary(
            max_size=500)))
    return "implausible depth", "depth.png", ("units", draw(st.sampled_from([0, 50, 20_000])))


def _camera_json(original: dict[str, Any], change: tuple) -> bytes:
    data = json.loads(json.dumps(original))
    if change[0] == "value":
        _, key, value = change
        (data if key in ("depth_unit_m", "format", "version") else data["intrinsics"])[key] = value
        return json.dumps(data).encode()
    if change[0] == "pose":
        _, kind, k = change
        t = np.array(data["T_base_camera"], dtype=float)
        if kind == "nan":
            t[k % 3, k] = math.nan
        elif kind == "inf":
            t[k % 3, 3] = math.inf
        elif kind == "scaled":
            t[:3, :3] *= 1.5
        elif kind == "mirrored":
            t[:3, k % 3] *= -1.0
        elif kind == "sheared":
            t[0, 1] += 0.3
        elif kind == "last-row":
            t[3, k] += 1.0
        data["T_base_camera"] = t.tolist()
        if kind == "shape":
            data["T_base_camera"] = t[:3].tolist()
        if kind == "strings":
            data["T_base_camera"] = [["1"] * 4] * 4
        return json.dumps(data).encode()
    _, kind, garbage = change
    text = json.dumps(data)
    if kind == "garbage":
        return garbage if not garbage.strip().startswith(b"{") else b"\xff" + garbage
    if kind == "truncated":
        return text[: len(text) // 2].encode()
    if kind == "duplicate":
        return (text[:-1] + ', "depth_unit_m": 0.001}').encode()
    if kind == "deep":
        return (text[:-1] + ', "source": ' + "[" * 3000 + "]" * 3000 + "}").encode()
    if kind == "list":
        return json.dumps([data]).encode()
    data.pop("intrinsics" if kind == "missing-intrinsics" else "T_base_camera")
    return json.dumps(data).encode()


def _apply(folder: Path, target: str, change: Any) -> None:
    path = folder / target
    if change is None:
        path.unlink()
    elif isinstance(change, bytes):
        path.write_bytes(change)
    elif target == "camera.json":
        path.write_bytes(_camera_json(json.loads(path.read_text()), change))
    elif change[0] == "cut":
        data = path.read_bytes()
        path.write_bytes(data[: int(change[1] * len(data))])
    elif change[0] == "flip":
        data = bytearray(path.read_bytes())
        at = min(change[1], len(data) - 20)
        data[at : at + 8] = bytes(b ^ 0xA5 for b in data[at : at + 8])
        path.write_bytes(bytes(data))
    else:  # units: the depth in other units than camera.json says
        scale = change[1]
        depth = np.full((HEIGHT_PX, WIDTH_PX), DEPTH_M * 1000 * scale / 1000, dtype=np.float64)
        path.write_bytes(_png(np.clip(depth, 0, 65535).astype(np.uint16)))


@given(case=snapshot_mutations())
def test_every_broken_snapshot_folder_is_rejected_in_one_line(valid_snapshot, case):
    what, target, change = case
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        snap = root / "snap"
        shutil.copytree(valid_snapshot, snap)
        _apply(snap, target, change)
        before = listing(root)
        result = call_cli(["perceive", str(snap), "--out", str(root / "scene.json"),
                           "--overlay", str(root / "overlay.png")])
        assert_rejected(result, what=what)
        assert listing(root) == before, what


def test_the_valid_snapshot_is_accepted(valid_snapshot, tmp_path):
    """The mutations start from a folder that loads (perception itself may find no desk)."""
    from desk_tamp.perception.snapshot import load_snapshot

    snap = load_snapshot(valid_snapshot)
    assert snap.rgb.shape == (HEIGHT_PX, WIDTH_PX, 3)
    assert float(np.median(snap.depth_m)) == pytest.approx(DEPTH_M, abs=1e-3)


def test_a_folder_of_fifos_and_a_huge_png_are_refused_unread(valid_snapshot, tmp_path):
    snap = tmp_path / "snap"
    shutil.copytree(valid_snapshot, snap)
    (snap / "camera.json").unlink()
    os.mkfifo(snap / "camera.json")
    result = call_cli(["perceive", str(snap)])
    assert_rejected(result, what="FIFO camera.json")
    assert "a FIFO" in result.err
    (snap / "camera.json").unlink()
    shutil.copy(valid_snapshot / "camera.json", snap / "camera.json")
    # A 70 MB PNG (random bytes after a valid header) is refused by size, unread.
    (snap / "color.png").write_bytes(_png_declaring(WIDTH_PX, HEIGHT_PX)
                                     + os.urandom(70 * 1024 * 1024))
    result, peak_mb = run_child(["perceive", str(snap), "--out", str(tmp_path / "s.json")],
                                cwd=tmp_path)
    assert_rejected(result, what="70 MB color.png", max_s=COLD_START_S)
    assert "larger than" in result.err and peak_mb < MAX_PEAK_RSS_MB
    assert not (tmp_path / "s.json").exists()
