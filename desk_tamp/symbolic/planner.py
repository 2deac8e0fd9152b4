"""The symbolic planner seam: domain + problem text in, a typed plan result out."""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol

from desk_tamp.errors import InputError

if TYPE_CHECKING:
    from desk_tamp.symbolic.task import GroundTask

ActionKey = tuple[str, ...]
"""A ground action without its counter arguments: ("contact-grasp", "pen1", "table")."""
_COUNTER = re.compile(r"l\d+|d\d+|many")


class PlanStatus(StrEnum):
    """How a planning call ended."""

    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    BUDGET_EXHAUSTED = "budget_exhausted"
    """The search spent its deterministic budget (pyperplan: heuristic evaluations)."""
    TIMEOUT = "timeout"
    """The wall-clock limit stopped the call (``cut_by_time_limit`` is set)."""


@dataclass(frozen=True)
class PlanStep:
    """One ground action of a plan, e.g. ``contact-grasp pen1 table many many``."""

    action: str
    args: tuple[str, ...]

    @property
    def key(self) -> ActionKey:
        """The action with its object arguments only (the domain's counters dropped)."""
        return (self.action, *(a for a in self.args if not _COUNTER.fullmatch(a)))

    def __str__(self) -> str:
        return " ".join((self.action, *self.args))

    @classmethod
    def parse(cls, text: str) -> PlanStep:
        """Parse ``(action a b)`` or ``action a b`` (any case)."""
        parts = text.strip().strip("()").lower().split()
        return cls(action=parts[0], args=tuple(parts[1:]))


@dataclass(frozen=True)
class PlanResult:
    """The outcome of a planning call.

    ``plan`` is empty unless ``status`` is SOLVED; ``reason`` says why when it is not;
    ``time_s`` is the wall time of the call (s), grounding included.
    ``cut_by_time_limit`` is True when the wall-clock limit, not the search or its
    deterministic budget, ended the call (the result then depends on the machine).
    """

    status: PlanStatus
    plan: tuple[PlanStep, ...]
    planner: str
    time_s: float
    reason: str = ""
    expanded: int | None = None
    cut_by_time_limit: bool = False

    @property
    def solved(self) -> bool:
        """True when a plan was found."""
        return self.status is PlanStatus.SOLVED


class Planner(Protocol):
    """A classical planner for STRIPS+typing domains."""

    name: str

    def solve(
        self,
        domain_pddl: str,
        problem_pddl: str,
        *,
        time_limit_s: float,
        excluded: frozenset[ActionKey] = frozenset(),
    ) -> PlanResult:
        """Plan for ``problem_pddl`` within ``time_limit_s`` seconds of wall time.

        ``excluded`` names ground actions (action name and object arguments, counters
        ignored) the plan must not use, e.g. after they failed to refine.
        """
        ...


class TaskPlanner(Planner, Protocol):
    """A planner that also searches tasks desk-tamp grounded itself."""

    def solve_task(self, task: GroundTask, *, time_limit_s: float) -> PlanResult:
        """Plan ``task`` (``desk_tamp.symbolic.task``) within ``time_limit_s`` seconds."""
        ...


PLANNER_NAMES = ("pyperplan", "fd")
"""The backends; ``desk_tamp.symbolic.solve`` adds ``auto``, which picks one by size."""


def make_planner(name: str) -> TaskPlanner:
    """The backend called ``name``: "pyperplan" (in-process, default) or "fd" (Fast Downward)."""
    if name == "pyperplan":
        from desk_tamp.symbolic.pyperplan_backend import PyperplanPlanner

        return PyperplanPlanner()
    if name == "fd":
        from desk_tamp.symbolic.fast_downward import FastDownwardPlanner

        return FastDownwardPlanner()
    raise InputError("planner", f"unknown planner {name!r}; valid: {', '.join(PLANNER_NAMES)}")
