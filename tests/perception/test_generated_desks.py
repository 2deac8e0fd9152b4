"""Generated desks (``desk-tamp dataset`` / ``bench perception --random``) that once failed.

Seed 0's desk 0: a white sheet on a pale desk top (only 1.28 times as bright); desks 46
and 47: a cup lit from the side on a dark table (its wall split into pieces, part of it
labelled table); desk 15: an A5 sheet nearly as large as its book (the
book's rim an L of slivers); desk 32: a light cup whose rim was read as items standing in
it; desk 40: a pen lit from the side, its highlight cutting it into two "lead cases".
Each is rendered through the pybullet world with its drawn look and D415 noise.
"""

from __future__ import annotations

import itertools
import math
from functools import cache

import pytest

from desk_tamp.dataset import generated_desks, render_desk
from desk_tamp.perception.evaluate import score_scene
from desk_tamp.perception.pipeline import PerceptionResult, perceive_scene
from desk_tamp.scene.model import HOLDER, Scene


@cache
def _perceived(index: int) -> tuple[Scene, PerceptionResult]:
    _, scene, look, seed = next(itertools.islice(generated_desks(index + 1, seed=0), index,
                                                 None))
    return scene, perceive_scene(render_desk(scene, look, seed=seed))


@pytest.mark.parametrize("index", [0, 15, 32, 40, 46, 47])
def test_generated_desk_is_perceived(index: int) -> None:
    truth, result = _perceived(index)
    score = score_scene(result.scene, truth)
    held = {o.id for o in result.scene.objects if o.support == HOLDER}
    assert not set(score.spurious) - held, score.spurious
    for o in score.objects:
        assert o.class_ok, f"{o.true_id} seen as {o.perceived_kind}"
        assert o.position_error_m <= 0.005 and o.yaw_error_deg <= 3.0, o
        assert o.support_ok, f"{o.true_id}: wrong support"
    h, t = result.scene.holder, truth.holder
    assert math.hypot(h.x_m - t.x_m, h.y_m - t.y_m) <= 0.005


# Side-lit empty cups: the rim is measured from the wall's depth (perception/detector.py,
# a1e4cd6), so it is no longer seen protruding as rulers standing in the cup.
@pytest.mark.parametrize("index", [32, 46, 47])
def test_an_empty_cup_in_side_light_holds_nothing(index: int) -> None:
    _, result = _perceived(index)
    assert not [o for o in result.scene.objects if o.support == HOLDER]
