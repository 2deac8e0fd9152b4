"""Ground actions by relaxed reachability: never the full parameter product of an action.

Any planner that grounds ``domain/desk.pddl`` by itself (pyperplan) takes the product
of every parameter's objects, filtered one parameter at a time; ``push-apart`` alone has
six parameters, so 80 objects give millions of candidates. Here each action schema is
joined atom by atom against the facts that can hold: the static ones of the snapshot
(the neighbour graph ``near``, push paths, bounds on loads) and the fluent ones reached
so far, as Fast Downward's translator does. Starting from the initial state, actions
whose preconditions are all reachable add their effects, until nothing new is reached
(the delete-relaxed fixpoint). What comes out is every ground action that can ever
apply, and the facts that can ever hold; a goal atom outside them is unreachable.

Then the relevance pass keeps the actions that add a fact the goal needs, directly or
through other kept actions' preconditions.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from operator import itemgetter

from desk_tamp.errors import DeskTampError
from desk_tamp.symbolic.pddl import ActionSchema, Atom, Domain

DEADLINE_CHECK_EVERY = 256
"""Candidate actions built between two looks at the clock."""


class DeadlineExceededError(DeskTampError):
    """Instantiation ran past its deadline (the caller reports a planning timeout)."""


@dataclass(frozen=True)
class GroundAction:
    """One ground action: ``step`` text ``"push-apart pen1 pen2 d1 d0 d1 d0"`` and its
    STRIPS sets (an atom both added and deleted is only added, as STRIPS has it)."""

    name: str
    args: tuple[str, ...]
    pre: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]

    @property
    def text(self) -> str:
        """``"(name arg ...)"``, the form planners print."""
        return "(" + " ".join((self.name, *self.args)) + ")"


@dataclass(frozen=True)
class Instantiation:
    """The reachable ground actions (sorted by text) and the facts that can ever hold."""

    actions: tuple[GroundAction, ...]
    reachable: frozenset[Atom]
    static_predicates: frozenset[str]


def static_predicates(domain: Domain) -> frozenset[str]:
    """Predicates no action adds or deletes."""
    changed = {a[0] for s in domain.actions.values() for a in (*s.add, *s.delete)}
    return frozenset(set(domain.predicates) - changed)


class _FactIndex:
    """Facts by predicate, and by (predicate, argument position, value)."""

    def __init__(self) -> None:
        self.by_pred: dict[str, list[Atom]] = {}
        self.by_arg: dict[tuple[str, int, str], list[Atom]] = {}
        self.facts: set[Atom] = set()

    def add(self, fact: Atom) -> bool:
        if fact in self.facts:
            return False
        self.facts.add(fact)
        self.by_pred.setdefault(fact[0], []).append(fact)
        for i, value in enumerate(fact[1:]):
            self.by_arg.setdefault((fact[0], i, value), []).append(fact)
        return True

    def candidates(self, atom: tuple[str, ...], binding: dict[str, str]) -> list[Atom]:
        best: list[Atom] | None = None
        for i, term in enumerate(atom[1:]):
            value = binding.get(term) if term.startswith("?") else term
            if value is not None:
                found = self.by_arg.get((atom[0], i, value), [])
                if best is None or len(found) < len(best):
                    best = found
        return best if best is not None else self.by_pred.get(atom[0], [])


def _join_order(atoms: list[tuple[str, ...]]) -> list[tuple[str, ...]]:
    """Atoms ordered so that each binds through already-bound variables where it can."""
    todo = list(atoms)
    bound: set[str] = set()
    order: list[tuple[str, ...]] = []
    while todo:
        def score(atom: tuple[str, ...]) -> tuple[int, int]:
            terms = [t for t in atom[1:] if t.startswith("?")]
            shared = sum(t in bound for t in terms)
            return (shared, -(len(terms) - shared))

        best = max(todo, key=score)
        todo.remove(best)
        order.append(best)
        bound.update(t for t in best[1:] if t.startswith("?"))
    return order


def _static_bindings(schema: ActionSchema, static: frozenset[str], index: _FactIndex,
                     allowed: dict[str, frozenset[str]]) -> list[dict[str, str]]:
    """Every binding of the schema's parameters under which its static preconditions hold
    in ``index`` and every value has its parameter's type; parameters no static atom
    mentions range over their type."""
    bindings: list[dict[str, str]] = [{}]
    for atom in _join_order([a for a in schema.precondition if a[0] in static]):
        extended: list[dict[str, str]] = []
        for binding in bindings:
            for fact in index.candidates(atom, binding):
                new = dict(binding)
                for term, value in zip(atom[1:], fact[1:], strict=True):
                    if term[0] == "?":
                        if new.setdefault(term, value) != value or value not in allowed[term]:
                            break
                    elif term != value:
                        break
                else:
                    extended.append(new)
        bindings = extended
    for p, _ in schema.parameters:
        bindings = [b if p in b else {**b, p: v} for b in bindings
                    for v in ((b[p],) if p in b else sorted(allowed[p]))]
    return bindings


def instantiate(domain: Domain, *, objects: Iterable[tuple[str, str]],
                init: frozenset[Atom],
                keep: Callable[[GroundAction], bool] | None = None,
                deadline_s: float | None = None) -> Instantiation:
    """Every ground action of ``domain`` reachable from ``init`` in the delete relaxation.

    ``objects`` are (name, type) pairs; the domain's constants are added. ``keep``, when
    given, drops the ground actions it answers False for (before reachability).
    ``deadline_s`` is a ``time.perf_counter()`` value past which DeadlineExceededError
    is raised. The static
    preconditions are joined once; the fluent ones are then met by counting, as facts
    become reachable (each candidate action waits for its last missing precondition).
    """
    typed = {**domain.constants, **dict(objects)}
    static = static_predicates(domain)
    index = _FactIndex()
    for fact in sorted(init):
        index.add(fact)
    candidates: list[GroundAction] = []
    for schema in domain.actions.values():
        allowed = {p: frozenset(n for n, t in typed.items()
                                if any(domain.is_subtype(t, k) for k in kinds))
                   for p, kinds in schema.parameters}
        template = _Template(schema)
        for binding in _static_bindings(schema, static, index, allowed):
            action = template.ground(tuple(binding[p] for p, _ in schema.parameters))
            if keep is None or keep(action):
                candidates.append(action)
                if (deadline_s is not None and len(candidates) % DEADLINE_CHECK_EVERY == 0
                        and time.perf_counter() > deadline_s):
                    raise DeadlineExceededError("instantiation ran past the deadline")
    reached = set(init)
    waiting: dict[Atom, list[int]] = {}
    missing: list[int] = []
    ready: list[int] = []
    for i, action in enumerate(candidates):
        need = [a for a in action.pre if a not in reached]
        missing.append(len(need))
        for fact in need:
            waiting.setdefault(fact, []).append(i)
        if not need:
            ready.append(i)
    applied: list[int] = []
    while ready:
        i = ready.pop()
        applied.append(i)
        for fact in candidates[i].add:
            if fact in reached:
                continue
            reached.add(fact)
            for j in waiting.pop(fact, ()):
                missing[j] -= 1
                if missing[j] == 0:
                    ready.append(j)
    actions = tuple(sorted((candidates[i] for i in applied), key=lambda a: a.text))
    return Instantiation(actions=actions, reachable=frozenset(reached),
                         static_predicates=static)


def _builder(pred: str, slots: tuple[tuple[int | None, str | None], ...]
             ) -> Callable[[tuple[str, ...]], Atom]:
    """A function from an action's arguments to one ground atom; ``slots`` hold a
    parameter position or a constant each."""
    if all(i is not None for i, _ in slots):
        idx = [i for i, _ in slots]
        if len(idx) == 1:
            k = idx[0]
            return lambda args: (pred, args[k])
        pick = itemgetter(*idx)
        return lambda args: (pred, *pick(args))
    return lambda args: (pred, *(args[i] if i is not None else c for i, c in slots))


class _Template:
    """An action schema compiled for fast grounding: one atom builder per atom."""

    def __init__(self, schema: ActionSchema) -> None:
        self.name = schema.name
        position = {p: i for i, (p, _) in enumerate(schema.parameters)}

        def compile_atoms(atoms: tuple[tuple[str, ...], ...]) -> list[Callable]:
            return [_builder(atom[0], tuple((position[t], None) if t in position else (None, t)
                                            for t in atom[1:])) for atom in atoms]

        self.pre = compile_atoms(schema.precondition)
        self.add = compile_atoms(schema.add)
        self.delete = compile_atoms(schema.delete)

    def ground(self, args: tuple[str, ...]) -> GroundAction:
        add = frozenset([b(args) for b in self.add])
        return GroundAction(name=self.name, args=args, pre=frozenset([b(args) for b in self.pre]),
                            add=add, delete=frozenset([b(args) for b in self.delete]) - add)


def relevant(actions: Iterable[GroundAction], goal: frozenset[Atom]) -> tuple[GroundAction, ...]:
    """The actions that add a fact the goal needs, directly or through other kept
    actions' preconditions (backward relevance); order kept."""
    actions = tuple(actions)
    adders: dict[Atom, list[int]] = {}
    for i, a in enumerate(actions):
        for fact in a.add:
            adders.setdefault(fact, []).append(i)
    needed = set(goal)
    todo = list(goal)
    kept: set[int] = set()
    while todo:
        fact = todo.pop()
        for i in adders.get(fact, ()):
            if i in kept:
                continue
            kept.add(i)
            for p in actions[i].pre:
                if p not in needed:
                    needed.add(p)
                    todo.append(p)
    return tuple(a for i, a in enumerate(actions) if i in kept)
