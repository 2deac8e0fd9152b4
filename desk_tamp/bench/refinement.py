"""``desk-tamp bench refinement``: scene → timed trajectories, and the arm's motion time.

For each of the paper's 36 built-in scenes: wall time of the whole TAMP loop
(planning, refinement, replanning), OMPL query times, TOPP-RA time per segment, and
the robot's motion time against the original's timing policy on the same paths (MoveIt
velocity and acceleration scaling 0.5, then a 1 s pause after each move). Figures, not
a pass/fail test.
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import dataclass

import numpy as np

from desk_tamp.motion.timing import time_parameterize
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.robot import JointLimits

ORIGINAL_SCALING = 0.5
"""The original's MoveIt velocity and acceleration scaling."""
ORIGINAL_PAUSE_S = 1.0
"""The original's pause after each move (s)."""


@dataclass(frozen=True)
class RefinementRecord:
    """One scene: status, TAMP wall time (s), OMPL and TOPP-RA call times (s), motion times."""

    scene: str
    status: str
    wall_s: float
    ompl_s: tuple[float, ...]
    toppra_s: tuple[float, ...]
    motion_s: float
    original_policy_s: float


def original_policy_time_s(trajectory: Trajectory, limits: JointLimits) -> float:
    """Motion time of the same joint paths under the original's policy (s).

    Each segment's path is re-timed with velocity and acceleration limits scaled by 0.5
    and followed by a 1 s pause; gripper dwells are kept as they are.
    """
    scaled = JointLimits.ur5e_default(velocity_max=limits.velocity_max * ORIGINAL_SCALING,
                                      acceleration_max=limits.acceleration_max * ORIGINAL_SCALING)
    total = trajectory.duration_s - sum(s.end_s - s.start_s for s in trajectory.segments)
    for segment in trajectory.segments:
        path = np.asarray(segment.q_rad)[:: max(1, len(segment.q_rad) // 200)]
        path = np.vstack([path, segment.q_rad[-1]])
        timed = time_parameterize(path, limits=scaled)
        total += (timed.segment.duration_s if timed.segment else 0.0) + ORIGINAL_PAUSE_S
    return total


def run_refinement_bench(*, names: list[str] | None = None, seed: int = 0) -> int:
    """Refine the paper's scenes, print a row each and a summary; returns the exit code."""
    from desk_tamp.refine.tamp import plan_and_refine
    from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene

    limits = JointLimits.ur5e_default()
    records = []
    print(f"{'scene':<7}{'status':<19}{'wall s':>8}{'motion s':>10}{'original s':>12}"
          f"{'ratio':>7}")
    for name in names or [n for n in BUILTIN_NAMES if n.startswith("C")]:
        start = time.perf_counter()
        result = plan_and_refine(builtin_scene(name), seed=seed)
        wall = time.perf_counter() - start
        trajectory = result.trajectory()
        record = RefinementRecord(
            scene=name, status=result.status.value, wall_s=wall,
            ompl_s=tuple(t for a in result.actions for t in a.timing.ompl_s),
            toppra_s=tuple(t for a in result.actions for t in a.timing.toppra_s),
            motion_s=trajectory.duration_s,
            original_policy_s=original_policy_time_s(trajectory, limits),
        )
        records.append(record)
        ratio = record.motion_s / record.original_policy_s if record.original_policy_s else 0
        print(f"{name:<7}{record.status:<19}{wall:>8.2f}{record.motion_s:>10.1f}"
              f"{record.original_policy_s:>12.1f}{ratio:>7.2f}", flush=True)
    _summary(records)
    return 0


def _p90(values: list[float]) -> float:
    return float(np.percentile(values, 90)) if values else float("nan")


def _summary(records: list[RefinementRecord]) -> None:
    solved = [r for r in records if r.status == "solved"]
    walls = [r.wall_s for r in solved]
    ompl = [t for r in records for t in r.ompl_s]
    toppra = [t for r in records for t in r.toppra_s]
    out = sys.stdout
    print(f"\nsolved {len(solved)}/{len(records)} scenes", file=out)
    if walls:
        print(f"scene -> timed trajectories (solved): median {statistics.median(walls):.2f} s, "
              f"p90 {_p90(walls):.2f} s", file=out)
        c51 = [r.wall_s for r in solved if r.scene.startswith("C51")]
        if c51:
            print(f"  C51 scenes: {', '.join(f'{w:.2f}' for w in c51)} s", file=out)
    if ompl:
        print(f"OMPL query: median {1000 * statistics.median(ompl):.1f} ms, p90 "
              f"{1000 * _p90(ompl):.1f} ms over {len(ompl)} queries", file=out)
    if toppra:
        print(f"TOPP-RA per segment: median {1000 * statistics.median(toppra):.1f} ms, p90 "
              f"{1000 * _p90(toppra):.1f} ms over {len(toppra)} segments", file=out)
    if solved:
        ratios = [r.motion_s / r.original_policy_s for r in solved]
        print(f"motion time / original policy on the same paths: median "
              f"{statistics.median(ratios):.2f}, max {max(ratios):.2f}", file=out)
