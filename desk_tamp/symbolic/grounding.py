"""Grounding: a Scene becomes ground atoms over ``domain/desk.pddl`` and a PDDL problem.

Every geometric predicate is computed from the scene's geometry: support from the
resolved footprints and heights, interference from polygon gaps, neatness from yaw
against the desk edges (or the sheet below), and push paths from the swept
footprint of each ruler (``push_paths``). The same code grounds a scene file, a
perceived scene and, later, the final simulated state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from desk_tamp.errors import GoalError
from desk_tamp.geometry import polygon_gaps, wrap_angle
from desk_tamp.scene.model import HOLDER, TABLE, Category, Kind, Scene, SceneObject
from desk_tamp.symbolic.names import pddl_name
from desk_tamp.symbolic.pddl import Atom, atom_text, desk_domain
from desk_tamp.symbolic.push_paths import (
    MAX_WAITS,
    NoPathChoice,
    PushPath,
    book_push_path,
    choose_push_path,
    push_paths,
)
from desk_tamp.symbolic.stack import StackPlan, may_stack_pairs, plan_stack

NEIGHBOUR_DISTANCE_M = 0.04
"""Objects closer than this interfere with each other's grasp (the paper's threshold)."""
ALIGN_TOL_RAD = math.radians(5.0)
"""Yaw tolerance for an edge to count as square with the desk or the sheet below."""

PDDL_TYPE = {
    Category.SMALL: "small",
    Category.RIGID: "rigid",
    Kind.PAPER: "paper",
    Kind.BOOK: "book",
}


def pddl_type(obj: SceneObject) -> str:
    """The domain type of a scene object."""
    if obj.category is Category.DEFORMABLE:
        return PDDL_TYPE[obj.kind]
    return PDDL_TYPE[obj.category]


@dataclass(frozen=True)
class Grounding:
    """A grounded scene: problem objects, initial atoms, goal atoms and the geometry behind them.

    ``push_paths`` maps each ruler that will be push-grasped against a table edge to the
    path chosen for it; ``notes`` explains facts a reader would miss (an unusable push
    path, an unreachable goal).
    """

    scene_name: str
    objects: tuple[tuple[str, str], ...]
    init: frozenset[Atom]
    goal: frozenset[Atom]
    stack: StackPlan
    push_paths: MappingProxyType[str, PushPath]
    notes: tuple[str, ...]

    def problem_pddl(self) -> str:
        """The PDDL problem text for ``domain/desk.pddl``."""
        by_type: dict[str, list[str]] = {}
        for name, kind in self.objects:
            by_type.setdefault(kind, []).append(name)
        objects = "\n    ".join(f"{' '.join(names)} - {kind}" for kind, names in by_type.items())
        init = "\n    ".join(atom_text(a) for a in sorted(self.init))
        goal = "\n    ".join(atom_text(a) for a in sorted(self.goal))
        problem = "".join(c if c.isalnum() or c in "-_" else "-" for c in self.scene_name.lower())
        return (
            f"(define (problem {problem or 'desk'})\n  (:domain desk)\n"
            f"  (:objects\n    {objects})\n  (:init\n    {init})\n"
            f"  (:goal (and\n    {goal})))\n"
        )


def is_neat(scene: Scene, obj: SceneObject) -> bool:
    """True when ``obj``'s edges are square with the desk, or with the sheet it lies on."""
    if obj.support == TABLE:
        diff = wrap_angle(4.0 * (obj.pose.yaw_rad - scene.table.axis_yaw_rad)) / 4.0
    elif obj.support == HOLDER:
        return True
    else:
        below = scene.get(obj.support)
        diff = wrap_angle(2.0 * (obj.pose.yaw_rad - below.pose.yaw_rad)) / 2.0
    return abs(diff) <= ALIGN_TOL_RAD


