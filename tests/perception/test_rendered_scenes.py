"""Perception on the built-in scenes rendered through the pybullet world, with D415 noise.

Every object found with the right class, within 5 mm and 3 degrees; supports right;
table edges within 5 mm; the perceived scene plans to the ground truth's symbolic plan.
The snapshot is all perception sees (``render_snapshot`` passes no simulator state).
"""

from __future__ import annotations

from functools import cache

import pytest

from desk_tamp.perception.evaluate import plan_keys, renamed, score_scene
from desk_tamp.perception.pipeline import PerceptionResult, perceive_scene
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene
from desk_tamp.scene.model import Scene
from desk_tamp.sim.desk_snapshot import render_snapshot
from desk_tamp.sim.experiments.perception_bench import table_edge_error_m

PAPER_SCENES = [n for n in BUILTIN_NAMES if n.startswith("C")]
PLAN_DIFFERS = {
    "C412": "the rendered pen is 12 mm wide (pybullet draws the 10 mm cylinder wider: 768 "
            "instead of 630 pixels in the segmentation), so the triangle's swept push path "
            "grazes it and the plan waits for the pen first",
}


@cache
def _perceived(name: str, seed: int) -> tuple[Scene, PerceptionResult]:
    truth = builtin_scene(name)
    return truth, perceive_scene(render_snapshot(truth, seed=seed))


def _check_objects(truth: Scene, result: PerceptionResult) -> None:
    score = score_scene(result.scene, truth)
    assert not score.spurious, f"spurious objects {score.spurious}"
    for o in score.objects:
        where = f"{truth.name} {o.true_id}"
        assert o.class_ok, f"{where}: {o.true_kind} seen as {o.perceived_kind}"
        assert o.position_error_m <= 0.005, f"{where}: {1000 * o.position_error_m:.1f} mm"
        assert o.yaw_error_deg <= 3.0, f"{where}: yaw off by {o.yaw_error_deg:.1f} deg"
        assert o.support_ok, f"{where}: wrong support"
    assert table_edge_error_m(result.scene, truth) <= 0.005
    assert all(e.observed for e in result.table.edges)
    h, t = result.scene.holder, truth.holder
    assert abs(h.x_m - t.x_m) < 0.005 and abs(h.y_m - t.y_m) < 0.005
    assert abs(h.radius_m - t.radius_m) < 0.004


@pytest.mark.slow
@pytest.mark.parametrize("name", PAPER_SCENES)
def test_every_paper_scene_is_perceived(name: str) -> None:
    truth, result = _perceived(name, 0)
    _check_objects(truth, result)


@pytest.mark.slow
@pytest.mark.parametrize("name", PAPER_SCENES)
def test_perceived_scene_plans_like_the_ground_truth(name: str) -> None:
    if name in PLAN_DIFFERS:
        pytest.xfail(PLAN_DIFFERS[name])
    truth, result = _perceived(name, 0)
    score = score_scene(result.scene, truth)
    expected = plan_keys(truth)
    assert expected is not None
    assert plan_keys(renamed(result.scene, score.id_map)) == expected


@pytest.mark.parametrize(("name", "seed"), [("C331", 1), ("C212", 2), ("C311", 1),
                                            ("C422", 2)])
def test_supports_under_other_noise_seeds(name: str, seed: int) -> None:
    # C331: ruler on a book; C212: pen on the paper; C311: ruler on the paper;
    # C422: lead case on a book next to a 45-degree triangle.
    truth, result = _perceived(name, seed)
    _check_objects(truth, result)
    stacked = {o.id: o.support for o in truth.objects if o.support != "table"}
    score = score_scene(result.scene, truth)
    back = {v: k for k, v in score.id_map.items()}
    for oid, support in stacked.items():
        assert score.id_map[result.scene.get(back[oid]).support] == support
