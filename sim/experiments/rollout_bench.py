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
from collections.abc import Callable
from typing import Any, TextIO

from desk_tamp.execution.loop import DEFAULT_MAX_ATTEMPTS, RolloutResult
from desk_tamp.execution.report import rollout_record
from desk_tamp.quiet_stdout import QuietStdout
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.model import Scene
from desk_tamp.sim.experiments.trial import Overrides
from desk_tamp.sim.rollout import rollout

DEFAULT_SCENES = ("C211", "C221", "C331", "C351", "demo")
"""Scenes the benchmark runs by default: between them, every primitive."""


def run_rollout_bench(
    *, names: tuple[str, ...] | None = None, seed: int = 0, as_json: bool = False,
    observer_for: Callable[[Scene], Callable[[Any], Scene]] | None = None,
    observation: str = "", max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    stream: TextIO | None = None, pads: bool = False,
) -> int:
    """Roll out each scene in ``names`` (default :data:`DEFAULT_SCENES`); print figures.

    With ``observer_for`` (a scene -> the ``observe`` callable of :func:`rollout`, e.g.
    the rendered desk camera through the default detector, as ``desk-tamp run
    --perception``) the planner sees what it returns instead of the simulated state;
    ``observation`` names it in the records, and each rollout clears the camera's view.
    ``max_attempts`` is the tries per ground action (see :func:`rollout`); ``pads``
    simulates the gripper with fingertip pads (``PADDED_GRIPPER``).
    Returns 0 (a benchmark reports; it does not judge).
    """
    stream = stream or sys.stdout
    results: list[RolloutResult] = []
    if not as_json:
        if observer_for is not None:
            print(f"observed by {observation}", file=stream)
        print(f"tries per action: {max_attempts}", file=stream)
        print(f"{'scene':<6} {'verdict':<14} {'actions':>8} {'sim s':>7} {'exec s':>7} "
              f"{'total s':>8} {'RTF':>6} {'track mrad':>10}", file=stream)
    for name in names or DEFAULT_SCENES:
        scene = builtin_scene(name)
        observe = observer_for(scene) if observer_for is not None else None
        with QuietStdout():  # pybullet prints on every connect
            overrides = Overrides(pads=pads)
            result = rollout(scene, seed=seed, observe=observe,
                             clear_view=observer_for is not None,
                             observation=observation if observer_for is not None else "",
                             max_attempts=max_attempts,
                             params=overrides.primitive_params(), gripper=overrides.gripper())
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
