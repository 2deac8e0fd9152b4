"""``desk-tamp perceive``: an RGB-D snapshot (a folder, a rendered scene, or a RealSense
capture) → a perceived scene.

The snapshot is rendered by :mod:`desk_tamp.sim.desk_snapshot` or captured by
:mod:`desk_tamp.cli.observers`; perception sees ONLY the snapshot. Every import of
``desk_tamp.sim`` and ``desk_tamp.perception`` is inside a function.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from desk_tamp.cli.args import EXIT_FAILED, EXIT_OK, bounded_float, resolve_scene, seed
from desk_tamp.d415 import D415_DESK_MOUNT_HEIGHT_M
from desk_tamp.errors import InputError
from desk_tamp.quiet_stdout import QuietStdout

DETECTORS = ("geometric", "yolo-sam")
"""The ``--detector`` choices (``perception.detector``, ``perception.yolo_backend``)."""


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
                        help="with --from-sim: camera height above the table "
                             f"(default: {D415_DESK_MOUNT_HEIGHT_M})")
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
    from desk_tamp.errors import PerceptionError
    from desk_tamp.perception.pipeline import perceive_scene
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
        from desk_tamp.cli.observers import realsense_snapshot
        from desk_tamp.hardware.realsense import load_camera_pose

        save_snapshot(realsense_snapshot(load_camera_pose(args.camera_pose)), args.save)
        snapshot_dir = args.save
    elif args.from_sim is not None:
        if args.save is None:
            raise InputError("--save", "--from-sim needs --save DIR for the rendered snapshot")
        scene = resolve_scene(args.from_sim, field="--from-sim")
        with QuietStdout():
            from desk_tamp.sim.desk_snapshot import render_snapshot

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
    unknown = [d for d in result.output.detections if d.kind is None]
    for d in unknown:
        g = d.geometry
        x, y = g.centre_xy_m
        print(f"  (unknown)    {'not a scene object':<15} x {x:7.4f} y {y:7.4f} "
              f"yaw {g.yaw_rad:7.4f}  {1000 * g.length_m:5.1f} x {1000 * g.width_m:5.1f} x "
              f"{1000 * d.top_m:4.1f} mm footprint  [{d.reason}]")
    if unknown:
        print(f"  {len(unknown)} region(s) could not be explained: they are left out of the "
              "scene, so a plan from it does not see them")
    h = result.scene.holder
    print(f"  holder       x {h.x_m:7.4f} y {h.y_m:7.4f} r {h.radius_m:.4f} h {h.height_m:.4f}")
    if out is not None:
        print(f"scene written to {out}")
