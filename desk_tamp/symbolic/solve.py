"""Scene to symbolic plan: ground, plan with a chosen backend, and replay to check."""

from __future__ import annotations

import time
from dataclasses import dataclass

from desk_tamp.scene.model import Scene
from desk_tamp.symbolic.grounding import Grounding, ground
from desk_tamp.symbolic.pddl import domain_text
from desk_tamp.symbolic.planner import ActionKey, Planner, PlanResult, make_planner
from desk_tamp.symbolic.validate import Replay, replay

DEFAULT_TIME_LIMIT_S = 10.0


@dataclass(frozen=True)
class ScenePlan:
    """A scene's grounding, the planner's result, and the independent replay of its plan."""

    grounding: Grounding
    result: PlanResult
    replay: Replay | None
    grounding_time_s: float


def plan_scene(
    scene: Scene,
    *,
    planner: str | Planner = "pyperplan",
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    excluded: frozenset[ActionKey] = frozenset(),
) -> ScenePlan:
    """Ground ``scene`` and plan for its goal; a found plan is replayed and checked.

    ``time_limit_s`` bounds the planner call (s); grounding is timed separately.
    ``excluded`` lists ground actions (see ``PlanStep.key``) the plan must avoid.
    """
    backend = make_planner(planner) if isinstance(planner, str) else planner
    import scipy.spatial  # noqa: F401  (loaded once here so grounding_time_s is grounding's)

    start = time.perf_counter()
    grounding = ground(scene)
    grounding_time_s = time.perf_counter() - start
    result = backend.solve(domain_text(), grounding.problem_pddl(), time_limit_s=time_limit_s,
                           excluded=excluded)
    checked = None
    if result.solved:
        checked = replay(result.plan, init=grounding.init, goal=grounding.goal,
                         objects=grounding.objects)
    return ScenePlan(grounding=grounding, result=result, replay=checked,
                     grounding_time_s=grounding_time_s)
