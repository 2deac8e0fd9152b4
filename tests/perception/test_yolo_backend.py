"""The optional YOLO11 + SAM 2 backend (``perception.yolo_backend``) and its CLI options.

Three layers:

- the CLI's one-line errors (exit 2) for yolo-sam without weights or without ultralytics,
  which run everywhere;
- the shared plumbing from masks to a Scene (``detections_from_instances``), fed with the
  masks the geometric segmenter found on a rendered scene, which runs everywhere;
- the ultralytics code path itself, with UNTRAINED models built from their configs and
  saved as weight files (the real weights are user-supplied). Their predictions are
  garbage; what is checked is that the path runs and gives a well-formed output. Skipped
  where ultralytics is not installed (the project's test environment).
"""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from desk_tamp.cli import main
from desk_tamp.perception.detector import HOLDER_LABEL, UNKNOWN_LABEL, FrameGeometry
from desk_tamp.perception.pipeline import PerceptionResult, perceive_scene
from desk_tamp.perception.scene_build import build_scene
from desk_tamp.perception.snapshot import Snapshot, save_snapshot
from desk_tamp.perception.table import estimate_table
from desk_tamp.perception.yolo_backend import (
    NAME_PREFIX,
    PAPER_CLASS_MAP,
    MaskedInstance,
    detections_from_instances,
)
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.model import Kind
from desk_tamp.sim.desk_snapshot import render_snapshot

HAVE_ULTRALYTICS = importlib.util.find_spec("ultralytics") is not None
PAPER_NAMES = ("eraser", "pen", "paper", "box", "book", "ruler", "lead_case", "triangle",
               "pen_holder")
"""The paper's dataset classes, in a fixed index order for the untrained test model."""
DATASET_NAME = {v: k for k, v in PAPER_CLASS_MAP.items() if v is not None}


@cache
def _rendered(name: str) -> tuple[Snapshot, PerceptionResult]:
    snapshot = render_snapshot(builtin_scene(name), seed=0)
    return snapshot, perceive_scene(snapshot)


def _frame(snapshot: Snapshot) -> FrameGeometry:
    points = snapshot.camera.back_project(snapshot.depth_m)
    table, heights = estimate_table(points, snapshot.depth_m, snapshot.camera)
    return FrameGeometry(points_base_m=points, heights_m=heights, table=table)


def _one_error_line(capsys: pytest.CaptureFixture) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


# --- CLI errors -------------------------------------------------------------------------

def test_yolo_sam_without_weight_options_is_a_one_line_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["perceive", str(tmp_path), "--detector", "yolo-sam"]) == 2
    assert "--yolo-weights" in _one_error_line(capsys)


def test_yolo_sam_with_missing_weight_files_is_a_one_line_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    sam = tmp_path / "sam2_t.pt"
    sam.write_bytes(b"not read: the YOLO file is checked first")
    assert main(["perceive", str(tmp_path), "--detector", "yolo-sam", "--yolo-weights",
                 str(tmp_path / "missing.pt"), "--sam-weights", str(sam)]) == 2
    line = _one_error_line(capsys)
    assert "--yolo-weights" in line and "missing.pt" in line
    assert main(["perceive", str(tmp_path), "--detector", "yolo-sam", "--yolo-weights",
                 str(sam), "--sam-weights", str(tmp_path)]) == 2  # a directory
    assert "--sam-weights" in _one_error_line(capsys)


@pytest.mark.skipif(HAVE_ULTRALYTICS, reason="ultralytics is installed here")
def test_yolo_sam_without_ultralytics_is_a_one_line_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    for f in ("yolo.pt", "sam.pt"):
        (tmp_path / f).write_bytes(b"never read without ultralytics")
    assert main(["perceive", str(tmp_path), "--detector", "yolo-sam", "--yolo-weights",
                 str(tmp_path / "yolo.pt"), "--sam-weights", str(tmp_path / "sam.pt")]) == 2
    line = _one_error_line(capsys)
    assert "ultralytics" in line and "desk-tamp[yolo]" in line


def test_weights_without_yolo_sam_are_a_one_line_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["perceive", str(tmp_path), "--sam-weights", str(tmp_path / "s.pt")]) == 2
    assert "--sam-weights" in _one_error_line(capsys)


# --- shared plumbing: masks -> detections -> Scene ---------------------------------------

@pytest.mark.slow
def test_instances_with_the_segmenters_masks_give_the_geometric_scene() -> None:
    """Masks labelled with the paper's class names measure and build exactly as the
    geometric detector's own; a 'box' instance is reported as unknown and skipped."""
    snapshot, geometric = _rendered("C331")
    out = geometric.output
    assert out.holder is not None
    instances = [MaskedInstance(HOLDER_LABEL, 0.9, (0, 0, 1, 1), out.holder.mask)]
    instances += [MaskedInstance(DATASET_NAME[d.label], 0.8, (0, 0, 1, 1), d.mask)
                  for d in out.detections if d.kind is not None]
    book = next(d for d in out.detections if d.kind is Kind.BOOK)
    instances.append(MaskedInstance("box", 0.7, (0, 0, 1, 1), book.mask))
    frame = _frame(snapshot)
    mine = detections_from_instances(instances, snapshot, frame, class_map=PAPER_CLASS_MAP,
                                     name=f"{NAME_PREFIX} (test masks)")
    assert mine.name.startswith(NAME_PREFIX)
    assert mine.holder is not None
    assert abs(mine.holder.x_m - out.holder.x_m) < 1e-3
    boxes = [d for d in mine.detections if "'box'" in d.reason]
    assert len(boxes) == 1 and boxes[0].label == UNKNOWN_LABEL
    assert "no Kind in the scene model" in boxes[0].reason
    scene, _ = build_scene(mine, frame.table, name="yolo-sam")
    assert "yolo-sam" in scene.description
    want = {(o.kind, round(o.pose.x_m, 3), round(o.pose.y_m, 3), o.support)
            for o in geometric.scene.objects}
    got = {(o.kind, round(o.pose.x_m, 3), round(o.pose.y_m, 3), o.support)
           for o in scene.objects}
    assert got == want


