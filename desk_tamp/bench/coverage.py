"""``desk-tamp bench coverage``: does every valid random desk get a plan, symbolic and refined?

Desks come from ``random_desk(n, seed=..., variety=True)`` (rotated and
non-rectangular tables, stacks up to three high, items at the holder and the table
edges, items already in the holder), the sizes drawn uniformly from a range, all from
one seed. Each desk counts as valid when the generator builds it (it then passes every
check a scene file does), solved when its symbolic plan replays to the goal, and
refined when ``plan_and_refine`` turns it into timed trajectories end to end. Every
failure is listed with the rule or primitive that failed, in one line, and with the
arguments that rebuild its desk.
"""

from __future__ import annotations

import json
import re
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass

import numpy as np

from desk_tamp.errors import SceneError


@dataclass(frozen=True)
class DeskOutcome:
    """One coverage desk: its size and seed, and how far it got (``stage``: invalid,
    unsolved, unrefined or refined; ``symbolic`` when refinement was not asked for)."""

    index: int
    objects: int
    seed: int
    stage: str
    failure: str
    plan_length: int
    plan_time_s: float
    refine_time_s: float


def desk_specs(*, desks: int, objects: tuple[int, int], seed: int) -> list[tuple[int, int]]:
    """(objects, desk seed) of each desk, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    low, high = objects
    return [(int(rng.integers(low, high + 1)), int(rng.integers(0, 2**31 - 1)))
            for _ in range(desks)]


def failure_key(line: str) -> str:
    """The rule or primitive of a failure line, without objects and numbers (for counts)."""
    head = line.split(" (", 1)[0]
    head = re.sub(r"\b[a-z_]+\d+\b", "X", head)
    return re.sub(r"-?\d+(\.\d+)?", "N", head)[:110]


def run_desk(index: int, n: int, seed: int, *, planner: str, time_limit_s: float,
             refine: bool) -> DeskOutcome:
    """Generate, plan and (with ``refine``) refine one coverage desk."""
    from desk_tamp.scene.random_desk import random_desk
    from desk_tamp.symbolic.solve import plan_scene

    try:
        scene = random_desk(n, seed=seed, variety=True)
    except SceneError as err:
        return DeskOutcome(index, n, seed, "invalid", str(err), 0, 0.0, 0.0)
    sp = plan_scene(scene, planner=planner, time_limit_s=time_limit_s)
    ok = sp.result.solved and sp.replay is not None and sp.replay.goal_reached
    if not ok:
        why = sp.result.reason or (sp.replay.reason if sp.replay else "")
        return DeskOutcome(index, n, seed, "unsolved", f"symbolic: {why}", 0,
                           sp.result.time_s, 0.0)
    length = len(sp.result.plan)
    if not refine:
        return DeskOutcome(index, n, seed, "symbolic", "", length, sp.result.time_s, 0.0)
    from desk_tamp.refine.tamp import TampStatus, plan_and_refine

    start = time.perf_counter()
    tamp = plan_and_refine(scene, planner=planner, time_limit_s=time_limit_s)
    spent = time.perf_counter() - start
    if tamp.status is TampStatus.SOLVED:
        return DeskOutcome(index, n, seed, "refined", "", length, sp.result.time_s, spent)
    failed = tamp.failures[-1] if tamp.failures else None
    action = f"{failed.step.action}: " if failed is not None else ""
    return DeskOutcome(index, n, seed, "unrefined", f"refinement: {action}{tamp.reason}",
                       length, sp.result.time_s, spent)


def run_coverage_bench(*, desks: int, objects: tuple[int, int], seed: int, planner: str,
                       time_limit_s: float, refine: bool, as_json: bool = False) -> int:
    """Run the coverage benchmark; print per-desk progress (stderr), counts and failures.

    Returns 0 (figures, not a pass/fail test).
    """
    outcomes = []
    for index, (n, desk_seed) in enumerate(desk_specs(desks=desks, objects=objects, seed=seed)):
        outcome = run_desk(index, n, desk_seed, planner=planner, time_limit_s=time_limit_s,
                           refine=refine)
        outcomes.append(outcome)
        if not as_json:
            print(f"  desk {index:4d}: {n:2d} objects, seed {desk_seed:>10}: {outcome.stage:<9}"
                  f" {outcome.failure[:120]}", file=sys.stderr, flush=True)
    if as_json:
        print(json.dumps([asdict(o) for o in outcomes], indent=2))
        return 0
    _print_summary(outcomes, refine=refine, objects=objects, seed=seed)
    return 0


def _print_summary(outcomes: list[DeskOutcome], *, refine: bool, objects: tuple[int, int],
                   seed: int) -> None:
    stages = Counter(o.stage for o in outcomes)
    valid = len(outcomes) - stages["invalid"]
    solved = valid - stages["unsolved"]
    print(f"coverage: {len(outcomes)} random desks of {objects[0]}-{objects[1]} objects "
          f"(variety), seed {seed}")
    print(f"  valid desks:            {valid}")
    print(f"  symbolically solved:    {solved}/{valid} ({_share(solved, valid)})")
    if refine:
        refined = stages["refined"]
        print(f"  refined end to end:     {refined}/{valid} ({_share(refined, valid)}); "
              f"{refined}/{solved} of the solved ones")
    failures = [o for o in outcomes if o.failure]
    if failures:
        print("failures by rule or primitive:")
        for key, count in Counter(failure_key(o.failure) for o in failures).most_common():
            print(f"  {count:4d}  {key}")
        print("each failure (rebuild with random_desk(objects, seed=seed, variety=True)):")
        for o in failures:
            print(f"  desk {o.index} ({o.objects} objects, seed {o.seed}): {o.failure}")
    times = [o.plan_time_s for o in outcomes if o.stage != "invalid"]
    if times:
        print(f"symbolic planning: median {1000 * float(np.median(times)):.0f} ms, "
              f"max {1000 * max(times):.0f} ms")
    refine_times = [o.refine_time_s for o in outcomes if o.refine_time_s > 0.0]
    if refine_times:
        print(f"refinement: median {float(np.median(refine_times)):.1f} s, "
              f"max {max(refine_times):.1f} s per desk")


def _share(part: int, whole: int) -> str:
    return f"{100.0 * part / whole:.1f} %" if whole else "-"
