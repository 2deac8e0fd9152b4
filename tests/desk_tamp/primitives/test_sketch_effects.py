"""Sketches keep the symbolic and the geometric layer in step.

Each sketch names the scene it intends to leave (``Sketch.result_scene``); grounding that
scene must give what the PDDL action promises: every atom the action adds holds, and
every atom it deletes (and does not add back) no longer holds. Only ``moved-away`` is
exempt: it is planner bookkeeping (an object no longer where it blocked a push path),
which the grounding of a fresh scene never asserts, because a fresh scene lists only the
objects that block. Replayed over every built-in scene's plan with each action's first
sketch, as refinement would try it first.
"""

from __future__ import annotations

import pytest

from desk_tamp.primitives.base import Sketch
from desk_tamp.primitives.registry import DEFAULT_PRIMITIVE_PARAMS, sketches_for
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene
from desk_tamp.symbolic.grounding import ground
from desk_tamp.symbolic.pddl import atom_text, desk_domain
from desk_tamp.symbolic.solve import plan_scene
from desk_tamp.symbolic.validate import apply_step

BOOKKEEPING = frozenset({"moved-away"})
"""Predicates the grounding of a scene does not derive (see the module note)."""


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_each_first_sketch_leaves_a_scene_that_grounds_to_the_actions_effects(name):
    domain = desk_domain()
    scene = builtin_scene(name)
    planned = plan_scene(scene)
    assert planned.result.solved, planned.result.reason
    grounding = ground(scene)
    types = dict(domain.constants) | dict(grounding.objects)
    state, current, checked = grounding.init, scene, 0
    for index, step in enumerate(planned.result.plan):
        offered = sketches_for(step, current, ground(current), params=DEFAULT_PRIMITIVE_PARAMS)
        sketch = next((s for s in offered if isinstance(s, Sketch)), None)
        if sketch is None:  # no alternative here (refinement replans around it): stop
            break
        expected = apply_step(domain, state, step, types=types)
        grounded = ground(sketch.result_scene).init
        added = {a for a in expected - state if a[0] not in BOOKKEEPING}
        deleted = {a for a in state - expected if a[0] not in BOOKKEEPING}
        where = f"action {index + 1} ({step}), {sketch.variant}"
        assert not added - grounded, (
            f"{where}: the sketch's scene lacks {sorted(map(atom_text, added - grounded))}")
        assert not deleted & grounded, (
            f"{where}: the sketch's scene still has {sorted(map(atom_text, deleted & grounded))}")
        state, current, checked = expected, sketch.result_scene, checked + 1
    if checked == 0:
        pytest.skip(f"{name}: its first action ({planned.result.plan[0]}) offers no sketch "
                    "(refinement replans around it)")
