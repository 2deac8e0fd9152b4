"""``desk-tamp bench hardware-loop``: the servo loop's timing and the pre-flight's cost.

Refines a whole built-in plan (default C511) from the home pose, then

- streams it through the hardware servo loop (``desk_tamp.hardware.servo``) to the
  pybullet ``RobotLink`` (``desk_tamp.sim.robot_link``, with the sheets' precision hook as
  in a rollout) pacing itself to the wall clock, as ur-rtde's ``waitPeriod`` does, and
  reports the period error |period − 2 ms| (p50, p99, max), how many periods overran by
  more than 1 ms, and the wall and CPU time of the physics steps (a step longer than a
  period makes that period late whatever the loop does);
- streams it again to a playback link (the arm is where the last target put it; no
  physics), paced the same way: the loop's own jitter on this machine;
- times the pre-flight check of the whole plan and of each action's trajectory.

Timings depend on the machine and what else runs on it; say where they were taken. The
simulator and the hardware package are imported inside the function (the core imports
neither).
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from typing import Any, TextIO

import numpy as np

from desk_tamp.quiet_stdout import QuietStdout

HARDWARE_LOOP_SCENE = "C511"
"""The built-in scene whose whole plan the benchmark streams by default."""
LATE_S = 0.001
"""A period this much longer than nominal counts as an overrun (s)."""
PREFLIGHT_REPEATS = 3
"""The pre-flight timings are the median of this many runs."""


def run_hardware_loop_bench(*, name: str = HARDWARE_LOOP_SCENE, seed: int = 0,
                            as_json: bool = False, stream: TextIO | None = None) -> int:
    """Run the benchmark on built-in scene ``name``; print figures; returns 0."""
    from desk_tamp.refine.plan import HOME_Q_RAD
    from desk_tamp.refine.tamp import plan_and_refine
    from desk_tamp.robot import JointLimits
    from desk_tamp.safety.preflight import Preflight
    from desk_tamp.safety.workspace import Workspace
    from desk_tamp.scene.builtin import builtin_scene

    stream = stream or sys.stdout
    scene = builtin_scene(name)
    tamp = plan_and_refine(scene, seed=seed)
    trajectory = tamp.trajectory()
    preflight = Preflight(JointLimits.ur5e_default(), 1.0, Workspace.around(scene))
    whole = _timed(preflight, trajectory, HOME_Q_RAD)
    per_action = []
    for action in tamp.actions:
        start = action.trajectory.segments[0].q_rad[0] if action.trajectory.segments else None
        report = _timed(preflight, action.trajectory, HOME_Q_RAD if start is None else start)
        per_action.append({"action": str(action.step), "targets": report["targets"],
                           "time_s": report["time_s"], "passed": report["passed"]})
    loop = _servo_loop(scene, trajectory, seed=seed)
    alone = _loop_alone(trajectory, q_start_rad=HOME_Q_RAD)
    record = {"scene": name, "seed": seed, "refinement": tamp.status.value,
              "actions": len(tamp.actions), "motion_s": trajectory.duration_s,
              "servo_loop": loop, "servo_loop_alone": alone, "preflight_whole_plan": whole,
              "preflight_per_action": per_action}
    if as_json:
        print(json.dumps(record, indent=2), file=stream)
    else:
        _print(record, stream)
    return 0


def _timed(preflight: Any, trajectory: Any, q_start: Any) -> dict[str, Any]:
    reports = [preflight.check(trajectory, q_actual_rad=q_start)
               for _ in range(PREFLIGHT_REPEATS)]
    return {"targets": reports[0].samples, "passed": reports[0].passed,
            "message": reports[0].message(),
            "time_s": statistics.median(r.time_s for r in reports)}


def _servo_loop(scene: Any, trajectory: Any, *, seed: int) -> dict[str, Any]:
    """Stream ``trajectory`` in real time to the pybullet RobotLink; the period figures."""
    from desk_tamp.hardware.servo import ServoExecutor
    from desk_tamp.refine.plan import HOME_Q_RAD
    from desk_tamp.scene.model import Kind

    with QuietStdout():
        from desk_tamp.sim.config import SimConfig
        from desk_tamp.sim.precision import install_precision_hook
        from desk_tamp.sim.robot import SimRobot
        from desk_tamp.sim.robot_link import PybulletRobotLink, SimGripperLink
        from desk_tamp.sim.simulation import Simulation, connect
        from desk_tamp.sim.world import build_world

        sim = Simulation(connect(), SimConfig())
    try:
        world = build_world(scene, sim=sim, seed=seed)
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
        install_precision_hook(sim, robot_body=robot.body_id, paper_bodies=[  # as a rollout
            o.body_id for o in world.objects.values() if o.kind is Kind.PAPER])
        link = PybulletRobotLink(sim, robot, realtime=True)
        started = time.perf_counter()
        run = ServoExecutor(link, SimGripperLink(robot)).run(trajectory)
        wall_s = time.perf_counter() - started
    finally:
        sim.close()
    step_wall, step_cpu = np.array(link.step_wall_s), np.array(link.step_cpu_s)
    return {**_period_figures(run, link.period_s, wall_s),
            "max_tracking_error_rad": run.report.max_tracking_error_rad,
            "physics_steps": len(step_wall),
            "step_wall_p50_s": float(np.percentile(step_wall, 50)),
            "step_wall_p99_s": float(np.percentile(step_wall, 99)),
            "step_cpu_p50_s": float(np.percentile(step_cpu, 50)),
            "step_cpu_p99_s": float(np.percentile(step_cpu, 99)),
            "steps_over_period_wall": int(np.sum(step_wall > link.period_s)),
            "steps_over_period_cpu": int(np.sum(step_cpu > link.period_s))}


def _loop_alone(trajectory: Any, *, q_start_rad: Any) -> dict[str, Any]:
    """Stream ``trajectory`` in real time to a :class:`_PlaybackLink`; the period figures."""
    from desk_tamp.hardware.servo import ServoExecutor

    link = _PlaybackLink(q_start_rad)
    started = time.perf_counter()
    run = ServoExecutor(link, _NullGripper()).run(trajectory)
    return _period_figures(run, link.period_s, time.perf_counter() - started)


def _period_figures(run: Any, period_s: float, wall_s: float) -> dict[str, Any]:
    error_s = np.abs(run.period_wall_s - period_s)
    return {"status": run.report.status.value, "periods": int(run.report.steps),
            "wall_s": wall_s, "period_error_p50_s": float(np.percentile(error_s, 50)),
            "period_error_p99_s": float(np.percentile(error_s, 99)),
            "period_error_max_s": float(error_s.max()),
            "late_periods": int(np.sum(run.period_wall_s > period_s + LATE_S))}


class _PlaybackLink:
    """A ``RobotLink`` whose arm is exactly at the last target sent, paced to the wall clock
    like ``PybulletRobotLink(realtime=True)``: the servo loop with no physics behind it."""

    def __init__(self, q_rad: Any) -> None:
        from desk_tamp.robot.ur5e import CONTROLLER_PERIOD_S

        self._q = np.array(q_rad, dtype=np.float64)
        self._period_s = CONTROLLER_PERIOD_S

    @property
    def period_s(self) -> float:
        """The controller period (s)."""
        return self._period_s

    def start_period(self) -> object:
        """The period's wall-clock start (s, ``time.perf_counter``)."""
        return time.perf_counter()

    def wait_period(self, token: object) -> None:
        """Wait until the period's wall-clock end."""
        from desk_tamp.sim.robot_link import pace_until

        pace_until(float(token) + self._period_s)  # type: ignore[arg-type]

    def read(self) -> Any:
        """The arm at the last target."""
        from desk_tamp.execution.robot_link import LinkState

        return LinkState(self._q)

    def servo_j(self, q_rad: Any, *, time_s: float, lookahead_s: float, gain: float) -> bool:
        """Take ``q_rad`` (rad) as where the arm is."""
        self._q = np.array(q_rad, dtype=np.float64)
        return True

    def servo_stop(self) -> None:
        """Nothing to stop."""

    def stop_script(self) -> None:
        """Nothing to stop."""


