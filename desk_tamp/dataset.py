"""``desk-tamp dataset``: seeded synthetic RGB-D desks with ground truth and YOLO labels.

Each desk is a :func:`desk_tamp.scene.perception_desk.perception_desk` built in the
pybullet world, recoloured and lit as drawn for it (:class:`Appearance`: table and
object colours, the light, the camera's pose off its mount) and rendered through the
D415 model with its depth noise. Only colours and the light change the picture; the
physics is the world's own. The output folder holds, per desk ``desk_NNNNN``::

    desks/desk_NNNNN/   color.png, depth.png, camera.json (a perceive snapshot),
                        scene.json (the ground truth), appearance.json
    images/desk_NNNNN.png          the colour image again, for YOLO
    labels/desk_NNNNN.txt          YOLO segmentation: class x1 y1 x2 y2 ... (normalised)
    labels_boxes/desk_NNNNN.txt    YOLO detection: class cx cy w h (normalised)
    data.yaml                      the class names

Labels are amodal: each object's whole footprint at its top face, projected through
the camera, even where something lies on it; what stands in the holder is not labelled
(only its top shows). Coordinates are normalised by the image size with (0, 0) the top
left corner of the top left pixel (YOLO's convention; the camera model's pixel centres
are half a pixel in). This module wires the simulator and perception together; every
import of ``desk_tamp.sim`` and ``desk_tamp.perception`` is inside a function.
"""

from __future__ import annotations

import colorsys
import json
import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from desk_tamp.geometry import regular_polygon
from desk_tamp.quiet_stdout import QuietStdout
from desk_tamp.scene.io import dumps
from desk_tamp.scene.model import HOLDER, Kind, Scene

CLASSES = (*(k.value for k in Kind), "pen_holder")
"""YOLO class names, by class index."""
MAX_DESKS = 100_000
CAMERA_SHIFT_M = (0.02, 0.02, 0.03)
"""Largest camera offset from its mount (m, x y z, uniform): a bracket re-mounted by hand."""
CAMERA_TILT_RAD = (math.radians(1.5), math.radians(1.5), math.radians(3.0))
"""Largest camera rotation off its mount (rad, about x y z, uniform)."""
TABLE_RGB = ((0.75, 0.60, 0.45), (0.55, 0.40, 0.28), (0.45, 0.45, 0.47), (0.20, 0.20, 0.22),
             (0.30, 0.45, 0.35), (0.80, 0.78, 0.72))
"""Desk tops: light and dark wood, grey and black laminate, a green mat, a pale top."""
COLOUR_JITTER = 0.06
"""Each colour channel moves by up to this much (uniform) from the drawn colour."""
LIGHT_ELEVATION_DEG = (40.0, 90.0)
LIGHT_AMBIENT = (0.45, 0.75)
LIGHT_DIFFUSE = (0.2, 0.5)
LIGHT_SPECULAR = (0.0, 0.1)
"""Ranges the light is drawn from (uniform; pybullet's default is 90 deg, 0.6, 0.35, 0.05)."""
HOLDER_LABEL_SIDES = 32


@dataclass(frozen=True)
class Appearance:
    """How one desk looks: RGB (0-1) of the table, the holder and each object (by id),
    the light (``desk_tamp.sim.camera.Lighting`` fields) and the camera's offset (m)
    and rotation (rad, about its own x y z) from the desk mount."""

    table_rgb: tuple[float, float, float]
    holder_rgb: tuple[float, float, float]
    object_rgb: tuple[tuple[str, tuple[float, float, float]], ...]
    light_direction: tuple[float, float, float]
    ambient: float
    diffuse: float
    specular: float
    camera_shift_m: tuple[float, float, float]
    camera_tilt_rad: tuple[float, float, float]


def _jitter(rgb: tuple[float, float, float], rng: np.random.Generator
            ) -> tuple[float, float, float]:
    out = np.clip(np.asarray(rgb) + rng.uniform(-COLOUR_JITTER, COLOUR_JITTER, 3), 0.0, 1.0)
    return tuple(round(float(v), 3) for v in out)  # type: ignore[return-value]


