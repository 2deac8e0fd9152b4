"""Judging an observed desk: per-action expected effects and the final verdict.

Both judgements read only Scenes — the simulated state read back, or what a camera
saw — and ground them with the same code that grounds any scene
(:func:`desk_tamp.symbolic.grounding.ground`), then compare atoms; they never look at
what a plan intended beyond the domain's own effect lists.

Only the *physical* predicates are checked: ``on``, ``in-holder``, ``interferes`` and
``neat``. The others (``load``, ``crowd``, ``stack-top``, ``moved-away`` …) are the
planner's bookkeeping and follow from those.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass
from enum import StrEnum

from desk_tamp.scene.model import HOLDER, TABLE, Category, Scene
from desk_tamp.symbolic.grounding import ground, is_neat, plan_stack
from desk_tamp.symbolic.names import pddl_name
from desk_tamp.symbolic.pddl import Atom, atom_text, desk_domain
from desk_tamp.symbolic.planner import PlanStep

PHYSICAL_PREDICATES = frozenset({"on", "in-holder", "interferes", "neat"})
"""Predicates an observed state can confirm or refute."""


def observed_atoms(scene: Scene) -> frozenset[Atom]:
    """The physical atoms of ``scene``'s grounding (what the state shows).

    The scene's goal override plays no part: an object it names may have left the
    observed scene (fallen off the table), which is for the verdict to say.
    """
    shown = ground(dataclasses.replace(scene, goal=None))
    return frozenset(a for a in shown.init if a[0] in PHYSICAL_PREDICATES)


def expected_effects(step: PlanStep) -> tuple[frozenset[Atom], frozenset[Atom]]:
    """``(must_hold, must_not_hold)``: the physical add and delete effects of ``step``."""
    domain = desk_domain()
    schema = domain.actions[step.action]
    binding = {var: arg for (var, _), arg in zip(schema.parameters, step.args, strict=True)}

    def bind(atom: tuple[str, ...]) -> Atom:
        return (atom[0], *(binding.get(term, term) for term in atom[1:]))

    add = {bind(a) for a in schema.add if a[0] in PHYSICAL_PREDICATES}
    delete = {bind(a) for a in schema.delete if a[0] in PHYSICAL_PREDICATES} - add
    return frozenset(add), frozenset(delete)


def _step_names(step: PlanStep) -> frozenset[str]:
    return frozenset(step.args)


def _support_atoms(atoms: Iterable[Atom], name: str) -> frozenset[Atom]:
    return frozenset(a for a in atoms if a[0] in ("on", "in-holder") and a[1] == name)


def without_unsupported(atoms: Iterable[Atom], unsupported: Iterable[str]) -> frozenset[Atom]:
    """``atoms`` less those about an object that rests on nothing (held, in the air): the
    read-back Scene gives such an object a stand-in support, which proves nothing."""
    names = {pddl_name(o) for o in unsupported}
    return frozenset(a for a in atoms if len(a) < 2 or a[1] not in names)


def check_action(
    step: PlanStep, *, before: Scene, after: Scene, off_table: Iterable[str] = (),
    unsupported: Iterable[str] = (),
) -> tuple[str, ...]:
    """What went wrong with ``step``, judged from the states before and after it.

    Empty when the physical add effects hold, the delete effects are gone, nothing
    fell off the table or rests on nothing (``unsupported``: held, in the air), and no
    object outside the action changed what it rests on. Each mismatch is one readable
    line.
    """
    fallen = sorted(off_table)
    problems = [f"{oid} fell off the table" for oid in fallen]
    problems += [f"{oid} rests on nothing (held or in the air)" for oid in sorted(unsupported)]
    observed = without_unsupported(observed_atoms(after), unsupported)
    must_hold, must_not_hold = expected_effects(step)
    problems += [f"expected {atom_text(a)}, not observed" for a in sorted(must_hold)
                 if a not in observed]
    problems += [f"expected {atom_text(a)} to end, still observed" for a in sorted(must_not_hold)
                 if a in observed]
    involved = _step_names(step)
    prior = observed_atoms(before)
    fallen_names = {pddl_name(o) for o in fallen}
    for obj in after.objects:
        name = pddl_name(obj.id)
        if name in involved or name in fallen_names or obj.id not in before:
            continue
        was, now = _support_atoms(prior, name), _support_atoms(observed, name)
        if was != now:
            problems.append(f"{obj.id} was disturbed: "
                            f"{_describe(was)} before, {_describe(now)} after")
    return tuple(problems)


def _describe(atoms: frozenset[Atom]) -> str:
    return ", ".join(atom_text(a) for a in sorted(atoms)) or "no support"


class EndPlacement(StrEnum):
    """Where an object ended, in the words of the verdict (the report's; the simulator's
    read-back has its own ``desk_tamp.sim.readback.Placement``: what an object rests on)."""

    IN_HOLDER = "in the holder"
    STACKED = "stacked"
    ALIGNED = "aligned"
    ON_TABLE = "on the table"
    ON_OBJECT = "on another object"
    OFF_TABLE = "off the table"
    ON_NOTHING = "on nothing (held or in the air)"


@dataclass(frozen=True)
class ObjectVerdict:
    """One object's end state: where it is, on what, and whether its goal atoms hold."""

    id: str
    placement: EndPlacement
    support: str | None
    goal_met: bool
    missing: tuple[str, ...]


