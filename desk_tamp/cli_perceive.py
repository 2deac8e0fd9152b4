"""``desk-tamp perceive``: an RGB-D snapshot (a folder, a rendered scene, or a RealSense
capture) → a perceived scene.

This module is the one place that wires the simulator and perception together: it
renders a built-in or file scene through the pybullet world (``desk_tamp.sim``), adds
the D415 depth noise, saves the snapshot and hands ONLY the snapshot to perception.
Every import of ``desk_tamp.sim`` and ``desk_tamp.perception`` is inside a function.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from desk_tamp.cli_args import bounded_float, seed
from desk_tamp.errors import InputError
from desk_tamp.quiet_stdout import QuietStdout

EXIT_OK = 0
EXIT_FAILED = 1
DETECTORS = ("geometric", "yolo-sam")
"""The ``--detector`` choices (``perception.detector``, ``perception.yolo_backend``)."""


def desk_camera(scene: Any, *, width_px: int = 640, height_px: int = 480,
                camera_height_m: float | None = None) -> Any:
    """The default D415 (``perception.camera``) over ``scene``'s table (its top_z_m)."""
    import numpy as np

    from desk_tamp.perception.camera import D415_DESK_MOUNT_HEIGHT_M, d415_desk_camera

    height = D415_DESK_MOUNT_HEIGHT_M if camera_height_m is None else camera_height_m
    if not 0.2 <= height <= 3.0:
        raise InputError("--camera-height", f"{height} m; valid: 0.2 to 3 m above the table")
    camera = d415_desk_camera(width_px=width_px, height_px=height_px, height_m=height)
    t = np.array(camera.T_base_camera)
    t[2, 3] += scene.table.top_z_m
    return type(camera)(intrinsics=camera.intrinsics, T_base_camera=t, model=camera.model)


def capture_snapshot(bc: Any, *, camera: Any, renderer: Any, seed: int, source: str) -> Any:
    """Render the pybullet client ``bc`` through ``camera`` and add the D415 depth noise.

    For the closed loop: call it on the running simulation (``sim.bc``) at any time;
    ``renderer`` is what ``desk_tamp.sim.camera.select_renderer`` returned for that client.
    Only the colour and the noisy depth go into the snapshot (no segmentation, no poses).
    """
    import numpy as np

    from desk_tamp.perception.noise import DepthNoiseModel
    from desk_tamp.perception.snapshot import Snapshot
    from desk_tamp.sim.camera import CameraIntrinsics, CameraPose, render

    i = camera.intrinsics
    far_m = 3.0 + float(camera.T_base_camera[2, 3])
    frame = render(bc, intrinsics=CameraIntrinsics.clipped(i, near_m=0.16, far_m=far_m),
        T_world_camera=CameraPose(np.array(camera.T_base_camera)), renderer=renderer)
    depth = np.where(frame.depth_m >= 0.999 * far_m, 0.0, frame.depth_m)
    noisy = DepthNoiseModel().apply(depth, rng=np.random.default_rng(seed))
    return Snapshot(rgb=frame.rgb, depth_m=noisy, camera=camera,
                    source=f"{source}; pybullet {renderer.value} render, D415 depth-noise model")


def render_snapshot(scene: Any, *, seed: int, width_px: int = 640, height_px: int = 480,
                    camera_height_m: float | None = None, prefer_egl: bool = False) -> Any:
    """Build ``scene`` in pybullet (seeded), render the desk camera, add D415 noise.

    Returns a ``perception.snapshot.Snapshot``: rendered colour, noisy depth (m, 0 =
    no return), the camera model. The seed drives both the world's random parts and the
    depth noise. The simulator's segmentation and object poses are NOT passed on.
    TinyRenderer is the default: pybullet's EGL renderer does not draw the triangle
    rulers' programmatic meshes ("issue extracting mesh"), and adds shadow artefacts.
    """
    from desk_tamp.sim.camera import select_renderer
    from desk_tamp.sim.config import SimConfig
    from desk_tamp.sim.simulation import Simulation, connect
    from desk_tamp.sim.world import build_world

    camera = desk_camera(scene, width_px=width_px, height_px=height_px,
                         camera_height_m=camera_height_m)
    sim = Simulation(connect(), SimConfig())
    try:
        # The EGL plugin only draws bodies created after it is loaded: select it first.
        renderer = select_renderer(sim.bc, prefer_egl=prefer_egl)
        build_world(scene, sim=sim, seed=seed)
        return capture_snapshot(sim.bc, camera=camera, renderer=renderer, seed=seed,
                                source=f"rendered: scene {scene.name!r}, seed {seed}")
    finally:
        sim.close()