def _object_rgb(kind: Kind, rng: np.random.Generator) -> tuple[float, float, float]:
    """A colour a real object of ``kind`` may have (paper near white, the rest any hue)."""
    if kind is Kind.PAPER:
        v = float(rng.uniform(0.9, 1.0))
        return _jitter((v, v, v * float(rng.uniform(0.93, 1.0))), rng)
    if kind in (Kind.RULER, Kind.TRIANGLE_RULER):  # clear or tinted acrylic, drawn opaque
        sat, val = rng.uniform(0.1, 0.6), rng.uniform(0.55, 0.95)
    else:
        sat, val = rng.uniform(0.3, 0.9), rng.uniform(0.25, 0.95)
    r, g, b = colorsys.hsv_to_rgb(float(rng.uniform(0.0, 1.0)), float(sat), float(val))
    return round(r, 3), round(g, 3), round(b, 3)


def draw_appearance(scene: Scene, rng: np.random.Generator) -> Appearance:
    """Colours, light and camera offset for ``scene``, drawn from ``rng``."""
    table = _jitter(TABLE_RGB[int(rng.integers(len(TABLE_RGB)))], rng)
    grey = float(rng.uniform(0.3, 0.8))
    holder = _jitter((grey, grey, grey), rng)
    objects = tuple((o.id, _object_rgb(o.kind, rng)) for o in scene.objects)
    elevation = math.radians(float(rng.uniform(*LIGHT_ELEVATION_DEG)))
    azimuth = float(rng.uniform(-math.pi, math.pi))
    direction = (math.cos(elevation) * math.cos(azimuth),
                 math.cos(elevation) * math.sin(azimuth), math.sin(elevation))
    return Appearance(
        table_rgb=table, holder_rgb=holder, object_rgb=objects,
        light_direction=tuple(round(v, 4) for v in direction),  # type: ignore[arg-type]
        ambient=round(float(rng.uniform(*LIGHT_AMBIENT)), 3),
        diffuse=round(float(rng.uniform(*LIGHT_DIFFUSE)), 3),
        specular=round(float(rng.uniform(*LIGHT_SPECULAR)), 3),
        camera_shift_m=tuple(round(float(rng.uniform(-m, m)), 4)  # type: ignore[arg-type]
                             for m in CAMERA_SHIFT_M),
        camera_tilt_rad=tuple(round(float(rng.uniform(-m, m)), 5)  # type: ignore[arg-type]
                              for m in CAMERA_TILT_RAD))


def _rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    cx, sx, cy, sy, cz, sz = (math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry),
                              math.cos(rz), math.sin(rz))
    x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return z @ y @ x


def jittered_camera(scene: Scene, appearance: Appearance) -> Any:
    """The desk camera (:func:`desk_tamp.sim.desk_snapshot.desk_camera`) moved off its
    mount as drawn."""
    from desk_tamp.sim.desk_snapshot import desk_camera

    camera = desk_camera(scene)
    t = np.array(camera.T_base_camera)
    t[:3, 3] += appearance.camera_shift_m
    t[:3, :3] = t[:3, :3] @ _rotation(*appearance.camera_tilt_rad)
    return type(camera)(intrinsics=camera.intrinsics, T_base_camera=t, model=camera.model)


def render_desk(scene: Scene, appearance: Appearance, *, seed: int) -> Any:
    """Build ``scene`` in pybullet, recolour and light it, render the D415 snapshot.

    Returns a ``perception.snapshot.Snapshot`` (colour, noisy depth, the camera); the
    simulator's segmentation and poses are not passed on.
    """
    from desk_tamp.sim.camera import Lighting, select_renderer
    from desk_tamp.sim.config import SimConfig
    from desk_tamp.sim.desk_snapshot import capture_snapshot
    from desk_tamp.sim.simulation import Simulation, connect
    from desk_tamp.sim.world import build_world

    camera = jittered_camera(scene, appearance)
    sim = Simulation(connect(), SimConfig())
    try:
        renderer = select_renderer(sim.bc, prefer_egl=False)
        world = build_world(scene, sim=sim, seed=seed)
        bc = sim.bc
        colours = dict(appearance.object_rgb)
        bc.changeVisualShape(world.table_body, -1, rgbaColor=[*appearance.table_rgb, 1.0])
        bc.changeVisualShape(world.holder_body, -1, rgbaColor=[*appearance.holder_rgb, 1.0])
        for oid, obj in world.objects.items():
            # Every link of the body: a book's spine is a link of its own (sim/book.py).
            for link in range(-1, bc.getNumJoints(obj.body_id)):
                bc.changeVisualShape(obj.body_id, link, rgbaColor=[*colours[oid], 1.0])
        light = Lighting(direction=appearance.light_direction, ambient=appearance.ambient,
                         diffuse=appearance.diffuse, specular=appearance.specular)
        return capture_snapshot(bc, camera=camera, renderer=renderer, seed=seed,
                                source=f"dataset desk {scene.name!r}", lighting=light)
    finally:
        sim.close()


