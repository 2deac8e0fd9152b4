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

from desk_tamp.errors import GoalError
from desk_tamp.geometry import polygon_distance, signed_area, wrap_angle
from desk_tamp.scene.model import HOLDER, TABLE, Category, Kind, Scene, SceneObject
from desk_tamp.symbolic.pddl import Atom, atom_text, desk_domain
from desk_tamp.symbolic.push_paths import MAX_WAITS, PushPath, choose_push_path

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


def pddl_name(object_id: str) -> str:
    """The PDDL name of a scene id (PDDL is case-blind; ids are unique ignoring case)."""
    return object_id.lower()


@dataclass(frozen=True)
class StackPlan:
    """How the sheets will be stacked: the base, the sheets already stacked on it, the rest."""

    base: str | None
    stacked: tuple[str, ...]
    movers: frozenset[str]

    @property
    def top(self) -> str | None:
        """The current top of the stack."""
        return self.stacked[-1] if self.stacked else None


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


def plan_stack(scene: Scene) -> StackPlan:
    """Choose the stack's base and which sheets must still move onto it.

    Books go below papers. The base is the sheet on the table with the tallest
    well-formed stack already on it, then the largest footprint. With several
    sheets but no book, papers are stacked on a base paper.
    """
    sheets = [o for o in scene.of_category(Category.DEFORMABLE)]
    if not sheets:
        return StackPlan(base=None, stacked=(), movers=frozenset())
    if len(sheets) == 1:
        return StackPlan(base=sheets[0].id, stacked=(sheets[0].id,), movers=frozenset())
    base_kind = Kind.BOOK if any(s.kind is Kind.BOOK for s in sheets) else Kind.PAPER
    books_total = sum(s.kind is Kind.BOOK for s in sheets)

    def chain(base: SceneObject) -> list[SceneObject]:
        members = [base]
        while True:
            above = [o for o in scene.resting_on(members[-1].id)
                     if o.category is Category.DEFORMABLE]
            if len(above) != 1:
                return members
            nxt = above[0]
            books_in = sum(m.kind is Kind.BOOK for m in members)
            # A paper may join only once every book is in; a book never goes on a paper.
            if nxt.kind is Kind.PAPER and books_in < books_total:
                return members
            if nxt.kind is Kind.BOOK and members[-1].kind is Kind.PAPER:
                return members
            members.append(nxt)

    candidates = [s for s in sheets if s.kind is base_kind and s.support == TABLE]
    candidates = candidates or [s for s in sheets if s.kind is base_kind]
    order = {o.id: i for i, o in enumerate(scene.objects)}
    best = max(candidates, key=lambda s: (len(chain(s)), signed_area(s.footprint), -order[s.id]))
    stacked = tuple(m.id for m in chain(best))
    return StackPlan(base=best.id, stacked=stacked,
                     movers=frozenset(s.id for s in sheets) - set(stacked))


def interfering_pairs(scene: Scene) -> set[frozenset[str]]:
    """Pairs of objects closer than NEIGHBOUR_DISTANCE_M that hinder each other's grasp.

    Papers are left out (a 0.1 mm sheet does not stop fingertips or pushes), as are
    objects in the holder and pairs where one rests, directly or not, on the other.
    """
    free = [o for o in scene.objects if o.support != HOLDER and o.kind is not Kind.PAPER]
    pairs: set[frozenset[str]] = set()
    for i, a in enumerate(free):
        chain_a = scene.supports_chain(a.id)
        for b in free[i + 1:]:
            # Bounding circles first: most pairs are far apart.
            reach = _radius(a) + _radius(b) + NEIGHBOUR_DISTANCE_M
            if math.dist((a.pose.x_m, a.pose.y_m), (b.pose.x_m, b.pose.y_m)) > reach:
                continue
            if b.id in chain_a or a.id in scene.supports_chain(b.id):
                continue
            if polygon_distance(a.footprint, b.footprint) < NEIGHBOUR_DISTANCE_M:
                pairs.add(frozenset((a.id, b.id)))
    return pairs


def _radius(obj: SceneObject) -> float:
    return 0.5 * math.hypot(obj.size.length_m, obj.size.width_m)


def default_goal(scene: Scene, stack: StackPlan) -> frozenset[Atom]:
    """The paper's goal generalized to any mix of objects.

    Small objects and rulers in the holder; books stacked with paper on top; with
    several papers and no book, the papers stacked; a lone sheet square with the desk.
    """
    goal: set[Atom] = set()
    for obj in scene.objects:
        name = pddl_name(obj.id)
        if obj.category is not Category.DEFORMABLE:
            goal.add(("in-holder", name))
        elif stack.base is not None and len(stack.stacked) + len(stack.movers) == 1:
            goal.add(("neat", name))
        elif obj.id != stack.base:
            goal.update({("in-stack", name), ("neat", name)})
    return frozenset(goal)


