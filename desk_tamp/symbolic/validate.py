"""An independent step function over ground atoms: replays a plan against the domain.

It uses our own PDDL reader (``desk_tamp.symbolic.pddl``), not the planner's
grounding, so a planner bug cannot vouch for its own plan.
"""

from __future__ import annotations

from dataclasses import dataclass

from desk_tamp.errors import InvalidStepError
from desk_tamp.symbolic.pddl import Atom, Domain, atom_text, desk_domain
from desk_tamp.symbolic.planner import PlanStep


@dataclass(frozen=True)
class Replay:
    """The result of replaying a plan: the final state, and the first failure if any."""

    valid: bool
    goal_reached: bool
    final_state: frozenset[Atom]
    failed_step: int | None = None
    reason: str = ""


def apply_step(
    domain: Domain,
    state: frozenset[Atom],
    step: PlanStep,
    *,
    types: dict[str, str],
) -> frozenset[Atom]:
    """Apply one ground action to ``state``; :class:`InvalidStepError` names what does not hold.

    ``types`` maps every object and constant name to its type.
    """
    if step.action not in domain.actions:
        raise InvalidStepError(f"unknown action {step.action!r}")
    schema = domain.actions[step.action]
    if len(step.args) != len(schema.parameters):
        raise InvalidStepError(f"{step.action} takes {len(schema.parameters)} arguments, "
                         f"got {len(step.args)}")
    binding: dict[str, str] = {}
    for (var, allowed), arg in zip(schema.parameters, step.args, strict=True):
        kind = types.get(arg)
        if kind is None:
            raise InvalidStepError(f"unknown object {arg!r}")
        if not any(domain.is_subtype(kind, t) for t in allowed):
            raise InvalidStepError(f"{arg!r} is a {kind}, but {var} must be {' or '.join(allowed)}")
        binding[var] = arg

    def bind(atom: tuple[str, ...]) -> Atom:
        return (atom[0], *(binding.get(term, term) for term in atom[1:]))

    missing = [bind(a) for a in schema.precondition if bind(a) not in state]
    if missing:
        raise InvalidStepError("precondition " + ", ".join(atom_text(a) for a in missing)
                         + " does not hold")
    deleted = {bind(a) for a in schema.delete}
    added = {bind(a) for a in schema.add}
    # STRIPS semantics: deletes first, then adds (an atom both deleted and added stays).
    return frozenset((state - deleted) | added)


def replay(
    plan: tuple[PlanStep, ...],
    *,
    init: frozenset[Atom],
    goal: frozenset[Atom],
    objects: tuple[tuple[str, str], ...],
    domain: Domain | None = None,
) -> Replay:
    """Replay ``plan`` from ``init``; report validity and whether ``goal`` holds at the end."""
    domain = domain or desk_domain()
    types = dict(domain.constants)
    types.update(dict(objects))
    state = init
    for i, step in enumerate(plan):
        try:
            state = apply_step(domain, state, step, types=types)
        except InvalidStepError as err:
            return Replay(valid=False, goal_reached=False, final_state=state, failed_step=i,
                          reason=f"step {i + 1} ({step}): {err}")
    unmet = sorted(goal - state)
    if unmet:
        return Replay(valid=True, goal_reached=False, final_state=state,
                      reason="goal not reached: " + ", ".join(atom_text(a) for a in unmet))
    return Replay(valid=True, goal_reached=True, final_state=state)
