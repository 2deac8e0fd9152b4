"""Scene to symbolic plan: ground, cut into independent parts, plan each, replay the whole.

The scene is grounded (``grounding``), its ground actions instantiated by reachability
(``instantiate``) and the task cut into parts that share no object (``task.split``).
Each part is planned alone, small items' parts first (the paper's order, ``PART_ORDER``),
by the backend ``planner`` names; ``auto`` (the default)
picks by size: pyperplan in-process for parts of fewer than ``AUTO_FD_FROM_ACTIONS``
ground actions, Fast Downward's search for bigger ones (pyperplan when Fast Downward is
not installed). The parts' plans are concatenated and the concatenation is replayed on
the whole scene's task by an independent step function (``validate``): that replay,
not the decomposition, vouches for the plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from desk_tamp.errors import InputError
from desk_tamp.scene.model import Scene
from desk_tamp.symbolic.grounding import Grounding, ground
from desk_tamp.symbolic.instantiate import DeadlineExceededError
from desk_tamp.symbolic.names import pddl_name
from desk_tamp.symbolic.pddl import desk_domain
from desk_tamp.symbolic.planner import (
    ActionKey,
    PlanResult,
    PlanStatus,
    PlanStep,
    TaskPlanner,
    make_planner,
)
from desk_tamp.symbolic.task import GroundTask, build_task, describe_unreachable, split
from desk_tamp.symbolic.validate import Replay, replay

DEFAULT_TIME_LIMIT_S = 10.0
PLANNER_CHOICES = ("auto", "pyperplan", "fd")
"""Values of ``planner``: ``auto`` picks per part by size."""
AUTO_FD_FROM_ACTIONS = 40
"""``auto`` gives a part with at least this many ground actions to Fast Downward.
Measured on random desks of 10-30 objects (loaded 2-core machine): parts of 11-39
actions took 3-78 ms with pyperplan and 24-43 ms with Fast Downward's search (its
process start dominates); 72-207 actions took 139-690 ms against 53-119 ms."""


@dataclass(frozen=True)
class PartPlan:
    """How one independent part was planned: its size, backend and outcome."""

    objects: tuple[str, ...]
    actions: int
    planner: str
    status: PlanStatus
    time_s: float
    plan_length: int


@dataclass(frozen=True)
class ScenePlan:
    """A scene's grounding, the planner's result, and the independent replay of its plan.

    ``parts`` says how each independent part was planned; ``choice`` is one line on which
    backend planned what (``auto`` says why).
    """

    grounding: Grounding
    result: PlanResult
    replay: Replay | None
    grounding_time_s: float
    parts: tuple[PartPlan, ...] = ()
    choice: str = ""


def _backends(name: str | TaskPlanner) -> tuple[TaskPlanner, TaskPlanner | None]:
    """(planner for small parts, planner for big parts or None when the same)."""
    if not isinstance(name, str):
        return name, None
    if name not in PLANNER_CHOICES:
        raise InputError("planner", f"unknown planner {name!r}; valid: "
                                    f"{', '.join(PLANNER_CHOICES)}")
    if name != "auto":
        return make_planner(name), None
    from desk_tamp.symbolic.fast_downward import available

    return make_planner("pyperplan"), (make_planner("fd") if available() else None)


def plan_scene(
    scene: Scene,
    *,
    planner: str | TaskPlanner = "auto",
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    excluded: frozenset[ActionKey] = frozenset(),
    decompose: bool = True,
    make_room: frozenset[tuple[str, str]] = frozenset(),
    waived: frozenset[frozenset[str]] = frozenset(),
) -> ScenePlan:
    """Ground ``scene`` and plan for its goal; a found plan is replayed and checked.

    Independent parts are planned in the paper's order (``PART_ORDER``: small items
    first), then by name. ``planner`` is a name from ``PLANNER_CHOICES`` or a backend
    object, which then plans every part. ``time_limit_s`` bounds planning (instantiation
    and search, s); grounding is timed separately. ``excluded`` lists ground actions (see
    ``PlanStep.key``) the plan must avoid. ``decompose`` False plans the whole task as one
    part. ``make_room`` adds blockers (x, y): y in the way of x; ``waived`` drops
    interfering pairs (see ``grounding.ground``).
    """
    small, big = _backends(planner)
    label_name = planner if isinstance(planner, str) else small.name
    import scipy.spatial  # noqa: F401  (loaded once here so grounding_time_s is grounding's)

    start = time.perf_counter()
    grounding = ground(scene, make_room=make_room, waived=waived)
    grounding_time_s = time.perf_counter() - start
    start = time.perf_counter()
    deadline = start + time_limit_s
    records: list[PartPlan] = []
    steps: list[PlanStep] = []
    expanded: list[int | None] = []
    failed: PlanResult | None = None
    timeout = PlanResult(status=PlanStatus.TIMEOUT, plan=(), planner=small.name, time_s=0.0,
                         reason=f"no plan within the {time_limit_s:g} s limit",
                         cut_by_time_limit=True)
    try:
        task = build_task(desk_domain(), objects=grounding.objects, init=grounding.init,
                          goal=grounding.goal, excluded=excluded, deadline_s=deadline)
        parts = _in_paper_order(split(task), grounding) if decompose else (task,)
    except DeadlineExceededError:
        parts, failed = (), timeout
    for part in parts:
        if part.trivial:
            continue
        if time.perf_counter() > deadline:
            failed = timeout
            break
        backend = big if big is not None and len(part.actions) >= AUTO_FD_FROM_ACTIONS else small
        if part.unreachable:
            outcome = PlanResult(status=PlanStatus.UNSOLVABLE, plan=(), planner=backend.name,
                                 time_s=0.0, reason=_unreachable_reason(grounding, part))
        else:
            remaining = deadline - time.perf_counter()
            outcome = backend.solve_task(part, time_limit_s=max(remaining, 1e-3))
        records.append(PartPlan(objects=part.objects, actions=len(part.actions),
                                planner=backend.name, status=outcome.status,
                                time_s=outcome.time_s, plan_length=len(outcome.plan)))
        if not outcome.solved:
            failed = outcome if outcome.status is not PlanStatus.TIMEOUT else timeout
            if outcome.status is PlanStatus.UNSOLVABLE and not part.unreachable:
                failed = PlanResult(status=outcome.status, plan=(), planner=outcome.planner,
                                    time_s=outcome.time_s,
                                    reason=f"{outcome.reason} (the part with "
                                           f"{_names(part.objects)})")
            break
        steps.extend(outcome.plan)
        expanded.append(outcome.expanded)
    elapsed = time.perf_counter() - start
    used = sorted({r.planner for r in records}) or [small.name]
    label = label_name if label_name != "auto" else "auto: " + "+".join(used)
    if failed is not None:
        result = PlanResult(status=failed.status, plan=(), planner=label, time_s=elapsed,
                            reason=failed.reason, expanded=failed.expanded,
                            cut_by_time_limit=failed.cut_by_time_limit)
    else:
        result = PlanResult(status=PlanStatus.SOLVED, plan=tuple(steps), planner=label,
                            time_s=elapsed,
                            expanded=sum(expanded) if None not in expanded else None)
    checked = None
    if result.solved:
        checked = replay(result.plan, init=grounding.init, goal=grounding.goal,
                         objects=grounding.objects)
    return ScenePlan(grounding=grounding, result=result, replay=checked,
                     grounding_time_s=grounding_time_s, parts=tuple(records),
                     choice=_choice(label_name, records, big is not None))


PART_ORDER = {"small": 0, "rigid": 1}
"""Rank of a part by the PDDL type of its objects (its lowest rank counts; sheets and books
rank 2): the paper's order, Sec. "Task planning": "the process begins with small objects,
including pens, erasers, and lead cases"; rulers and triangles come before independent
sheets and books (those parts share nothing with them, so either order is valid)."""


def _in_paper_order(parts: tuple[GroundTask, ...], grounding: Grounding,
                    ) -> tuple[GroundTask, ...]:
    """``parts`` (in name order, ``task.split``) stably sorted by ``PART_ORDER``: parts
    with a small item first. The order depends on the objects' types and names only,
    never on the order the scene lists them in."""
    kind = dict(grounding.objects)

    def rank(part: GroundTask) -> int:
        return min((PART_ORDER.get(kind.get(o, ""), 2) for o in part.objects), default=2)

    return tuple(sorted(parts, key=rank))


def _names(objects: tuple[str, ...]) -> str:
    shown = ", ".join(objects[:6])
    return shown + (f" and {len(objects) - 6} more" if len(objects) > 6 else "")


def _unreachable_reason(grounding: Grounding, part: GroundTask) -> str:
    """Why a part's goal is out of reach: the grounding's notes on its objects, or the
    unreachable goal atoms."""
    notes = [n for n in grounding.notes if pddl_name(n.split(":", 1)[0]) in part.objects]
    return "; ".join(notes) if notes else describe_unreachable(part)


def _choice(planner: str, records: list[PartPlan], fd_available: bool) -> str:
    """One line: which backend planned which parts, and for ``auto`` why."""
    if not records:
        return f"{planner}: nothing to plan (the goal already holds)"
    biggest = max(records, key=lambda r: r.actions)
    size = (f"the largest {len(biggest.objects)} objects, {biggest.actions} ground "
            "actions")
    counts: dict[str, int] = {}
    for r in records:
        counts[r.planner] = counts.get(r.planner, 0) + 1
    used = ", ".join(f"{name} for {n} part{'s' if n != 1 else ''}"
                     for name, n in sorted(counts.items()))
    if planner != "auto":
        return f"{used} ({size})"
    why = (f"fd takes parts of {AUTO_FD_FROM_ACTIONS}+ ground actions" if fd_available
           else "fd is not installed")
    return f"auto -> {used} ({size}; {why})"