def interfering_pairs(scene: Scene) -> set[frozenset[str]]:
    """Pairs of objects closer than NEIGHBOUR_DISTANCE_M that hinder each other's grasp.

    Papers are left out (a 0.1 mm sheet does not stop fingertips or pushes), as are
    objects in the holder and pairs where one rests, directly or not, on the other.
    """
    free = [o for o in scene.objects if o.support != HOLDER and o.kind is not Kind.PAPER]
    pairs: set[frozenset[str]] = set()
    if len(free) < 2:
        return pairs
    # Bounding boxes first, all at once: most pairs are far apart.
    lo = np.array([o.footprint.min(axis=0) for o in free])
    hi = np.array([o.footprint.max(axis=0) for o in free])
    box_gap = np.maximum(0.0, np.maximum(lo[:, None, :] - hi[None, :, :],
                                         lo[None, :, :] - hi[:, None, :]))
    close = np.hypot(box_gap[..., 0], box_gap[..., 1]) < NEIGHBOUR_DISTANCE_M
    candidates = [(free[int(i)], free[int(j)]) for i, j in zip(*np.nonzero(np.triu(close, k=1)),
                                                                strict=True)]
    candidates = [(a, b) for a, b in candidates if b.id not in scene.supports_chain(a.id)
                  and a.id not in scene.supports_chain(b.id)]
    gaps = polygon_gaps([a.footprint for a, _ in candidates], [b.footprint for _, b in candidates])
    return {frozenset((a.id, b.id)) for (a, b), g in zip(candidates, gaps, strict=True)
            if g < NEIGHBOUR_DISTANCE_M}


def default_goal(scene: Scene, stack: StackPlan) -> frozenset[Atom]:
    """The paper's goal generalized to any mix of objects.

    Small objects and rulers in the holder; books stacked with paper on top; with
    several papers and no book, the papers stacked; a lone sheet, and a sheet laid
    aside (too large for the stack), square with the desk.
    """
    goal: set[Atom] = set()
    lone = stack.base is not None and len(stack.members) == 1
    for obj in scene.objects:
        name = pddl_name(obj.id)
        if obj.category is not Category.DEFORMABLE:
            goal.add(("in-holder", name))
        elif lone or obj.id in stack.aside:
            goal.add(("neat", name))
        elif obj.id != stack.base:
            goal.update({("in-stack", name), ("neat", name)})
    return frozenset(goal)


def _checked_goal(scene: Scene, atoms: tuple[tuple[str, ...], ...]) -> frozenset[Atom]:
    domain = desk_domain()
    names = {pddl_name(o.id) for o in scene.objects} | set(domain.constants)
    goal: set[Atom] = set()
    for i, atom in enumerate(atoms):
        if not atom:
            raise GoalError(f"goal[{i}]", "an empty atom; valid: [predicate, argument, ...]")
        pred, args = atom[0].lower(), [pddl_name(part) for part in atom[1:]]
        if pred not in domain.predicates:
            raise GoalError(f"goal[{i}]", f"unknown predicate {pred!r}; valid: "
                                          f"{', '.join(sorted(domain.predicates))}")
        arity = len(domain.predicates[pred])
        if len(args) != arity:
            raise GoalError(f"goal[{i}]", f"{pred} takes {arity} argument(s), got {len(args)}")
        for arg in args:
            if arg not in names:
                raise GoalError(f"goal[{i}]", f"{arg!r} is not an object or constant of the "
                                              "scene")
        goal.add((pred, *args))
    return frozenset(goal)


RoomPair = tuple[str, str]
"""(x, y): y was found in the way of x's primitive (scene ids)."""


def _room_pairs(scene: Scene, make_room: frozenset[RoomPair],
                pairs: set[frozenset[str]]) -> list[RoomPair]:
    """The ``make_room`` pairs that name two pushable objects on the desk, neither resting
    on the other, and not already an interfering pair (sorted)."""
    def pushable(oid: str) -> bool:
        return oid in scene and scene.get(oid).support != HOLDER \
            and scene.get(oid).kind is not Kind.PAPER

    return sorted((x, y) for x, y in make_room if x != y and pushable(x) and pushable(y)
                  and y not in scene.supports_chain(x) and x not in scene.supports_chain(y)
                  and frozenset((x, y)) not in pairs)


