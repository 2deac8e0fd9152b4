"""``perceive_scene``: one RGB-D snapshot → a Scene, its detections and the stage timings.

This is what the closed loop (``desk-tamp run --perception``) calls. It reads only the
snapshot: pixels, depth and the camera model.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from desk_tamp.errors import PerceptionError, SceneError, TableNotFoundError
from desk_tamp.perception.detector import (
    Detection,
    Detector,
    DetectorOutput,
    FrameGeometry,
    GeometricDetector,
)
from desk_tamp.perception.holder_contents import HolderItem
from desk_tamp.perception.scene_build import ASSUMED_PAPER_GSM, build_scene
from desk_tamp.perception.snapshot import Snapshot
from desk_tamp.perception.table import TableEstimate, estimate_table
from desk_tamp.scene.model import Scene, SceneObject


@dataclass(frozen=True)
class PerceptionTimings:
    """Wall time of each stage (s): back-projection, table fit, detection, scene building."""

    points_s: float
    table_s: float
    detect_s: float
    scene_s: float

    @property
    def total_s(self) -> float:
        """The whole perception time (s)."""
        return self.points_s + self.table_s + self.detect_s + self.scene_s

    def as_dict(self) -> dict[str, float]:
        """The stage times and the total (s) by name."""
        return {"points": self.points_s, "table": self.table_s, "detect": self.detect_s,
                "scene": self.scene_s, "total": self.total_s}


@dataclass(frozen=True)
class PerceptionResult:
    """The perceived scene, the detections behind its desk objects (same order), every raw
    detector output (unknown regions and the holder's contents included), the table
    estimate, and the timings. The scene lists the desk objects first, one per detection,
    then the objects seen standing in the holder, one per ``output.in_holder`` item."""

    scene: Scene
    detections: tuple[Detection, ...]
    output: DetectorOutput
    table: TableEstimate
    timings: PerceptionTimings

    @property
    def desk_objects(self) -> tuple[tuple[Detection, SceneObject], ...]:
        """Each desk object with the detection it came from."""
        return tuple(zip(self.detections, self.scene.objects, strict=False))

    @property
    def held_objects(self) -> tuple[tuple[HolderItem, SceneObject], ...]:
        """Each object seen in the holder with the holder item it came from."""
        held = self.scene.objects[len(self.detections):]
        return tuple(zip(self.output.in_holder, held, strict=True))


def perceive_scene(snapshot: Snapshot, *, detector: Detector | None = None,
                   name: str = "perceived", paper_gsm: float = ASSUMED_PAPER_GSM
                   ) -> PerceptionResult:
    """Perceive the desk in ``snapshot`` (default detector: :class:`GeometricDetector`).

    Raises :class:`PerceptionError` when no table or no pen holder is found, or when the
    perceived objects do not form a valid scene (the message says which check failed).
    """
    det = GeometricDetector() if detector is None else detector
    t0 = time.perf_counter()
    points = snapshot.camera.back_project(snapshot.depth_m)
    t1 = time.perf_counter()
    try:
        table, heights = estimate_table(points, snapshot.depth_m, snapshot.camera)
    except TableNotFoundError as err:
        raise PerceptionError(f"no table plane: {err}") from None
    t2 = time.perf_counter()
    output = det.detect(snapshot, FrameGeometry(points_base_m=points, heights_m=heights,
                                                table=table))
    t3 = time.perf_counter()
    try:
        scene, detections = build_scene(output, table, name=name, paper_gsm=paper_gsm)
    except ValueError as err:
        raise PerceptionError(str(err)) from None
    except SceneError as err:
        raise PerceptionError(f"the perceived objects are not a valid scene: {err}") from None
    t4 = time.perf_counter()
    timings = PerceptionTimings(points_s=t1 - t0, table_s=t2 - t1, detect_s=t3 - t2,
                                scene_s=t4 - t3)
    return PerceptionResult(scene=scene, detections=detections, output=output, table=table,
                            timings=timings)