class _NullGripper:
    """A ``GripperLink`` that accepts every command."""

    def send(self, command: str) -> None:
        """Accept ``command``."""

    def fault(self) -> str:
        """Never."""
        return ""


def _print(record: dict[str, Any], stream: TextIO) -> None:
    loop, whole = record["servo_loop"], record["preflight_whole_plan"]
    print(f"scene {record['scene']} (seed {record['seed']}): {record['actions']} actions, "
          f"{record['motion_s']:.1f} s of motion, refinement {record['refinement']}",
          file=stream)
    print(f"servo loop, pybullet RobotLink in real time: {loop['periods']} periods of 2 ms in "
          f"{loop['wall_s']:.1f} s wall ({loop['status']}); period error p50 "
          f"{1000 * loop['period_error_p50_s']:.3f} ms, p99 "
          f"{1000 * loop['period_error_p99_s']:.3f} ms, max "
          f"{1000 * loop['period_error_max_s']:.2f} ms; {loop['late_periods']} periods "
          f"over {1000 * LATE_S:.0f} ms late; tracking max "
          f"{1000 * loop['max_tracking_error_rad']:.1f} mrad", file=stream)
    print(f"  physics: {loop['physics_steps']} steps of 1/240 s, wall p50 "
          f"{1000 * loop['step_wall_p50_s']:.2f} ms, p99 {1000 * loop['step_wall_p99_s']:.2f} ms "
          f"({loop['steps_over_period_wall']} over 2 ms), CPU p50 "
          f"{1000 * loop['step_cpu_p50_s']:.2f} ms, p99 {1000 * loop['step_cpu_p99_s']:.2f} ms "
          f"({loop['steps_over_period_cpu']} over 2 ms)", file=stream)
    alone = record["servo_loop_alone"]
    print(f"servo loop alone (playback link, no physics): {alone['periods']} periods in "
          f"{alone['wall_s']:.1f} s wall; period error p50 "
          f"{1000 * alone['period_error_p50_s']:.3f} ms, p99 "
          f"{1000 * alone['period_error_p99_s']:.3f} ms, max "
          f"{1000 * alone['period_error_max_s']:.2f} ms; {alone['late_periods']} periods over "
          f"{1000 * LATE_S:.0f} ms late", file=stream)
    print(f"pre-flight, whole plan: {whole['targets']} targets in "
          f"{1000 * whole['time_s']:.1f} ms ({'passed' if whole['passed'] else 'refused'})",
          file=stream)
    for k, a in enumerate(record["preflight_per_action"], start=1):
        print(f"  {k:2d}. {a['action']:<48} {a['targets']:6d} targets "
              f"{1000 * a['time_s']:7.1f} ms", file=stream)
