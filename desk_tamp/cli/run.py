"""``desk-tamp run``: plan, refine and execute a desk in pybullet (or, through
:mod:`desk_tamp.cli.run_ur5e`, on the UR5e); print each action and the verdict.

Its options, the check of which options go together, and the pre-flight check every
executor runs. The simulator is imported when a run starts.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from desk_tamp.cli.args import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    positive_int,
    resolve_scene,
    seed,
)
from desk_tamp.errors import InputError
from desk_tamp.quiet_stdout import QuietStdout
from desk_tamp.safety.workspace import FIRST_RUN_MAX_SPEED_FRACTION

EXECUTORS = ("sim", "ur5e")
CAMERAS = ("realsense",)
HARDWARE_OPTIONS = (("--robot-host", "robot_host"), ("--gripper-port", "gripper_port"),
                    ("--camera", "camera"), ("--camera-pose", "camera_pose"),
                    ("--dry-run", "dry_run"), ("--urscript", "urscript"))
SIM_OPTIONS = (("--gui", "gui"), ("--video", "video"), ("--perception", "perception"))


def add_run_arguments(run: argparse.ArgumentParser) -> None:
    """The ``run`` subcommand's arguments: the rollout's, the executor's, the hardware's."""
    run.add_argument("scene", nargs="?", default=None,
                     help="scene file or built-in name (default: the demo desk)")
    run.add_argument("--seed", type=seed, default=0,
                     help="seed of the motion planner and the world's random parts")
    run.add_argument("--json", action="store_true", help="machine-readable record on stdout")
    run.add_argument("--gui", action="store_true", help="show the pybullet GUI (needs a display)")
    run.add_argument("--video", metavar="FILE", type=Path,
                     help="record the rollout to FILE.mp4 or FILE.gif")
    run.add_argument("--report", metavar="DIR", type=Path,
                     help="write a Markdown report with images (plan, before/after each "
                          "action, timeline) into DIR")
    run.add_argument("--perception", action="store_true",
                     help="plan from the desk camera's RGB-D image (rendered, with D415 noise) "
                          "instead of the simulated state")
    run.add_argument("--feedback", choices=("state", "open-loop"), default="state",
                     help="state: observe the desk and plan each action from it (default); "
                          "open-loop: refine the whole plan once and execute it blind")
    run.add_argument("--attempts", type=positive_int, default=3, metavar="N",
                     help="tries per ground action with state feedback: a failed action is "
                          "recovered from by observing again and replanning (default: 3; "
                          "1 stops at the first failure)")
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


def cmd_run(args: argparse.Namespace) -> int:
    """``desk-tamp run``: plan, refine, execute (pybullet or the UR5e), print each action
    and the verdict."""
    scene = resolve_scene(args.scene)
    check_run_options(args)
    if args.executor == "ur5e":
        from desk_tamp.cli.run_ur5e import cmd_run_ur5e

        return cmd_run_ur5e(args, scene)
    if args.video is not None and args.video.suffix.lower() not in (".mp4", ".gif"):
        raise InputError("--video", f"{str(args.video)!r} has no video extension; valid: "
                                    "FILE.mp4 or FILE.gif")
    preflight = preflight_for(args, scene, behind_base=args.perception)
    with QuietStdout():
        from desk_tamp.execution.loop import Feedback, RolloutStatus
        from desk_tamp.execution.report import ProgressDisplay, print_rollout, rollout_record
        from desk_tamp.sim.rollout import rollout

    observe = None
    if args.perception:
        from desk_tamp.cli.observers import PERCEPTION_OBSERVATION, perception_observer

        observe = perception_observer(scene, seed=args.seed)
    with QuietStdout():
        result = rollout(scene, seed=args.seed, gui=args.gui, video_path=args.video,
                         feedback=Feedback(args.feedback), observe=observe,
                         clear_view=args.perception,
                         observation=PERCEPTION_OBSERVATION if args.perception else "",
                         max_attempts=args.attempts, speed_fraction=preflight.speed_fraction,
                         workspace=preflight.workspace, report_dir=args.report,
                         on_event=ProgressDisplay(sys.stderr))
    if args.json:
        print(json.dumps(rollout_record(result), indent=2))
    else:
        print_rollout(result)
    if result.status is RolloutStatus.REFUSED:
        return EXIT_BAD_INPUT
    return EXIT_OK if result.tidy else EXIT_FAILED