def test_classes_outside_the_map_are_unknown() -> None:
    """A model whose names are not the paper's (e.g. COCO's) yields only unknown labels."""
    from .synthetic import Box, synthetic_snapshot

    block = Box(x_m=(0.40, 0.46), y_m=(-0.10, -0.06), top_m=0.012, rgb=(40, 90, 160))
    snapshot = synthetic_snapshot(boxes=(block,))
    frame = _frame(snapshot)
    with np.errstate(invalid="ignore"):
        mask = frame.heights_m > 0.006
    out = detections_from_instances([MaskedInstance("person", 0.5, (0, 0, 1, 1), mask)],
                                    snapshot, frame, class_map=PAPER_CLASS_MAP,
                                    name=NAME_PREFIX)
    assert out.holder is None and len(out.detections) == 1
    d = out.detections[0]
    assert d.label == UNKNOWN_LABEL and "not in the class map" in d.reason
    assert abs(d.geometry.centre_xy_m[0] - 0.43) < 0.003
    assert abs(d.top_m - 0.012) < 0.002


# --- ultralytics itself, untrained models --------------------------------------------------

def _untrained_weights(directory: Path) -> tuple[Path, Path]:
    """An untrained YOLO11n with the paper's nine class names and an untrained SAM 2 tiny,
    saved as weight files the way user-supplied ones would be."""
    import torch
    from ultralytics.models.sam.build import build_sam2_t
    from ultralytics.nn.tasks import DetectionModel

    model = DetectionModel("yolo11n.yaml", nc=len(PAPER_NAMES), verbose=False)  # no download
    model.names = dict(enumerate(PAPER_NAMES))
    yolo_path = directory / "yolo11n-untrained.pt"
    torch.save({"model": model, "train_args": {"task": "detect"}}, yolo_path)
    sam_path = directory / "sam2_t.pt"  # ultralytics picks the SAM 2 builder by file name
    torch.save({"model": build_sam2_t().state_dict()}, sam_path)
    return yolo_path, sam_path


@pytest.mark.slow
def test_untrained_models_run_end_to_end_and_give_a_well_formed_output(
        tmp_path: Path) -> None:
    pytest.importorskip("ultralytics")
    from desk_tamp.perception.yolo_backend import YoloSamDetector

    yolo_path, sam_path = _untrained_weights(tmp_path)
    # confidence 0: an untrained head scores everything near zero; keep three boxes so
    # SAM is prompted and every mask goes through the shared geometry.
    detector = YoloSamDetector(yolo_path, sam_path, confidence=0.0, max_detections=3,
                               device="cpu")
    assert detector.name.startswith(NAME_PREFIX) and "user-supplied" in detector.name
    assert tuple(detector.model_class_names.values()) == PAPER_NAMES
    snapshot, _ = _rendered("C331")
    instances = detector.instances(snapshot.rgb)
    assert 1 <= len(instances) <= 3
    for inst in instances:
        assert inst.class_name in PAPER_NAMES and 0.0 <= inst.confidence <= 1.0
        assert inst.mask.shape == snapshot.depth_m.shape and inst.mask.dtype == np.bool_
    out = detector.detect(snapshot, _frame(snapshot))
    assert out.name == detector.name
    allowed = {k.value for k in Kind} | {UNKNOWN_LABEL}
    for d in out.detections:
        assert d.label in allowed and d.reason.startswith("YOLO ")
        assert d.mask.shape == snapshot.depth_m.shape
        assert np.isfinite(d.geometry.centre_xy_m).all() and np.isfinite(d.top_m)


@pytest.mark.slow
def test_cli_runs_the_untrained_backend_and_names_it(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture) -> None:
    """Exit 0 with a scene, or exit 1 (perception failed: garbage masks rarely fit a cup);
    either way the report names the yolo-sam detector."""
    pytest.importorskip("ultralytics")
    yolo_path, sam_path = _untrained_weights(tmp_path)
    snapshot, _ = _rendered("C331")
    save_snapshot(snapshot, tmp_path / "snap")
    rc = main(["perceive", str(tmp_path / "snap"), "--detector", "yolo-sam",
               "--yolo-weights", str(yolo_path), "--sam-weights", str(sam_path)])
    captured = capsys.readouterr()
    assert rc in (0, 1)
    assert f"{NAME_PREFIX} (YOLO11 {yolo_path.name}" in captured.out + captured.err
