"""The package's one exception root and its families: bad input, primitives that
cannot make sense of an action, perception that cannot read a frame, and plan steps that
do not apply."""

from __future__ import annotations


class DeskTampError(Exception):
    """Root of every error desk-tamp raises on purpose."""


class InputError(DeskTampError):
    """Bad user input: names the offending field and what would be valid.

    ``str(err)`` is a single line suitable for a CLI: ``"<field>: <problem>"``,
    prefixed with the source (a file name) when one is known.
    """

    def __init__(self, field: str, problem: str, *, source: str | None = None) -> None:
        self.field = field
        self.problem = problem
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(f"{prefix}{field}: {problem}")

    def with_source(self, source: str) -> InputError:
        """Return a copy of this error attributed to ``source`` (e.g. a file path)."""
        return type(self)(self.field, self.problem, source=source)


class SceneError(InputError):
    """A scene file or Scene value is invalid."""


class GoalError(InputError):
    """A goal atom names an unknown predicate, wrong arity, or unknown object."""


class PlannerUnavailableError(DeskTampError):
    """The requested planner backend is not installed."""


class PrimitiveError(DeskTampError):
    """A primitive cannot make sense of its action (unknown object, impossible geometry).

    The root of every primitive's errors (``PushGraspError``, ``PryGraspError``, ...).
    """


class ActionArgsError(InputError, PrimitiveError):
    """A primitive's ground action names objects it does not apply to (``field`` is
    ``"step.args"``): bad input, and a primitive error."""


class PerceptionError(DeskTampError):
    """Perception could not produce a valid scene from the snapshot (says why): no table,
    no pen holder, or perceived objects that are not a valid scene."""


class TableNotFoundError(PerceptionError):
    """No plane with enough support was found in the depth pass band."""


class InvalidStepError(DeskTampError):
    """A plan step does not apply to a symbolic state: an unknown action or object, an
    argument of the wrong type, or a precondition that does not hold."""
