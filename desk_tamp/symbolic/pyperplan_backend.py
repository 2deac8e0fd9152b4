"""pyperplan in-process: GBFS with hFF and preferred operators, under a budget and a time limit.

The search's budget is a count of heuristic evaluations (``max_evaluations``), so a
search ends at the same node on any machine and at any load. The wall-clock limit is
a safety net (and the only bound on pyperplan's parsing and grounding); when it fires
the result says so (``cut_by_time_limit``). pyperplan has no time limit of its own. Two
mechanisms enforce one: a SIGALRM
interval timer (main thread only, repeating until the planner stops, in case an
interrupt lands where Python swallows it) interrupts parsing, grounding and search,
and a deadline check inside every heuristic call stops search from any thread.

pyperplan's preferred-operator mode prunes every non-preferred successor, which
makes the search incomplete; when it finds nothing, the complete GBFS + hFF runs
again before the task is called unsolvable.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager
from typing import Any

from desk_tamp.errors import InputError
from desk_tamp.symbolic.pddl import atom_text
from desk_tamp.symbolic.planner import ActionKey, PlanResult, PlanStatus, PlanStep
from desk_tamp.symbolic.task import GroundTask

DEFAULT_MAX_EVALUATIONS = 2000
"""Heuristic evaluations before the search gives up. Measured: the 36 paper scenes need
at most ~20, random 40-object desks 760-900 (3.5 ms each, ~3 s of CPU); 80-object desks
spend more than 10 s in pyperplan's grounding alone, so the time limit bounds those."""


class _DeadlineError(Exception):
    pass


class _BudgetError(Exception):
    pass


def _ordered_ff(task: Any) -> Any:
    """pyperplan's hFF, made independent of Python's string hashing.

    pyperplan iterates sets of fact names when it seeds and runs its relaxed Dijkstra;
    with equal costs, that order picks the cheapest achievers, hence the preferred
    operators and the plan. Iterating in sorted order makes plans repeatable.
    """
    import heapq

    from pyperplan.heuristics.relaxation import hFFHeuristic

    class OrderedFF(hFFHeuristic):
        def __init__(self, task: Any) -> None:
            super().__init__(task)
            for op in self.operators:
                op.add_effects = sorted(op.add_effects)

        def _forward(self, state: Any, *, with_start: bool) -> None:
            self.init_distance(set(state))
            heap: list[Any] = []
            if with_start:
                heapq.heappush(heap, (0, self.tie_breaker, self.start_state))
                self.tie_breaker += 1
            for fact in sorted(state):
                heapq.heappush(heap, (self.facts[fact].distance, self.tie_breaker,
                                      self.facts[fact]))
                self.tie_breaker += 1
            self.dijkstra(heap)

        def __call__(self, node: Any) -> Any:
            self._forward(node.state, with_start=True)
            return self.calc_goal_h()

        def calc_h_with_plan(self, node: Any) -> Any:
            self._forward(node.state, with_start=False)
            value = self.calc_goal_h(True)
            return value if isinstance(value, tuple) else (value, None)

    return OrderedFF(task)


class _DeadlineHeuristic:
    """Wraps a pyperplan heuristic; raises _BudgetError once ``max_calls`` evaluations
    were made and _DeadlineError once the deadline has passed."""

    def __init__(self, inner: Any, deadline: float, *, max_calls: int) -> None:
        self.inner = inner
        self.deadline = deadline
        self.max_calls = max_calls
        self.calls = 0

    def __call__(self, node: Any) -> float:
        self._check()
        return self.inner(node)

    def calc_h_with_plan(self, node: Any) -> Any:
        self._check()
        return self.inner.calc_h_with_plan(node)

    def _check(self) -> None:
        if self.calls >= self.max_calls:
            raise _BudgetError
        self.calls += 1
        if time.perf_counter() > self.deadline:
            raise _DeadlineError


ALARM_REPEAT_S = 0.02
"""After the limit, the alarm fires again at this interval until the planner has stopped."""


