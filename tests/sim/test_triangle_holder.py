"""The rulers study's 30° triangle on the table, rolled out in pybullet: push-grasped,
pinched near a corner, carried hanging and lowered into the holder corner first."""

from __future__ import annotations

from desk_tamp.sim.experiments import primitives_bench as pb
from desk_tamp.sim.experiments.trial import run_trial


def test_the_study_triangle_ends_in_the_holder():
    (spec,) = pb.primitive_trials(studies=("rulers",), trials=1, rulers=("triangle 30°",),
                                  surfaces=("table",))
    record = run_trial(spec)
    assert record["outcome"] == "success", record["outcome"]
    assert record["scene_score"] == 1.0
