"""Pry a book and pull it onto a free spot of the table (``pry-aside``).

The pry-grasp of :mod:`desk_tamp.primitives.pry_grasp` with the table top as its
target: the book is levered up at a long edge and pulled, as ``pry-and-stack`` pulls it
onto a book, onto a free spot of the table square with the desk (the spots of
:func:`desk_tamp.primitives.paper_grasp.aside_spots`, their footprint wholly in the
arm's reach). It frees the sheet the book lies on when the stack's top is not free to
take it, or lays aside a book too large for the stack.

The motion is exactly the pry-and-stack's, planned against a flat stand-in target at
the spot: a footprint of the book's size, its top the table's, named ``table`` so the
contacts the pull declares are the table's. ``result_scene`` is the real scene with the
book at the spot on the table.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

from desk_tamp.primitives.base import Rejection, Sketch, moved_object, object_named
from desk_tamp.primitives.paper_grasp import aside_spots, no_free_spot_reason
from desk_tamp.primitives.pry_grasp import (
    DEFAULT_PRY_PARAMS,
    PryGraspError,
    PryParams,
    pry_and_stack,
)
from desk_tamp.scene.model import TABLE, Kind, Scene, SceneObject, Size
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep

STAND_IN_THICKNESS_M = 1e-6
"""Thickness of the flat stand-in target (m): its top is the table's top."""


def pry_aside(step: PlanStep, scene: Scene, grounding: Grounding, *,
              params: PryParams = DEFAULT_PRY_PARAMS) -> Iterator[Sketch | Rejection]:
    """Sketches for ``pry-aside ?b ?from ?n ?m``: pry book ?b, pull it onto the table.

    Alternatives: the free spots nearest the book first, each with the pry-and-stack's
    alternatives (either long edge, both wrists); a :class:`Rejection` saying why when no
    table spot is free.
    """
    book = object_named(scene, step.args[0])
    if book.kind is not Kind.BOOK:
        raise PryGraspError(f"pry-aside moves a book; {book.id!r} is a {book.kind}")
    top = scene.table.top_z_m
    spots = aside_spots(scene, book, grasp_from_edge_m=0.0)
    if not spots:
        yield Rejection(action=step, reason=no_free_spot_reason(book))
        return
    for spot in spots:
        stand_in = SceneObject(id=TABLE, kind=Kind.BOOK, pose=spot,
                               size=Size(book.size.length_m, book.size.width_m,
                                         STAND_IN_THICKNESS_M),
                               support=TABLE, z_m=top - STAND_IN_THICKNESS_M)
        planned = dataclasses.replace(scene, objects=(*scene.objects, stand_in))
        as_stack = PlanStep("pry-and-stack", (step.args[0], step.args[1], TABLE,
                                              *step.args[2:]))
        result = moved_object(scene, book.id, pose=spot, support=TABLE, z_m=top)
        for sketch in pry_and_stack(as_stack, planned, grounding, params=params):
            yield Sketch(action=step,
                         variant=f"{sketch.variant}, aside at ({spot.x_m:.3f}, {spot.y_m:.3f})",
                         steps=sketch.steps, result_scene=result, carried=book.id)