def add_perceive_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``perceive`` subcommand's arguments (call with its sub-parser)."""
    parser.add_argument("snapshot", nargs="?", type=Path, default=None,
                        help="snapshot directory (color.png, depth.png, camera.json)")
    parser.add_argument("--from-sim", metavar="SCENE", default=None,
                        help="render SCENE (file or built-in name) in pybullet first; "
                             "needs --save")
    parser.add_argument("--realsense", action="store_true",
                        help="capture one aligned frame from a RealSense D415 first (the "
                             "'hardware' extra); needs --camera-pose and --save")
    parser.add_argument("--camera-pose", metavar="FILE", type=Path, default=None,
                        help="with --realsense: the camera's pose in the robot base frame")
    parser.add_argument("--seed", type=seed, default=0,
                        help="seed of the rendered world and the depth noise (default: 0)")
    parser.add_argument("--save", metavar="DIR", type=Path, default=None,
                        help="with --from-sim: write the rendered snapshot into DIR")
    parser.add_argument("--camera-height", type=bounded_float(0.2, 3.0, unit="m"), default=None,
                        metavar="M",
                        help="with --from-sim: camera height above the table (default: 0.93)")
    parser.add_argument("--json", action="store_true", help="print the scene JSON on stdout")
    parser.add_argument("--out", metavar="FILE", type=Path, default=None,
                        help="write the perceived scene file to FILE")
    parser.add_argument("--overlay", metavar="FILE.png", type=Path, default=None,
                        help="draw masks, classes, keypoints and table edges to FILE.png")
    parser.add_argument("--detector", choices=DETECTORS, default="geometric",
                        help="geometric: weights-free (default); yolo-sam: YOLO11 + SAM 2 "
                             "through ultralytics (the 'yolo' extra), with user-supplied "
                             "weights")
    parser.add_argument("--yolo-weights", metavar="PATH", type=Path, default=None,
                        help="with --detector yolo-sam: the YOLO11 weights (.pt)")
    parser.add_argument("--sam-weights", metavar="PATH", type=Path, default=None,
                        help="with --detector yolo-sam: the SAM 2 weights (.pt)")


def make_detector(args: argparse.Namespace) -> Any:
    """The detector ``--detector`` names (``perception.detector.Detector``).

    Raises InputError (one line, the CLI's exit 2) for weights given to the geometric
    detector, or for yolo-sam without both weight files or without ultralytics.
    """
    if args.detector == "geometric":
        for option, value in (("--yolo-weights", args.yolo_weights),
                              ("--sam-weights", args.sam_weights)):
            if value is not None:
                raise InputError(option, "goes with --detector yolo-sam only")
        from desk_tamp.perception.detector import GeometricDetector

        return GeometricDetector()
    for option, value in (("--yolo-weights", args.yolo_weights),
                          ("--sam-weights", args.sam_weights)):
        if value is None:
            raise InputError(option, "--detector yolo-sam needs --yolo-weights PATH and "
                                     "--sam-weights PATH (user-supplied weights)")
    from desk_tamp.perception.yolo_backend import YoloSamDetector

    return YoloSamDetector(args.yolo_weights, args.sam_weights)


