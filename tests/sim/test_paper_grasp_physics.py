"""The paper grasp in physics: a resting sheet stays flat, fingertips pressed and closed on
it stay on top of it, the grasp lifts an 80 GSM A4 sheet and lays it on a book, and
without friction it cannot (real pybullet, the real robot)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from desk_tamp.execution.loop import ActionStatus
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.experiments.paper_model import PRESS_HOLD_S, press, press_gap_m
from desk_tamp.sim.experiments.primitives_bench import paper_scene
from desk_tamp.sim.paper import COLLISION_THICKNESS_M
from desk_tamp.sim.rollout import rollout
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import SimWorld, build_world

TABLE = {"top_z_m": 0.0, "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]}
HOLDER = {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1}
SHEET_XY_M = (0.5, 0.0)
GRASP_XY_M = (0.5, 0.01)
"""Where the tests press: the open tips land 8 mm and 9 mm from the strips' seams."""


def _sheet_world(config: SimConfig) -> SimWorld:
    """An 80 GSM A4 sheet alone on the table, long edge along world x."""
    sheet = {"id": "paper1", "kind": "paper", "gsm": 80,
             "pose": {"x_m": SHEET_XY_M[0], "y_m": SHEET_XY_M[1], "yaw_rad": 0.0},
             "size": {"length_m": 0.297, "width_m": 0.21}}
    scene = scene_from_dict({"format": "desk-tamp-scene", "version": 1, "name": "sheet",
                             "table": TABLE, "pen_holder": HOLDER, "objects": [sheet]})
    return build_world(scene, sim=Simulation(connect(), config), seed=0)


def _strip_heights_m(world: SimWorld) -> np.ndarray:
    so = world.objects["paper1"]
    bc = world.sim.bc
    return np.array([bc.getBasePositionAndOrientation(so.body_id)[0][2] if link < 0
                     else bc.getLinkState(so.body_id, link)[0][2] for link in so.link_indices])


def test_a_sheet_at_rest_stays_within_half_a_millimetre_of_flat_for_10_s():
    world = _sheet_world(SimConfig())
    flat = COLLISION_THICKNESS_M / 2.0
    worst = 0.0
    for _ in range(20):
        world.sim.settle(0.5)
        worst = max(worst, float(np.max(np.abs(_strip_heights_m(world) - flat))))
    assert worst < 0.0005
    world.sim.close()


def test_a_fingertip_pressed_onto_a_sheet_never_reaches_the_table_through_it():
    # The straight fingertips pressed 4 mm down (the slides take it) and held: every
    # contact between a fingertip and the table keeps a positive distance. (The open
    # fingers' tilted rims, as the grasp presses them, sink ~0.5 mm into the 0.5 mm strip
    # and can end at the table, -0.01 mm: docs/paper-model.md.)
    assert press_gap_m(SimConfig(), open_fingers=False, hold_s=1.5) > 0.0
    # The cause it fixes: Bullet's cold-started solver at the plain step lets the tips
    # sink through the 0.5 mm strips onto the table.
    old = SimConfig(articulated_warm_starting=0.0, paper_press_substeps=1)
    assert press_gap_m(old, open_fingers=False, hold_s=1.5) < 1e-5


@pytest.mark.slow
def test_the_open_fingertips_press_the_sheet_alike_at_every_sub_step_setting():
    # The press is the slides' springs and the bend (physical, ~1.7 N a tip, 3.2 mm of
    # slide); the sub-steps only resolve the contact. Measured: 7.1, 7.7, 7.7, 6.9 N
    # summed over the four tips at 3, 4, 6, 8 sub-steps (pybullet's raw report: 1/n).
    totals = {n: sum(press(SimConfig(paper_press_substeps=n), open_fingers=True,
                           hold_s=PRESS_HOLD_S).tip_force_n) for n in (3, 4, 6, 8)}
    assert min(totals.values()) > 0.8 * max(totals.values()), totals
    assert all(4.0 < total < 12.0 for total in totals.values()), totals


def _paper_rollout(config: SimConfig):
    scene = scene_from_dict(json.loads(json.dumps(paper_scene(80.0))))
    return rollout(scene, seed=0, config=config, max_attempts=1)


@pytest.mark.slow
def test_the_paper_grasp_lifts_an_80_gsm_a4_sheet_and_lays_it_on_the_book():
    result = _paper_rollout(SimConfig())
    (place,) = [a for a in result.actions if a.step.action == "place-paper"]
    assert place.status is ActionStatus.SUCCEEDED, place.problems
    paper = result.final_scene.get("paper1")
    book = result.final_scene.get("book1")
    assert paper.support == "book1"
    # Placed square: centred within 3 mm and 3° (measured 1.8 mm, 0.1°; opened 10 mm up
    # with the 10 mm offset measured under the old gains it ended 4.2 mm off).
    assert np.hypot(paper.pose.x_m - book.pose.x_m, paper.pose.y_m - book.pose.y_m) < 0.003
    yaw_error_rad = abs(np.remainder(paper.pose.yaw_rad - book.pose.yaw_rad + np.pi / 2, np.pi)
                        - np.pi / 2)
    assert yaw_error_rad < np.radians(3.0)


@pytest.mark.slow
def test_without_friction_the_paper_grasp_fails():
    """The fold is made by the fingertips dragging the sheet: with no friction on the
    sheet they slide over it, nothing is lifted, and the rollout says so."""
    result = _paper_rollout(SimConfig(object_friction_scale=0.0))
    place = next(a for a in result.actions if a.step.action == "place-paper")
    assert place.status is ActionStatus.FAILED
    assert result.final_scene.get("paper1").support == "table"
