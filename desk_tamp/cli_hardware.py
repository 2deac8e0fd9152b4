"""``desk-tamp run --executor ur5e``: the real UR5e, its dry run, and their options.

The one place that wires the hardware together: ``desk_tamp.hardware`` (servo loop,
RTDE link, Modbus gripper, RealSense, URScript) and ``desk_tamp.perception`` (what the
camera sees). Every import of those packages is inside a function, so a dry run loads
no driver, no simulator and no vision library.

- ``--dry-run --urscript FILE`` plans and refines the whole desk from the home pose
  (open loop: nothing observes it), pre-flight-checks every action's trajectory and
  writes the URScript program; it connects to nothing.
- Without ``--dry-run`` it drives the robot at ``--robot-host`` and the gripper on
  ``--gripper-port``, observing the desk through ``--camera realsense`` (pose from
  ``--camera-pose``) before every action, with the closed loop of ``desk-tamp run``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from desk_tamp.errors import InputError
from desk_tamp.safety.workspace import FIRST_RUN_MAX_SPEED_FRACTION

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_REFUSED = 2
EXECUTORS = ("sim", "ur5e")
CAMERAS = ("realsense",)
HARDWARE_OPTIONS = (("--robot-host", "robot_host"), ("--gripper-port", "gripper_port"),
                    ("--camera", "camera"), ("--camera-pose", "camera_pose"),
                    ("--dry-run", "dry_run"), ("--urscript", "urscript"))
SIM_OPTIONS = (("--gui", "gui"), ("--video", "video"), ("--perception", "perception"))


def add_hardware_run_arguments(run: argparse.ArgumentParser) -> None:
    """The ``run`` subcommand's executor, safety and hardware options."""
    run.add_argument("--executor", choices=EXECUTORS, default="sim",
                     help="sim: pybullet (default); ur5e: the real arm over RTDE")
    run.add_argument("--speed", type=float, default=None, metavar="FRACTION",
                     help="joint speed scaling, 0 < f <= 1 (default: 1 in sim, "
                          f"{FIRST_RUN_MAX_SPEED_FRACTION} on the ur5e)")
    run.add_argument("--workspace", type=Path, default=None, metavar="FILE",
                     help="workspace box for the TCP and fingertips (JSON; default: the "
                          "table outline + 5 cm)")
    run.add_argument("--robot-host", default=None, metavar="HOST",
                     help="with --executor ur5e: the controller's address")
    run.add_argument("--gripper-port", default=None, metavar="DEV",
                     help="with --executor ur5e: the Rochu controller's serial port")
    run.add_argument("--camera", choices=CAMERAS, default=None,
                     help="with --executor ur5e: observe the desk with a RealSense D415")
    run.add_argument("--camera-pose", type=Path, default=None, metavar="FILE",
                     help="with --camera: the camera's pose in the robot base frame (JSON)")
    run.add_argument("--dry-run", action="store_true",
                     help="with --executor ur5e: plan, refine and pre-flight-check "
                          "everything, write --urscript, move nothing")
    run.add_argument("--urscript", type=Path, default=None, metavar="FILE",
                     help="with --dry-run: the URScript program to write")


def check_run_options(args: argparse.Namespace) -> None:
    """Refuse option combinations that do not go together (InputError, exit 2)."""
    speed = args.speed
    if speed is not None and not (0.0 < speed <= 1.0):
        raise InputError("--speed", f"{speed}; valid: 0 < f <= 1")
    if args.executor == "sim":
        for option, name in HARDWARE_OPTIONS:
            if getattr(args, name):
                raise InputError(option, "goes with --executor ur5e only")
        return
    for option, name in SIM_OPTIONS:
        if getattr(args, name):
            raise InputError(option, "goes with --executor sim only")
    if args.feedback != "state" and not args.dry_run:
        raise InputError("--feedback", "the robot runs with state feedback from the camera")
    if args.dry_run:
        if args.urscript is None:
            raise InputError("--urscript", "--dry-run needs --urscript FILE for the program")
        if args.urscript.is_dir():
            raise InputError("--urscript", f"{str(args.urscript)!r} is a directory")
        for option, name in HARDWARE_OPTIONS[:4]:
            if getattr(args, name):
                raise InputError(option, "a dry run connects to nothing; drop it")
        return
    if args.urscript is not None:
        raise InputError("--urscript", "goes with --dry-run only")
    for option, name, valid in (("--robot-host", "robot_host", "the controller's address"),
                                ("--gripper-port", "gripper_port", "a serial device"),
                                ("--camera", "camera", "realsense"),
                                ("--camera-pose", "camera_pose", "a camera pose file")):
        if not getattr(args, name):
            raise InputError(option, f"--executor ur5e needs {option} ({valid}) unless "
                                     "--dry-run: the checks and the verdict read the desk "
                                     "from the camera")