def desk_seed(seed: int, index: int) -> int:
    """The seed of desk ``index`` of a dataset drawn with ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def label_polygons(scene: Scene, camera: Any) -> list[tuple[int, np.ndarray]]:
    """(class index, polygon (N, 2) in pixels, OpenCV centres) of every labelled object:
    each desk object's footprint at its top face, and the holder's rim circle."""
    out = []
    for o in scene.objects:
        if o.support == HOLDER:
            continue
        corners = np.column_stack([o.footprint, np.full(len(o.footprint), o.top_z_m)])
        out.append((CLASSES.index(o.kind.value), corners))
    h = scene.holder
    rim = regular_polygon(h.radius_m, (h.x_m, h.y_m), HOLDER_LABEL_SIDES)
    top = scene.table.top_z_m + h.height_m
    out.append((CLASSES.index("pen_holder"), np.column_stack([rim, np.full(len(rim), top)])))
    return [(cls, camera.project(points)[0]) for cls, points in out]


def yolo_lines(polygons: list[tuple[int, np.ndarray]], *, width_px: int, height_px: int
               ) -> tuple[list[str], list[str]]:
    """YOLO segmentation and box lines (normalised) for polygons in pixels; objects
    wholly out of view are left out, the rest clipped to the image."""
    seg, box = [], []
    for cls, poly in polygons:
        edge = poly + 0.5  # pixel centres -> pixel-edge coordinates
        x = np.clip(edge[:, 0], 0.0, width_px) / width_px
        y = np.clip(edge[:, 1], 0.0, height_px) / height_px
        if x.max() - x.min() <= 0.0 or y.max() - y.min() <= 0.0:
            continue
        seg.append(f"{cls} " + " ".join(f"{a:.6f} {b:.6f}" for a, b in zip(x, y, strict=True)))
        box.append(f"{cls} {0.5 * (x.min() + x.max()):.6f} {0.5 * (y.min() + y.max()):.6f} "
                   f"{x.max() - x.min():.6f} {y.max() - y.min():.6f}")
    return seg, box


def generated_desks(count: int, *, seed: int) -> Iterator[tuple[str, Scene, Appearance, int]]:
    """(name, scene, appearance, render seed) of each desk of a dataset, in order."""
    from desk_tamp.scene.perception_desk import perception_desk

    for index in range(count):
        s = desk_seed(seed, index)
        scene = perception_desk(s)
        appearance = draw_appearance(scene, np.random.default_rng([s, 1]))
        yield f"desk_{index:05d}", scene, appearance, s % (2**31)


def write_dataset(count: int, *, seed: int, out: Path) -> int:
    """Generate ``count`` desks into ``out`` (see the module note); returns 0."""
    from desk_tamp.perception.snapshot import save_snapshot

    for sub in ("desks", "images", "labels", "labels_boxes"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    (out / "data.yaml").write_text(
        f"# desk-tamp dataset: {count} desks, seed {seed}\npath: {out.resolve()}\n"
        "train: images\nval: images\nnames:\n"
        + "".join(f"  {i}: {n}\n" for i, n in enumerate(CLASSES)), encoding="utf-8")
    for name, scene, appearance, render_seed in generated_desks(count, seed=seed):
        with QuietStdout():
            snapshot = render_desk(scene, appearance, seed=render_seed)
        folder = out / "desks" / name
        save_snapshot(snapshot, folder)
        (folder / "scene.json").write_text(dumps(scene), encoding="utf-8")
        (folder / "appearance.json").write_text(json.dumps(asdict(appearance), indent=1),
                                                encoding="utf-8")
        (out / "images" / f"{name}.png").write_bytes((folder / "color.png").read_bytes())
        i = snapshot.camera.intrinsics
        seg, box = yolo_lines(label_polygons(scene, snapshot.camera), width_px=i.width_px,
                              height_px=i.height_px)
        (out / "labels" / f"{name}.txt").write_text("\n".join(seg) + "\n", encoding="utf-8")
        (out / "labels_boxes" / f"{name}.txt").write_text("\n".join(box) + "\n",
                                                          encoding="utf-8")
        print(f"{name}: {len(scene.objects)} objects, {len(seg)} labels -> {folder}")
    return 0