def _ruler_paths(scene: Scene) -> dict[str, list[PushPath]]:
    """Candidate table-edge pushes of every ruler on the table or on a paper (any stack)."""
    out = {}
    for obj in scene.of_category(Category.RIGID):
        if obj.support == TABLE or (obj.support != HOLDER
                                    and scene.get(obj.support).kind is Kind.PAPER):
            out[obj.id] = push_paths(scene, obj)
    return out


def _blocked_counter(scene: Scene, paths: dict[str, list[PushPath]]):
    def blocked(movers: frozenset[str]) -> int:
        return sum(isinstance(choose_push_path(scene, p, movers), NoPathChoice)
                   for p in paths.values())

    return blocked


def _no_path_note(ruler: SceneObject, no_path: NoPathChoice) -> str:
    """One line: which ruler, which rule, and why each table edge fails."""
    return (f"{ruler.id}: no usable push path to a table edge, so push-grasp-table-edge "
            f"cannot put it in the holder ({no_path.reason})")


def ground(scene: Scene, *, make_room: frozenset[RoomPair] = frozenset(),
           waived: frozenset[frozenset[str]] = frozenset()) -> Grounding:
    """Ground ``scene`` into problem objects, initial atoms and goal atoms.

    ``make_room`` pairs (x, y) say y was found in the way of x's primitive (the TAMP
    loop's, from refinement): x then waits for y to be pushed away from it or to leave
    (``push-apart-from``); pairs naming an object not on the desk, in the holder, or a
    paper, or resting on the other, are left out. ``waived`` drops interfering pairs
    (the TAMP loop's: no push separates them, so the grasps are tried with the
    neighbour where it is).
    """
    candidate_paths = _ruler_paths(scene)
    stack = plan_stack(scene, blocked=_blocked_counter(scene, candidate_paths))
    movers = stack.movers
    init: set[Atom] = {("load", TABLE, "many"), ("next", "many", "many"), ("moved-away", TABLE)}
    notes: list[str] = []
    pairs = interfering_pairs(scene) - waived
    paths: dict[str, PushPath] = {}

    for obj in scene.objects:
        name = pddl_name(obj.id)
        if obj.support == HOLDER:
            init.add(("in-holder", name))
        else:
            init.add(("on", name, pddl_name(obj.support)))
        if obj.id in candidate_paths:
            choice = choose_push_path(scene, candidate_paths[obj.id], movers)
            if isinstance(choice, NoPathChoice):
                notes.append(_no_path_note(obj, choice))
            else:
                paths[obj.id] = choice.path
                waits = [pddl_name(b) for b in choice.waits]
                waits += [TABLE] * (MAX_WAITS - len(waits))
                init.add(("push-ready", name, *waits))
                pairs.update(frozenset((obj.id, b)) for b in choice.pushed_aside)
        elif obj.category is Category.RIGID and obj.support != HOLDER:
            book_path = book_push_path(scene, obj)
            if isinstance(book_path, PushPath):
                paths[obj.id] = book_path
                pairs.update(frozenset((obj.id, b)) for b in (*book_path.small_blockers,
                                                              *book_path.rigid_blockers))
    max_load, max_crowd = _add_counters(scene, init, pairs, stack,
                                        blockers=_room_pairs(scene, make_room, pairs))
    objects = [(pddl_name(o.id), pddl_type(o)) for o in scene.objects]
    objects += [(_level(k), "level") for k in range(2, max_load + 1)]
    objects += [(f"d{k}", "degree") for k in range(1, max_crowd + 1)]
    goal = (_checked_goal(scene, scene.goal) if scene.goal is not None
            else default_goal(scene, stack))
    return Grounding(scene_name=scene.name, objects=tuple(objects), init=frozenset(init),
                     goal=goal, stack=stack, push_paths=MappingProxyType(paths),
                     notes=tuple(notes))