def _checked_goal(scene: Scene, atoms: tuple[tuple[str, ...], ...]) -> frozenset[Atom]:
    domain = desk_domain()
    names = {pddl_name(o.id) for o in scene.objects} | set(domain.constants)
    goal: set[Atom] = set()
    for i, atom in enumerate(atoms):
        pred, *args = (part.lower() for part in atom)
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


def ground(scene: Scene) -> Grounding:
    """Ground ``scene`` into problem objects, initial atoms and goal atoms."""
    stack = plan_stack(scene)
    init: set[Atom] = {("load", TABLE, "many"), ("next", "many", "many"), ("moved-away", TABLE)}
    notes: list[str] = []
    pairs = interfering_pairs(scene)
    paths: dict[str, PushPath] = {}

    for obj in scene.objects:
        name = pddl_name(obj.id)
        if obj.support == HOLDER:
            init.add(("in-holder", name))
        else:
            init.add(("on", name, pddl_name(obj.support)))
        if obj.category is Category.RIGID and obj.support != HOLDER:
            support = scene.get(obj.support) if obj.support != TABLE else None
            on_table_sheet = support is not None and support.kind is Kind.PAPER \
                and support.support == TABLE
            if support is None or on_table_sheet:
                path = choose_push_path(scene, obj, stack.movers)
                if path is None:
                    notes.append(f"{obj.id}: no usable push path to a table edge (each edge "
                                 "is out of reach, behind the pen holder, blocked by a sheet "
                                 "that stays, or behind more than three sheets)")
                else:
                    paths[obj.id] = path
                    blockers = [*path.sheet_blockers, *path.small_blockers]
                    waits = [pddl_name(b) for b in blockers[:MAX_WAITS]]
                    waits += [TABLE] * (MAX_WAITS - len(waits))
                    init.add(("push-ready", name, *waits))
                    # Beyond the wait slots, and for rulers, the blocker is pushed aside.
                    pushed_aside = [*blockers[MAX_WAITS:], *path.rigid_blockers]
                    pairs.update(frozenset((obj.id, b)) for b in pushed_aside)
            elif support.kind is Kind.PAPER:
                notes.append(f"{obj.id}: lies on paper {support.id} that is not on the table; "
                             "only a paper on the table can have a ruler slid off it")

    loads = {o.id: len(scene.resting_on(o.id)) for o in scene.objects}
    max_load = max([1, *(loads[o.id] for o in scene.objects if o.category is Category.DEFORMABLE)])
    crowd = {o.id: 0 for o in scene.objects}
    for pair in pairs:
        a, b = sorted(pair)
        crowd[a] += 1
        crowd[b] += 1
        for x, y in ((a, b), (b, a)):
            init.add(("near", pddl_name(x), pddl_name(y)))
            init.add(("interferes", pddl_name(x), pddl_name(y)))
    max_crowd = max([0, *crowd.values()])

    init.add(("may-load", TABLE, "many"))
    for obj in scene.objects:
        name = pddl_name(obj.id)
        init.add(("load", name, _level(loads[obj.id])))
        init.add(("crowd", name, f"d{crowd[obj.id]}"))
        if obj.support != HOLDER:
            init.add(("may-rest", name, pddl_name(obj.support)))
            if obj.kind is Kind.PAPER or obj.category is Category.RIGID:
                init.add(("may-rest", name, TABLE))
        init.update(("may-load", name, _level(k)) for k in range(1, loads[obj.id] + 1))
        init.update(("may-crowd", name, f"d{k}") for k in range(1, crowd[obj.id] + 1))
        if obj.category is Category.DEFORMABLE:
            if obj.id in stack.movers:
                init.add(("unstacked", name))
            else:
                init.add(("in-stack", name))
            if is_neat(scene, obj) and obj.id not in stack.movers:
                init.add(("neat", name))
    if stack.top is not None:
        init.add(("stack-top", pddl_name(stack.top)))
    for k in range(1, max_load + 1):
        init.add(("next", _level(k), _level(k - 1)))
    for k in range(1, max_crowd + 1):
        init.add(("dnext", f"d{k}", f"d{k - 1}"))

    objects = [(pddl_name(o.id), pddl_type(o)) for o in scene.objects]
    objects += [(_level(k), "level") for k in range(2, max_load + 1)]
    objects += [(f"d{k}", "degree") for k in range(1, max_crowd + 1)]
    goal = (_checked_goal(scene, scene.goal) if scene.goal is not None
            else default_goal(scene, stack))
    return Grounding(scene_name=scene.name, objects=tuple(objects), init=frozenset(init),
                     goal=goal, stack=stack, push_paths=MappingProxyType(paths),
                     notes=tuple(notes))


def _level(k: int) -> str:
    return f"l{k}"


def symbolic_state(scene: Scene) -> frozenset[Atom]:
    """The scene's symbolic state: the initial atoms of its grounding."""
    return ground(scene).init