def cmd_perceive(args: argparse.Namespace) -> int:
    """``desk-tamp perceive``: load (or render and save) a snapshot, perceive, write the scene.

    Exit 0 when a scene was perceived, 1 when perception failed (no table, no holder),
    bad input raises InputError (the CLI's exit 2).
    """
    from desk_tamp.perception.pipeline import PerceptionError, perceive_scene
    from desk_tamp.perception.snapshot import load_snapshot, save_snapshot
    from desk_tamp.scene.io import dumps

    sources = (args.snapshot is not None) + (args.from_sim is not None) + bool(args.realsense)
    if sources != 1:
        raise InputError("snapshot", "give exactly one of SNAPSHOT_DIR, --from-sim SCENE or "
                                     "--realsense")
    if args.camera_pose is not None and not args.realsense:
        raise InputError("--camera-pose", "goes with --realsense only")
    detector = make_detector(args)  # before rendering: bad detector options fail fast
    if args.realsense:
        if args.camera_pose is None or args.save is None:
            raise InputError("--camera-pose" if args.camera_pose is None else "--save",
                             "--realsense needs --camera-pose FILE and --save DIR")
        if args.camera_height is not None:
            raise InputError("--camera-height", "goes with --from-sim only")
        from desk_tamp.cli_hardware import realsense_snapshot
        from desk_tamp.hardware.realsense import load_camera_pose

        save_snapshot(realsense_snapshot(load_camera_pose(args.camera_pose)), args.save)
        snapshot_dir = args.save
    elif args.from_sim is not None:
        if args.save is None:
            raise InputError("--save", "--from-sim needs --save DIR for the rendered snapshot")
        from desk_tamp.cli import resolve_scene

        scene = resolve_scene(args.from_sim, field="--from-sim")
        with QuietStdout():
            snap = render_snapshot(scene, seed=args.seed, camera_height_m=args.camera_height)
        save_snapshot(snap, args.save)
        snapshot_dir = args.save
    else:
        if args.save is not None or args.camera_height is not None:
            raise InputError("--save", "--save and --camera-height go with --from-sim only")
        snapshot_dir = args.snapshot
    for name, path in (("--out", args.out), ("--overlay", args.overlay)):
        if path is not None and path.is_dir():
            raise InputError(name, f"{str(path)!r} is a directory; give a file name")
    if args.overlay is not None and args.overlay.suffix.lower() != ".png":
        raise InputError("--overlay", f"{str(args.overlay)!r}; valid: FILE.png")
    snapshot = load_snapshot(snapshot_dir)
    try:
        result = perceive_scene(snapshot, detector=detector)
    except PerceptionError as err:
        print(f"desk-tamp: perception failed [detector: {detector.name}]: {err}", file=sys.stderr)
        return EXIT_FAILED
    if args.overlay is not None:
        from desk_tamp.perception.overlay import save_overlay

        save_overlay(snapshot, result, args.overlay)
    text = dumps(result.scene)
    if args.out is not None:
        tmp = args.out.with_name(args.out.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(args.out)
    if args.json:
        print(text, end="")
    else:
        _print_summary(result, snapshot_dir, args.out)
    return EXIT_OK


def _print_summary(result: Any, snapshot_dir: Path, out: Path | None) -> None:
    t = result.table
    observed = sum(e.observed for e in t.edges)
    print(f"snapshot {snapshot_dir}: {len(result.scene.objects)} objects, table at "
          f"{t.top_z_m:.4f} m with {observed}/{len(t.edges)} edges in view; "
          f"perception {1000 * result.timings.total_s:.1f} ms")
    print(f"  detector: {result.output.name}")
    rows = [(o, d.reason) for d, o in result.desk_objects]
    rows += [(o, f"standing in the cup, tilt {math.degrees(item.tilt_rad):.0f} deg; "
                 f"{item.reason}") for item, o in result.held_objects]
    for o, reason in rows:
        print(f"  {o.id:<12} {o.kind.value:<15} x {o.pose.x_m:7.4f} y {o.pose.y_m:7.4f} "
              f"yaw {o.pose.yaw_rad:7.4f}  {1000 * o.size.length_m:5.1f} x "
              f"{1000 * o.size.width_m:5.1f} x {1000 * o.size.height_m:4.1f} mm  on "
              f"{o.support}  [{reason}]")
    for d in result.output.detections:
        if d.kind is None:
            x, y = d.geometry.centre_xy_m
            print(f"  (skipped)    {d.label:<15} x {x:7.4f} y {y:7.4f}  [{d.reason}]")
    h = result.scene.holder
    print(f"  holder       x {h.x_m:7.4f} y {h.y_m:7.4f} r {h.radius_m:.4f} h {h.height_m:.4f}")
    if out is not None:
        print(f"scene written to {out}")


def perceive_record(result: Any) -> dict[str, Any]:
    """A JSON-able summary of a PerceptionResult (timings, detections, table edges)."""
    from desk_tamp.scene.io import scene_to_dict

    return {"scene": scene_to_dict(result.scene), "detector": result.output.name,
            "timings_ms": {k: 1000 * v for k, v in result.timings.as_dict().items()},
            "table_edges": [{"start": list(e.start_xy_m), "end": list(e.end_xy_m),
                             "observed": e.observed} for e in result.table.edges]}


def add_bench_perception_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``bench perception`` subcommand's arguments (call with its sub-parser)."""
    parser.add_argument("scenes", nargs="*", help="built-in scenes (default: the 36 paper "
                                                  "scenes)")
    parser.add_argument("--seeds", type=seed, nargs="+", default=[0, 1, 2],
                        help="world and depth-noise seeds per scene (default: 0 1 2)")
    parser.add_argument("--no-plan", action="store_true",
                        help="skip the symbolic-plan comparison")
    parser.add_argument("--json", action="store_true", help="print the records as JSON")


def cmd_bench_perception(args: argparse.Namespace) -> int:
    """``desk-tamp bench perception``: render each scene x seed, perceive, score, print."""
    from desk_tamp.perception.bench import run_perception_bench
    from desk_tamp.scene.builtin import BUILTIN_NAMES

    unknown = [n for n in args.scenes if n not in BUILTIN_NAMES]
    if unknown:
        raise InputError("scenes", f"{unknown[0]!r} is not a built-in scene; see "
                                   "'desk-tamp scenes'")

    def render(scene: Any, seed: int) -> Any:
        with QuietStdout():
            return render_snapshot(scene, seed=seed)

    return run_perception_bench(render=render, names=args.scenes or None, seeds=args.seeds,
                                plan=not args.no_plan, as_json=args.json)


PERCEPTION_OBSERVATION = ("perception: rendered desk camera (D415 model, noisy depth), "
                          "weights-free geometric detector")
"""How ``run --perception`` observes the desk, in its reports."""


def perception_observer(scene: Any, *, seed: int) -> Any:
    """An observer for ``desk_tamp.sim.rollout.rollout``: render the desk camera, perceive.

    Each call renders the running simulation through the D415 model (fresh depth noise
    per call, seeded from ``seed``) and runs the default detector on the colour and
    noisy depth only. The perceived objects are then *labelled* with the ids of the
    simulated objects nearest to them of the same class (labels only: the rollout's
    per-action checks name objects by their scene ids); poses, sizes, classes and
    supports stay perception's own.
    """
    import itertools

    from desk_tamp.perception.pipeline import perceive_scene
    from desk_tamp.sim.camera import select_renderer
    from desk_tamp.sim.readback import read_state

    camera = desk_camera(scene)
    calls = itertools.count()
    renderers: dict[int, Any] = {}

    def observe(world: Any) -> Any:
        bc = world.sim.bc
        renderer = renderers.setdefault(id(bc), select_renderer(bc, prefer_egl=False))
        snapshot = capture_snapshot(bc, camera=camera, renderer=renderer,
                                    seed=seed * 1000 + next(calls),
                                    source=f"rollout of {scene.name}")
        perceived = perceive_scene(snapshot, name=scene.name).scene
        return relabel_like(perceived, read_state(world).scene)

    return observe


def relabel_like(perceived: Any, reference: Any) -> Any:
    """``perceived`` with each object renamed to the nearest same-kind object of ``reference``.

    Greedy by distance between footprint centres; an object with no same-kind partner
    within 0.05 m keeps its perceived id. Supports are renamed with their objects.
    """
    import dataclasses
    import math

    pairs = sorted(
        (math.dist((p.pose.x_m, p.pose.y_m), (r.pose.x_m, r.pose.y_m)), p.id, r.id)
        for p in perceived.objects for r in reference.objects if p.kind == r.kind)
    names: dict[str, str] = {}
    taken: set[str] = set()
    for distance, pid, rid in pairs:
        if distance <= 0.05 and pid not in names and rid not in taken:
            names[pid] = rid
            taken.add(rid)
    free = {o.id for o in perceived.objects} - set(names)
    for pid in free:  # keep unmatched ids unless they collide with a taken name
        names[pid] = pid if pid not in taken else f"{pid}_unmatched"
    objects = tuple(dataclasses.replace(o, id=names[o.id],
                                        support=names.get(o.support, o.support))
                    for o in perceived.objects)
    return dataclasses.replace(perceived, objects=objects)
