"""Ground planning tasks: a grounded scene's reachable, relevant actions, and its parts.

A :class:`GroundTask` is what a search needs: initial atoms, goal atoms and ground
actions (``desk_tamp.symbolic.instantiate``), without PDDL text. :func:`split` cuts a
task into independent parts: objects that never appear together in one ground action
(no shared support, push path, stack or neighbourhood) cannot affect each other, so
each part is planned alone and the plans are concatenated; the caller replays the
concatenation on the whole task (``desk_tamp.symbolic.validate``), which proves it.
"""

from __future__ import annotations

from dataclasses import dataclass

from desk_tamp.symbolic.instantiate import GroundAction, instantiate, relevant
from desk_tamp.symbolic.pddl import Atom, Domain, atom_text
from desk_tamp.symbolic.planner import ActionKey, PlanStep

COUNTER_TYPES = frozenset({"level", "degree"})
"""Types of the domain's counter objects: they tie no two desk objects together."""


@dataclass(frozen=True)
class GroundTask:
    """A grounded planning task: ``objects`` are the desk objects it concerns (PDDL names,
    in scene order); ``unreachable`` lists goal atoms no sequence of actions can reach
    (even ignoring deletes), with the task then unsolvable."""

    objects: tuple[str, ...]
    init: frozenset[Atom]
    goal: frozenset[Atom]
    actions: tuple[GroundAction, ...]
    unreachable: tuple[Atom, ...] = ()

    @property
    def trivial(self) -> bool:
        """True when the goal already holds in the initial state."""
        return self.goal <= self.init


def build_task(domain: Domain, *, objects: tuple[tuple[str, str], ...], init: frozenset[Atom],
               goal: frozenset[Atom], excluded: frozenset[ActionKey] = frozenset(),
               deadline_s: float | None = None) -> GroundTask:
    """The task of a grounded scene: reachable actions that matter for ``goal``, less the
    ``excluded`` ones (by ``PlanStep.key``). ``deadline_s`` as for ``instantiate``."""
    keep = (lambda a: PlanStep(a.name, a.args).key not in excluded) if excluded else None
    inst = instantiate(domain, objects=objects, init=init, keep=keep, deadline_s=deadline_s)
    names = tuple(n for n, t in objects if t not in COUNTER_TYPES)
    return GroundTask(objects=names, init=init, goal=goal,
                      actions=relevant(inst.actions, goal),
                      unreachable=tuple(sorted(goal - inst.reachable)))


def split(task: GroundTask) -> tuple[GroundTask, ...]:
    """Independent parts of ``task``, ordered by their alphabetically first object (so
    the concatenated plan does not depend on the order the scene lists its objects in).

    Objects are joined when they appear together in a ground action; each part gets the
    actions, initial atoms and goal atoms that name its objects. Atoms naming no desk
    object (``(load table many)``) go to every part; no action changes them.
    """
    index = {name: i for i, name in enumerate(task.objects)}
    parent = list(range(len(task.objects)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for action in task.actions:
        ids = [index[a] for a in action.args if a in index]
        for j in ids[1:]:
            parent[find(j)] = find(ids[0])

    def part_of(atom: Atom) -> int | None:
        for a in atom[1:]:
            if a in index:
                return find(index[a])
        return None

    roots = sorted({find(i) for i in range(len(task.objects))}, key=lambda r: min(
        name for i, name in enumerate(task.objects) if find(i) == r))
    shared = frozenset(a for a in task.init if part_of(a) is None)
    parts = []
    for root in roots:
        members = tuple(o for o in task.objects if find(index[o]) == root)
        parts.append(GroundTask(
            objects=members,
            init=shared | frozenset(a for a in task.init if part_of(a) == root),
            goal=frozenset(a for a in task.goal if part_of(a) == root),
            actions=tuple(a for a in task.actions
                          if any(x in index and find(index[x]) == root for x in a.args)),
            unreachable=tuple(a for a in task.unreachable if part_of(a) == root),
        ))
    return tuple(parts)


def describe_unreachable(task: GroundTask) -> str:
    """One line naming the goal atoms no plan can reach."""
    atoms = ", ".join(atom_text(a) for a in task.unreachable[:4])
    more = f" (+{len(task.unreachable) - 4} more)" if len(task.unreachable) > 4 else ""
    return f"no sequence of actions reaches {atoms}{more}"
