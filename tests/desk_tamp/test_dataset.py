"""``desk-tamp dataset``: a generated desk's files agree with each other and repeat."""

from __future__ import annotations

import json

import numpy as np
import pytest

from desk_tamp.cli import main
from desk_tamp.dataset import CLASSES
from desk_tamp.perception.snapshot import camera_from_dict, load_snapshot
from desk_tamp.scene.io import load
from desk_tamp.scene.model import HOLDER


def _generate(out, seed: int = 3) -> int:
    return main(["dataset", "--desks", "1", "--seed", str(seed), "--out", str(out)])


def _back_project(camera, uv_px: np.ndarray, z_m: float) -> np.ndarray:
    """Base-frame points (N, 2) where the pixel rays meet the plane z = ``z_m``."""
    i = camera.intrinsics
    rays = np.column_stack([(uv_px[:, 0] - i.cx_px) / i.fx_px,
                            (uv_px[:, 1] - i.cy_px) / i.fy_px, np.ones(len(uv_px))])
    t = np.asarray(camera.T_base_camera)
    d = rays @ t[:3, :3].T
    s = (z_m - t[2, 3]) / d[:, 2]
    return t[:2, 3] + s[:, None] * d[:, :2]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "set"
    assert _generate(out) == 0
    return out


def test_labels_match_the_scene_file(dataset) -> None:
    desk = dataset / "desks" / "desk_00000"
    scene = load(desk / "scene.json")
    camera, _ = camera_from_dict(json.loads((desk / "camera.json").read_text()))
    snap = load_snapshot(desk)
    h, w = snap.depth_m.shape
    lines = (dataset / "labels" / "desk_00000.txt").read_text().split("\n")
    rows = [[float(v) for v in line.split()] for line in lines if line]
    boxes = [[float(v) for v in line.split()]
             for line in (dataset / "labels_boxes" / "desk_00000.txt").read_text().split("\n")
             if line]
    labelled = [o for o in scene.objects if o.support != HOLDER]
    assert len(rows) == len(boxes) == len(labelled) + 1  # the holder too
    for obj, row, box in zip(labelled, rows, boxes, strict=False):
        assert CLASSES[int(row[0])] == obj.kind.value == CLASSES[int(box[0])]
        assert all(0.0 < v < 1.0 for v in row[1:]), f"{obj.id} is not wholly in view"
        uv = np.asarray(row[1:]).reshape(-1, 2) * (w, h) - 0.5
        corners = _back_project(camera, uv, obj.top_z_m)
        assert np.allclose(corners, obj.footprint, atol=0.001), obj.id
        x, y = np.asarray(row[1::2]), np.asarray(row[2::2])
        assert np.allclose(box[1:], [(x.min() + x.max()) / 2, (y.min() + y.max()) / 2,
                                     x.max() - x.min(), y.max() - y.min()], atol=2e-6)
    holder = rows[-1]
    assert CLASSES[int(holder[0])] == "pen_holder"
    norm = np.asarray(holder[1:]).reshape(-1, 2)
    inside = np.all((norm > 0.0) & (norm < 1.0), axis=1)  # the image edge clips the rest
    assert np.count_nonzero(inside) >= 8
    rim = _back_project(camera, norm[inside] * (w, h) - 0.5,
                        scene.table.top_z_m + scene.holder.height_m)
    radius = np.hypot(rim[:, 0] - scene.holder.x_m, rim[:, 1] - scene.holder.y_m)
    assert np.allclose(radius, scene.holder.radius_m, atol=0.001)


def test_the_labelled_objects_are_in_the_picture(dataset) -> None:
    # The labels are drawn from the scene file; the picture from the world: a sheet's
    # label must cover pixels of the sheet's colour, not of the table.
    desk = dataset / "desks" / "desk_00000"
    scene = load(desk / "scene.json")
    colours = dict((k, v) for k, v in json.loads((desk / "appearance.json").read_text())
                   ["object_rgb"])
    snap = load_snapshot(desk)
    camera = snap.camera
    for obj in scene.objects:
        if obj.support == HOLDER or scene.resting_on(obj.id):
            continue
        uv, _ = camera.project(np.append(obj.pose.xy, obj.top_z_m)[None, :])
        u, v = np.round(uv[0]).astype(int)
        seen = snap.rgb[v, u].astype(float) / 255.0
        assert np.abs(seen - colours[obj.id]).max() < 0.35, obj.id


def test_the_same_seed_gives_the_same_dataset(dataset, tmp_path) -> None:
    assert _generate(tmp_path / "again") == 0
    for rel in ("labels/desk_00000.txt", "labels_boxes/desk_00000.txt",
                "desks/desk_00000/scene.json", "desks/desk_00000/appearance.json",
                "desks/desk_00000/depth.png", "desks/desk_00000/color.png"):
        assert (tmp_path / "again" / rel).read_bytes() == (dataset / rel).read_bytes(), rel


@pytest.mark.parametrize(("args", "field"), [
    (["--desks", "0"], "--desks"), (["--desks", "2", "--seed", "-1"], "--seed"),
    (["--desks", "1", "--out", "@file"], "--out"), (["--desks", "1", "--out", "@full"], "--out")])
def test_bad_arguments_exit_2_with_one_line(args, field, tmp_path, capsys) -> None:
    (tmp_path / "file").write_text("x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    args = [a.replace("@", f"{tmp_path}/") for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "new")]
    assert main(["dataset", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0], err
    assert not (tmp_path / "new").exists()
