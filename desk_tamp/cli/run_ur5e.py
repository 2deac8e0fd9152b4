"""``desk-tamp run --executor ur5e``: the real UR5e and its dry run.

The one place that wires the hardware together: ``desk_tamp.hardware`` (servo loop,
RTDE link, Modbus gripper, URScript) and the real desk's observer
(:class:`desk_tamp.cli.observers.CameraView`: a RealSense frame, perceived). Every import
of those packages is inside a function, so a dry run loads no driver, no simulator and
no vision library.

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
from typing import Any

from desk_tamp.cli.args import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from desk_tamp.cli.run import check_run_options, preflight_for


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
            return EXIT_BAD_INPUT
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
    from desk_tamp.cli.observers import CameraView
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
        return EXIT_BAD_INPUT
    return EXIT_OK if result.tidy else EXIT_FAILED
