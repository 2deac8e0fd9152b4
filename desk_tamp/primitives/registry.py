"""The explicit map from PDDL action names to primitive modules."""

from __future__ import annotations

from importlib import import_module

from desk_tamp.errors import DeskTampError
from desk_tamp.primitives.base import Primitive

# action name -> (module under desk_tamp.primitives, function name)
PRIMITIVE_OF_ACTION: dict[str, tuple[str, str]] = {
    "contact-grasp": ("contact_grasp", "contact_grasp"),
    "push-grasp-table-edge": ("push_grasp", "push_grasp_table_edge"),
    "push-grasp-book-edge": ("push_grasp", "push_grasp_book_edge"),
    "slide-off-paper": ("separating_push", "slide_off_paper"),
    "push-apart": ("separating_push", "push_apart"),
    "pry-and-stack": ("pry_grasp", "pry_and_stack"),
    "place-paper": ("paper_grasp", "place_paper"),
    "set-paper-aside": ("paper_grasp", "set_paper_aside"),
    "reorient": ("reorient", "reorient"),
}


def primitive_for(action: str) -> Primitive:
    """The primitive that refines ground actions named ``action``."""
    try:
        module, function = PRIMITIVE_OF_ACTION[action]
    except KeyError:
        raise DeskTampError(f"no primitive refines the action {action!r}") from None
    return getattr(import_module(f"desk_tamp.primitives.{module}"), function)
