"""The explicit map from PDDL action names to primitive functions, and their parameters.

Every primitive takes a frozen ``Params`` value whose defaults come from the paper (or
its released code). :class:`PrimitiveParams` bundles one of each; refinement passes the
matching one to every primitive it calls, so a study varies a parameter with
``dataclasses.replace`` on this bundle (e.g. ``replace(params, contact_grasp=
replace(params.contact_grasp, grasp_depth_factor=0.5))``) and nothing is patched.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from desk_tamp.errors import PrimitiveError
from desk_tamp.primitives import (
    contact_grasp,
    paper_grasp,
    pry_aside,
    pry_grasp,
    push_apart,
    push_grasp,
    push_model,
    reorient,
    slide_off_paper,
)
from desk_tamp.primitives.base import Rejection, Sketch
from desk_tamp.primitives.push_grasp_poses import PushGraspParams
from desk_tamp.scene.model import Scene
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep


@dataclass(frozen=True)
class PrimitiveParams:
    """One parameter value per primitive family (each a frozen dataclass, the paper's
    defaults); field names are what :data:`PRIMITIVE_OF_ACTION` refers to."""

    contact_grasp: contact_grasp.ContactGraspParams = contact_grasp.DEFAULT_CONTACT_GRASP_PARAMS
    push_grasp: PushGraspParams = push_grasp.DEFAULT_PUSH_GRASP_PARAMS
    separating_push: push_model.SeparatingPushParams = (
        push_model.DEFAULT_SEPARATING_PUSH_PARAMS)
    pry: pry_grasp.PryParams = pry_grasp.DEFAULT_PRY_PARAMS
    paper: paper_grasp.PaperGraspParams = paper_grasp.DEFAULT_PAPER_GRASP_PARAMS
    reorient: reorient.ReorientParams = reorient.DEFAULT_REORIENT_PARAMS


DEFAULT_PRIMITIVE_PARAMS = PrimitiveParams()
"""Every primitive with the paper's parameters."""

PrimitiveFunction = Callable[..., Iterator[Sketch | Rejection]]

PRIMITIVE_OF_ACTION: MappingProxyType[str, tuple[PrimitiveFunction, str]] = MappingProxyType({
    "contact-grasp": (contact_grasp.contact_grasp, "contact_grasp"),
    "push-grasp-table-edge": (push_grasp.push_grasp_table_edge, "push_grasp"),
    "push-grasp-book-edge": (push_grasp.push_grasp_book_edge, "push_grasp"),
    "slide-off-paper": (slide_off_paper.slide_off_paper, "separating_push"),
    "push-apart": (push_apart.push_apart, "separating_push"),
    "push-apart-from": (push_apart.push_apart_from, "separating_push"),
    "pry-and-stack": (pry_grasp.pry_and_stack, "pry"),
    "pry-aside": (pry_aside.pry_aside, "pry"),
    "place-paper": (paper_grasp.place_paper, "paper"),
    "set-paper-aside": (paper_grasp.set_paper_aside, "paper"),
    "reorient": (reorient.reorient, "reorient"),
    "reorient-stack": (reorient.reorient, "reorient"),
})
"""PDDL action name -> (primitive function, the :class:`PrimitiveParams` field it takes)."""


def primitive_for(action: str) -> PrimitiveFunction:
    """The primitive function that refines ground actions named ``action``."""
    try:
        return PRIMITIVE_OF_ACTION[action][0]
    except KeyError:
        raise PrimitiveError(f"no primitive refines the action {action!r}; known: "
                            f"{', '.join(PRIMITIVE_OF_ACTION)}") from None


def params_for(action: str, params: PrimitiveParams = DEFAULT_PRIMITIVE_PARAMS) -> Any:
    """The parameter value of ``params`` that the primitive of ``action`` takes."""
    try:
        return getattr(params, PRIMITIVE_OF_ACTION[action][1])
    except KeyError:
        raise PrimitiveError(f"no primitive refines the action {action!r}; known: "
                            f"{', '.join(PRIMITIVE_OF_ACTION)}") from None


def sketches_for(step: PlanStep, scene: Scene, grounding: Grounding, *,
                 params: PrimitiveParams = DEFAULT_PRIMITIVE_PARAMS
                 ) -> Iterator[Sketch | Rejection]:
    """The sketches of ``step`` from its primitive (and any Rejection it yields), called
    with its parameters."""
    return primitive_for(step.action)(step, scene, grounding, params=params_for(step.action,
                                                                                params))
