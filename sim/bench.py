"""``desk-tamp bench rollout``: rollout wall time and real-time factor per scene.

Each scene is planned, refined and executed in pybullet DIRECT mode; the table gives
the verdict, the actions that succeeded, simulated time, the wall time of execution and
of the whole rollout, the real-time factor (simulated seconds per wall second while
executing; target >= 10x) and the largest joint tracking error.
"""

from __future__ import annotations

import json
import statistics
import sys
from typing import TextIO

from desk_tamp.execution.loop import DEFAULT_MAX_ATTEMPTS, RolloutResult
from desk_tamp.execution.report import rollout_record
from desk_tamp.quiet_stdout import QuietStdout
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.sim.rollout import rollout

DEFAULT_SCENES = ("C211", "C221", "C331", "C351", "demo")
"""Scenes the benchmark runs by default: between them, every primitive."""


def run_rollout_bench(
    *, names: tuple[str, ...] | None = None, seed: int = 0, as_json: bool = False,
    perception: bool = False, max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    stream: TextIO | None = None,
) -> int:
    """Roll out each scene in ``names`` (default :data:`DEFAULT_SCENES`); print figures.

    With ``perception`` the planner sees the rendered desk camera through the default
    detector (as ``desk-tamp run --perception``) instead of the simulated state.
    ``max_attempts`` is the tries per ground action (see :func:`rollout`).
    Returns 0 (a benchmark reports; it does not judge).
    """
    stream = stream or sys.stdout
    results: list[RolloutResult] = []
    if not as_json:
        if perception:
            print("observed by perception (rendered desk camera, geometric detector)",
                  file=stream)
        print(f"tries per action: {max_attempts}", file=stream)
        print(f"{'scene':<6} {'verdict':<14} {'actions':>8} {'sim s':>7} {'exec s':>7} "
              f"{'total s':>8} {'RTF':>6} {'track mrad':>10}", file=stream)
    for name in names or DEFAULT_SCENES:
        scene = builtin_scene(name)
        observe, observation = None, ""
        if perception:
            from desk_tamp.cli_perceive import PERCEPTION_OBSERVATION, perception_observer

            observe = perception_observer(scene, seed=seed)
            observation = PERCEPTION_OBSERVATION
        with QuietStdout():  # pybullet prints on every connect
            result = rollout(scene, seed=seed, observe=observe, clear_view=perception,
                             observation=observation, max_attempts=max_attempts)
        results.append(result)
        if not as_json:
            ok = sum(a.status.value == "succeeded" for a in result.actions)
            print(f"{name:<6} {result.status.value:<14} {ok:>3}/{len(result.actions):<4} "
                  f"{result.sim_time_s:7.1f} {result.execution_wall_s:7.1f} "
                  f"{result.wall_s:8.1f} {result.real_time_factor:6.1f} "
                  f"{1000 * result.max_tracking_error_rad:10.1f}", file=stream, flush=True)
    if as_json:
        print(json.dumps([rollout_record(r) for r in results], indent=2), file=stream)
        return 0
    rtf = [r.real_time_factor for r in results if r.execution_wall_s > 0]
    tidy = sum(r.tidy for r in results)
    recovered = sum(r.tidy and r.failed_actions > 0 for r in results)
    print(f"tidy {tidy}/{len(results)} ({recovered} after recovering from a failed action); "
          f"real-time factor median "
          f"{statistics.median(rtf) if rtf else 0.0:.1f}x (min {min(rtf, default=0.0):.1f}x); "
          f"rollout wall time median {statistics.median(r.wall_s for r in results):.1f} s",
          file=stream)
    return 0