def preflight_for(args: argparse.Namespace, scene: Any, *, behind_base: bool) -> Any:
    """The run's pre-flight check: its speed, the workspace file or the scene's box."""
    from desk_tamp.robot import JointLimits
    from desk_tamp.safety.preflight import Preflight, PreflightRefusedError
    from desk_tamp.safety.workspace import Workspace

    hardware = args.executor == "ur5e"
    cleared = FIRST_RUN_MAX_SPEED_FRACTION if hardware else 1.0
    speed = args.speed if args.speed is not None else cleared
    workspace = (Workspace.load(args.workspace, default_max_speed_fraction=cleared)
                 if args.workspace is not None
                 else Workspace.around(scene, behind_base=behind_base,
                                       max_speed_fraction=cleared))
    preflight = Preflight(JointLimits.ur5e_default(), speed, workspace)
    refused = preflight.speed_check()
    if refused is not None:
        raise PreflightRefusedError(refused)
    return preflight


def cmd_run_ur5e(args: argparse.Namespace, scene: Any) -> int:
    """``desk-tamp run --executor ur5e``: the dry run or the real robot."""
    check_run_options(args)
    if args.dry_run:
        return _dry_run(args, scene)
    return _robot_run(args, scene)


def _dry_run(args: argparse.Namespace, scene: Any) -> int:
    from desk_tamp.hardware.servo import ServoParams
    from desk_tamp.hardware.urscript import ScriptMotion, write_urscript
    from desk_tamp.refine.plan import HOME_Q_RAD
    from desk_tamp.refine.tamp import plan_and_refine

    preflight = preflight_for(args, scene, behind_base=False)
    tamp = plan_and_refine(scene, seed=args.seed, speed_fraction=preflight.speed_fraction,
                           workspace=preflight.workspace, limits=preflight.limits)
    if tamp.status.value != "solved":
        print(f"desk-tamp: no plan to run: {tamp.reason}", file=sys.stderr)
        return EXIT_FAILED
    q = HOME_Q_RAD
    motions, checked_s = [], []
    for k, action in enumerate(tamp.actions, start=1):
        report = preflight.check(action.trajectory, q_actual_rad=q)
        if not report.passed:
            print(f"desk-tamp: action {k} ({action.step}): {report.message()}; nothing "
                  "written", file=sys.stderr)
            return EXIT_REFUSED
        checked_s.append(report.time_s)
        motions.append(ScriptMotion(f"action {k}: {action.step}", action.trajectory))
        if action.trajectory.segments:
            q = action.trajectory.segments[-1].q_rad[-1]
    params = ServoParams()
    header = (f"desk-tamp dry run of scene {scene.name!r} (seed {args.seed}): "
              f"{len(motions)} actions at speed {preflight.speed_fraction:g}, servoj at "
              f"{1 / preflight.period_s:.0f} Hz", "Load on URSim or the teach pendant and "
              "run with no gripper attached; gripper commands appear as messages.")
    text = write_urscript(motions, q_start_rad=HOME_Q_RAD,
                          speed_fraction=preflight.speed_fraction,
                          lookahead_s=params.lookahead_s, gain=params.gain,
                          settle_s=params.settle_s, header=header, limits=preflight.limits)
    tmp = args.urscript.with_name(args.urscript.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(args.urscript)
    motion_s = sum(a.trajectory.duration_s for a in tamp.actions)
    print(f"scene {scene.name}: {len(motions)} actions, {motion_s:.1f} s of motion at speed "
          f"{preflight.speed_fraction:g}; pre-flight passed every trajectory "
          f"({1000 * max(checked_s, default=0.0):.0f} ms the slowest)")
    for k, action in enumerate(tamp.actions, start=1):
        print(f"{k:3d}. {action.step.action:<22} {action.trajectory.duration_s:6.2f} s")
    print(f"URScript written to {args.urscript}")
    return EXIT_OK


def _robot_run(args: argparse.Namespace, scene: Any) -> int:
    from desk_tamp.execution.loop import LoopSetup, RolloutStatus, run_loop
    from desk_tamp.execution.report import ProgressDisplay, print_rollout, rollout_record
    from desk_tamp.hardware.gripper import ModbusGripper, SerialSettings
    from desk_tamp.hardware.realsense import load_camera_pose
    from desk_tamp.hardware.rtde_link import RtdeRobotLink
    from desk_tamp.hardware.servo import ServoExecutor

    preflight = preflight_for(args, scene, behind_base=True)
    T_base_camera = load_camera_pose(args.camera_pose)
    camera = CameraView(T_base_camera=T_base_camera, seed=args.seed)
    link = RtdeRobotLink(args.robot_host)
    try:
        gripper = ModbusGripper(SerialSettings(args.gripper_port))
        try:
            setup = LoopSetup(preflight=preflight, seed=args.seed, max_attempts=args.attempts)
            result = run_loop(scene, executor=ServoExecutor(link, gripper), observer=camera,
                              reader=camera, setup=setup, on_event=ProgressDisplay(sys.stderr))
        finally:
            gripper.close()
    finally:
        link.close()
    if args.json:
        import json

        print(json.dumps(rollout_record(result), indent=2))
    else:
        print_rollout(result, clock="executed")
    if result.status is RolloutStatus.REFUSED:
        return EXIT_REFUSED
    return EXIT_OK if result.tidy else EXIT_FAILED


class CameraView:
    """Observer and StateReader of the real desk: one D415 frame, perceived, per look.

    Each look captures an aligned frame, saves nothing, perceives it with the default
    detector and labels the perceived objects with the reference scene's ids (nearest of
    the same class within 5 cm; labels only). Needs the arm out of the camera's view.
    """

    name = "perception: RealSense D415 frame, weights-free geometric detector"
    needs_clear_view = True

    def __init__(self, *, T_base_camera: Any, seed: int) -> None:
        self.T_base_camera = T_base_camera
        self.seed = seed

    def observe(self, *, reference: Any) -> Any:
        """The desk as the camera sees it now, labelled like ``reference``."""
        from desk_tamp.cli_perceive import relabel_like
        from desk_tamp.perception.pipeline import perceive_scene

        perceived = perceive_scene(self.snapshot(), name=reference.name).scene
        return relabel_like(perceived, reference)

    def read(self, *, reference: Any) -> Any:
        """:meth:`observe` as a DeskState (nothing is known to be off the table)."""
        from desk_tamp.execution.observer import DeskState

        return DeskState(self.observe(reference=reference))

    def snapshot(self) -> Any:
        """One D415 frame as a ``perception.snapshot.Snapshot``."""
        return realsense_snapshot(self.T_base_camera)


def realsense_snapshot(T_base_camera: Any) -> Any:
    """Capture one aligned D415 frame into a Snapshot with the given camera pose."""
    from desk_tamp.hardware.realsense import capture_d415
    from desk_tamp.perception.camera import CameraModel
    from desk_tamp.perception.snapshot import Snapshot

    frame = capture_d415()
    camera = CameraModel(intrinsics=frame.intrinsics, T_base_camera=T_base_camera,
                         model=f"RealSense {frame.device}")
    return Snapshot(rgb=frame.rgb, depth_m=frame.depth_m, camera=camera,
                    source=f"captured: {frame.device}, aligned to colour")