@contextmanager
def _alarm(seconds: float):
    """Raise _DeadlineError in the main thread after ``seconds``; a no-op in other threads.

    The signal can land where Python swallows exceptions (a gc callback, a ``__del__``,
    a broad ``except`` in library code), so the timer keeps firing every ALARM_REPEAT_S
    until the block is left; the first statement of the cleanup disarms it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    armed = [True]

    def on_alarm(signum: int, frame: Any) -> None:
        if armed[0]:
            raise _DeadlineError

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 1e-3), ALARM_REPEAT_S)
    try:
        yield
    finally:
        armed[0] = False
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _parse(domain_pddl: str, problem_pddl: str) -> Any:
    from pyperplan.pddl.parser import Parser

    parser = Parser(None, None)
    parser.domInput = domain_pddl
    parser.probInput = problem_pddl
    domain = parser.parse_domain(read_from_file=False)
    return parser.parse_problem(domain, read_from_file=False)


def to_pyperplan(task: GroundTask) -> Any:
    """``task`` as a pyperplan Task: atoms that no action changes are left out (they hold
    throughout); operators and facts sorted, so that the search is repeatable."""
    from pyperplan.task import Operator, Task

    changed = {f for a in task.actions for f in (*a.add, *a.delete)}
    operators = [Operator(a.text, frozenset(atom_text(f) for f in a.pre if f in changed),
                          frozenset(atom_text(f) for f in a.add if f in changed),
                          frozenset(atom_text(f) for f in a.delete))
                 for a in task.actions]
    goal = {f for f in task.goal if f in changed or f not in task.init}
    facts = sorted(atom_text(f) for f in changed | goal)
    return Task("desk", facts, frozenset(atom_text(f) for f in task.init if f in changed),
                frozenset(atom_text(f) for f in goal), sorted(operators, key=lambda op: op.name))


class PyperplanPlanner:
    """The default symbolic planner: pyperplan's GBFS + hFF, in this process."""

    name = "pyperplan"

    def __init__(self, *, max_evaluations: int = DEFAULT_MAX_EVALUATIONS) -> None:
        if (isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int)
                or max_evaluations < 1):
            raise InputError("max_evaluations", f"{max_evaluations!r}; valid: an integer >= 1")
        self.max_evaluations = max_evaluations

    def solve(
        self,
        domain_pddl: str,
        problem_pddl: str,
        *,
        time_limit_s: float,
        excluded: frozenset[ActionKey] = frozenset(),
    ) -> PlanResult:
        """Plan without the ``excluded`` ground actions, grounding with pyperplan's own
        grounder, within ``max_evaluations`` heuristic evaluations; ``time_limit_s``
        seconds of wall time is the safety net."""
        from pyperplan import grounding

        def make() -> Any:
            task = grounding.ground(_parse(domain_pddl, problem_pddl))
            # pyperplan grounds through sets, so its operator and fact order follows
            # Python's string hashing; sorting makes plans repeatable across processes.
            task.operators = sorted((op for op in task.operators
                                     if PlanStep.parse(op.name).key not in excluded),
                                    key=lambda op: op.name)
            task.facts = sorted(task.facts)
            return task

        return self._search(make, time_limit_s=time_limit_s)

    def solve_task(self, task: GroundTask, *, time_limit_s: float) -> PlanResult:
        """Plan a task grounded by desk-tamp (``desk_tamp.symbolic.task``) within
        ``time_limit_s`` seconds."""
        if task.trivial:
            return PlanResult(status=PlanStatus.SOLVED, plan=(), planner=self.name, time_s=0.0)
        return self._search(lambda: to_pyperplan(task), time_limit_s=time_limit_s)

    def _search(self, make: Callable[[], Any], *, time_limit_s: float) -> PlanResult:
        from pyperplan.search.a_star import greedy_best_first_search

        start = time.perf_counter()
        deadline = start + time_limit_s
        heuristic = None
        try:
            with _alarm(time_limit_s):
                task = make()
                heuristic = _DeadlineHeuristic(_ordered_ff(task), deadline,
                                               max_calls=self.max_evaluations)
                steps = greedy_best_first_search(task, heuristic, use_relaxed_plan=True)
                if steps is None:
                    steps = greedy_best_first_search(task, heuristic, use_relaxed_plan=False)
        except _BudgetError:
            return PlanResult(status=PlanStatus.BUDGET_EXHAUSTED, plan=(), planner=self.name,
                              time_s=time.perf_counter() - start,
                              reason=f"no plan within {self.max_evaluations} heuristic "
                                     "evaluations",
                              expanded=heuristic.calls if heuristic else None)
        except _DeadlineError:
            return PlanResult(status=PlanStatus.TIMEOUT, plan=(), planner=self.name,
                              time_s=time.perf_counter() - start,
                              reason=f"no plan within the {time_limit_s:g} s limit",
                              expanded=heuristic.calls if heuristic else None,
                              cut_by_time_limit=True)
        elapsed = time.perf_counter() - start
        if steps is None:
            return PlanResult(status=PlanStatus.UNSOLVABLE, plan=(), planner=self.name,
                              time_s=elapsed, expanded=heuristic.calls,
                              reason="complete GBFS + hFF exhausted every reachable state: no "
                                     "plan exists for this goal")
        return PlanResult(status=PlanStatus.SOLVED,
                          plan=tuple(PlanStep.parse(op.name) for op in steps),
                          planner=self.name, time_s=elapsed, expanded=heuristic.calls)