@dataclass(frozen=True)
class Verdict:
    """The final judgement: tidy when every goal atom holds in the observed state."""

    tidy: bool
    objects: tuple[ObjectVerdict, ...]
    missing_goal: tuple[str, ...]

    def summary(self) -> str:
        """One line: TIDY or NOT TIDY with the count of unmet goal atoms."""
        if self.tidy:
            return "TIDY: every goal atom holds in the observed state"
        return (f"NOT TIDY: {len(self.missing_goal)} goal atom(s) do not hold "
                f"({', '.join(self.missing_goal)})")


def _placement(scene: Scene, object_id: str, stacked: frozenset[str]) -> EndPlacement:
    obj = scene.get(object_id)
    if obj.support == HOLDER:
        return EndPlacement.IN_HOLDER
    if obj.category is Category.DEFORMABLE:
        if object_id in stacked and obj.support != TABLE:
            return EndPlacement.STACKED
        if is_neat(scene, obj):
            return EndPlacement.ALIGNED
    return EndPlacement.ON_TABLE if obj.support == TABLE else EndPlacement.ON_OBJECT


def judge(original: Scene, final: Scene, *, off_table: Iterable[str] = (),
          unsupported: Iterable[str] = ()) -> Verdict:
    """Judge the final observed state ``final`` against ``original``'s goal.

    The goal is the one grounding gives the original scene (its explicit goal, or the
    default: items in the holder, sheets stacked and square). It is evaluated on the
    grounding of ``final``; objects in ``off_table`` are missing from ``final`` and
    fail every goal atom that names them, and so do objects that rest on nothing
    (``unsupported``: held by the gripper, in the air).
    """
    goal = ground(original).goal
    state = (ground(dataclasses.replace(final, goal=None)).init if final.objects
             else frozenset())
    state = without_unsupported(state, unsupported)
    missing_atoms = sorted(a for a in goal if a not in state)
    stack = plan_stack(final)
    stacked = frozenset(stack.stacked) if len(stack.stacked) > 1 else frozenset()
    fallen = set(off_table)
    resting_on_nothing = set(unsupported)
    verdicts = []
    for obj in original.objects:
        name = pddl_name(obj.id)
        missing = tuple(atom_text(a) for a in missing_atoms if name in a[1:])
        if obj.id in fallen or obj.id not in final:
            verdicts.append(ObjectVerdict(obj.id, EndPlacement.OFF_TABLE, None, False, missing))
            continue
        now = final.get(obj.id)
        if obj.id in resting_on_nothing:
            verdicts.append(ObjectVerdict(obj.id, EndPlacement.ON_NOTHING, None, False, missing))
            continue
        verdicts.append(ObjectVerdict(obj.id, _placement(final, obj.id, stacked), now.support,
                                      not missing, missing))
    return Verdict(tidy=not missing_atoms and not fallen, objects=tuple(verdicts),
                   missing_goal=tuple(atom_text(a) for a in missing_atoms))
