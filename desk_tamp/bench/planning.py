"""``desk-tamp bench planning``: symbolic plan time and length, the planners side by side.

Problems: the paper's 36 built-in scenes and seeded random desks. Each problem is
planned ``runs`` times per backend (``auto``, the default, and the two it chooses
from); the median wall time of the planning call (instantiation and search) is
reported, with our grounding time beside it. Figures, not a pass/fail test.
"""

from __future__ import annotations

import json
import statistics
import sys
from dataclasses import asdict, dataclass

from desk_tamp.scene.model import Scene


@dataclass(frozen=True)
class PlanningRecord:
    """One problem × backend: median times (s) over the runs, plan length, status."""

    problem: str
    objects: int
    planner: str
    status: str
    plan_time_s: float
    grounding_time_s: float
    plan_length: int
    valid: bool
    choice: str = ""


def _problems(sizes: list[int], seeds: int) -> list[tuple[str, Scene]]:
    from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene
    from desk_tamp.scene.random_desk import random_desk

    problems = [(name, builtin_scene(name)) for name in BUILTIN_NAMES if name.startswith("C")]
    for n in sizes:
        for seed in range(seeds):
            problems.append((f"random-{n}-s{seed}", random_desk(n, seed=seed)))
    return problems


def measure(
    label: str, scene: Scene, *, planner: str, runs: int, time_limit_s: float
) -> PlanningRecord:
    """Plan ``scene`` ``runs`` times with ``planner``; the medians and the last plan's figures."""
    from desk_tamp.symbolic.solve import plan_scene

    plan_times, ground_times = [], []
    last = None
    for _ in range(runs):
        last = plan_scene(scene, planner=planner, time_limit_s=time_limit_s)
        plan_times.append(last.result.time_s)
        ground_times.append(last.grounding_time_s)
    assert last is not None
    return PlanningRecord(
        problem=label, objects=len(scene.objects), planner=planner,
        status=last.result.status.value, plan_time_s=statistics.median(plan_times),
        grounding_time_s=statistics.median(ground_times), plan_length=len(last.result.plan),
        valid=bool(last.replay and last.replay.goal_reached), choice=last.choice,
    )


def _print_table(records: list[PlanningRecord], planners: list[str]) -> None:
    by_problem: dict[str, dict[str, PlanningRecord]] = {}
    for r in records:
        by_problem.setdefault(r.problem, {})[r.planner] = r
    head = f"{'problem':<17}{'objs':>5}"
    for p in planners:
        head += f" | {p + ' ms':>13}{'len':>5}"
    print(head + f" | {'grounding ms':>12}")
    for problem, row in by_problem.items():
        first = next(iter(row.values()))
        line = f"{problem:<17}{first.objects:>5}"
        for p in planners:
            r = row.get(p)
            if r is None or r.status != "solved":
                line += f" | {(r.status if r else '-'):>13}{'':>5}"
            else:
                line += f" | {1000 * r.plan_time_s:>13.1f}{r.plan_length:>5}"
        print(line + f" | {1000 * first.grounding_time_s:>12.1f}")


def _summary(records: list[PlanningRecord], planners: list[str]) -> None:
    print("\nsummary (median over problems of the per-problem medians):")
    for p in planners:
        mine = [r for r in records if r.planner == p]
        paper = [r.plan_time_s for r in mine if r.problem.startswith("C")]
        if paper:
            solved = [r for r in mine if r.status == "solved"]
            print(f"  {p:<10} paper scenes: median {1000 * statistics.median(paper):.1f} ms, "
                  f"max {1000 * max(paper):.1f} ms; every plan found replays to the goal: "
                  f"{all(r.valid for r in solved)} ({len(solved)} plans)")
        sizes = sorted({r.objects for r in mine if r.problem.startswith("random")})
        for n in sizes:
            times = [r.plan_time_s + r.grounding_time_s for r in mine
                     if r.problem.startswith(f"random-{n}-")]
            solved = [r for r in mine if r.problem.startswith(f"random-{n}-")
                      and r.status == "solved"]
            plan_only = [r.plan_time_s for r in mine if r.problem.startswith(f"random-{n}-")]
            print(f"  {p:<10} random {n:>3} objects: median {1000 * statistics.median(times):.0f}"
                  f" ms planner + grounding ({1000 * statistics.median(plan_only):.0f} ms "
                  f"planner), max {1000 * max(times):.0f} ms, {len(solved)}/{len(times)} solved")
    if {"pyperplan", "fd"} <= set(planners):
        pairs: dict[str, dict[str, PlanningRecord]] = {}
        for r in records:
            pairs.setdefault(r.problem, {})[r.planner] = r
        both = [v for v in pairs.values() if all(v[p].status == "solved" for p in ("pyperplan",
                                                                                     "fd"))]
        longer = [v["pyperplan"].problem for v in both
                  if v["pyperplan"].plan_length > v["fd"].plan_length]
        print(f"  pyperplan plans longer than Fast Downward's: {len(longer)} of {len(both)}"
              + (f" ({', '.join(longer)})" if longer else ""))


def run_planning_bench(
    *, runs: int, sizes: list[int], seeds: int, planners: list[str], time_limit_s: float,
    as_json: bool = False,
) -> int:
    """Run the planning benchmark and print its table and summary; returns the exit code."""
    from desk_tamp.symbolic.planner import make_planner

    for p in planners:
        if p != "auto":
            make_planner(p)  # fail early, in one line, if a backend is missing
    records = []
    for label, scene in _problems(sizes, seeds):
        for p in planners:
            record = measure(label, scene, planner=p, runs=runs, time_limit_s=time_limit_s)
            records.append(record)
            if not as_json:
                print(f"  {label:<16} {p:<10} {record.status:<10} "
                      f"{1000 * record.plan_time_s:9.1f} ms  length {record.plan_length}"
                      + (f"  [{record.choice}]" if p == "auto" else ""),
                      file=sys.stderr, flush=True)
    if as_json:
        print(json.dumps([asdict(r) for r in records], indent=2))
        return 0
    _print_table(records, planners)
    _summary(records, planners)
    return 0