def separation_order(scene: Scene, pairs: set[frozenset[str]]) -> list[tuple[str, str]]:
    """The fixed order in which interfering pairs are pushed apart, each pair as (first,
    second) in name order (not the order the scene lists them in).

    Pairs without a book come first: a push needs the pushed object to carry nothing,
    and only books carry things, so these can always go at once. Then pairs of two
    books, the higher pair first (by the higher book's level in its stack, then the
    lower's): a book is unloaded by moving what lies on it, and whatever lies on a book
    is higher than it, so the pairs that moving it needs come before.
    """
    index = {oid: i for i, oid in enumerate(sorted(o.id for o in scene.objects))}
    level = {o.id: len(scene.supports_chain(o.id)) for o in scene.objects}

    def key(pair: tuple[str, str]) -> tuple:
        books = all(scene.get(x).kind is Kind.BOOK for x in pair)
        high, low = sorted((level[x] for x in pair), reverse=True)
        return (books, -high, -low, index[pair[0]], index[pair[1]])

    ordered = [tuple(sorted(p, key=index.__getitem__)) for p in pairs]
    return sorted(ordered, key=key)


def _add_counters(scene: Scene, init: set[Atom], pairs: set[frozenset[str]],
                  stack: StackPlan, *, blockers: list[RoomPair]) -> tuple[int, int]:
    """Loads, crowds, their static bounds, and the stack's atoms, into ``init``; returns
    the highest load and crowd levels used. ``blockers`` (x, y) count toward x's crowd
    only; they are dealt with before x's interfering pairs (nothing can stop them)."""
    loads = {o.id: len(scene.resting_on(o.id)) for o in scene.objects}
    max_load = max([1, *(loads[o.id] for o in scene.objects if o.category is Category.DEFORMABLE)])
    crowd = {o.id: 0 for o in scene.objects}
    for a, b in sorted(tuple(sorted(p)) for p in pairs):
        crowd[a] += 1
        crowd[b] += 1
        init.add(("interferes", pddl_name(a), pddl_name(b)))
        init.add(("interferes", pddl_name(b), pddl_name(a)))
    for x, y in blockers:
        crowd[x] += 1
        init.add(("blocks", pddl_name(y), pddl_name(x)))
    left = dict(crowd)
    for x, y in blockers:
        init.add(("from-slot", pddl_name(x), pddl_name(y), f"d{left[x]}"))
        left[x] -= 1
    for a, b in separation_order(scene, pairs):
        slot_a, slot_b = f"d{left[a]}", f"d{left[b]}"
        # One push direction suffices unless one of them can carry a load (a book):
        # the push-apart primitive tries pushing either object.
        init.add(("push-slot", pddl_name(a), pddl_name(b), slot_a, slot_b))
        if Kind.BOOK in (scene.get(a).kind, scene.get(b).kind):
            init.add(("push-slot", pddl_name(b), pddl_name(a), slot_b, slot_a))
        left[a] -= 1
        left[b] -= 1
    max_crowd = max([0, *crowd.values()])
    init.add(("may-load", TABLE, "many"))
    for obj in scene.objects:
        name = pddl_name(obj.id)
        init.add(("load", name, _level(loads[obj.id])))
        init.add(("crowd", name, f"d{crowd[obj.id]}"))
        if obj.support != HOLDER:
            init.add(("may-rest", name, pddl_name(obj.support)))
            if obj.category is not Category.SMALL:
                init.add(("may-rest", name, TABLE))
        init.update(("may-load", name, _level(k)) for k in range(1, loads[obj.id] + 1))
        if obj.category is Category.DEFORMABLE:
            placed = obj.id in stack.stacked or (obj.id in stack.aside and obj.support == TABLE)
            if obj.id in stack.stacked:
                init.add(("in-stack", name))
            init.add(("settled", name) if placed else ("unstacked", name))
            if is_neat(scene, obj) and placed:
                init.add(("neat", name))
    init.update(("may-stack", pddl_name(u), pddl_name(v)) for u, v in may_stack_pairs(scene, stack))
    if stack.top is not None:
        init.add(("stack-top", pddl_name(stack.top)))
    for k in range(1, max_load + 1):
        init.add(("next", _level(k), _level(k - 1)))
    for k in range(1, max_crowd + 1):
        init.add(("dnext", f"d{k}", f"d{k - 1}"))
    return max_load, max_crowd


def _level(k: int) -> str:
    return f"l{k}"


def symbolic_state(scene: Scene) -> frozenset[Atom]:
    """The scene's symbolic state: the initial atoms of its grounding."""
    return ground(scene).init
