"""The rulers study's 30° triangle, rolled out in pybullet: push-grasped, pinched near a
corner, carried hanging and lowered into the holder corner first.

On a book (seed 0) it ends in the holder: the far long edge's hang, 36 mm deep, goes
before the nearer edge's 24 mm one (which fell out over the rim). On the table (seed 0)
the pinch lifts it; whether it then stays in the cup varies from seed to seed (2 of 3 in
the study), so only the lift is asserted there.
"""

from __future__ import annotations

from desk_tamp.sim.experiments import primitives_bench as pb
from desk_tamp.sim.experiments.trial import run_trial


def _record(surface: str) -> dict:
    (spec,) = pb.primitive_trials(studies=("rulers",), trials=1, rulers=("triangle 30°",),
                                  surfaces=(surface,))
    return run_trial(spec)


def test_the_study_triangle_on_a_book_ends_in_the_holder():
    record = _record("book")
    assert record["outcome"] == "success", record["outcome"]
    assert record["scene_score"] == 1.0


def test_the_study_triangle_on_the_table_is_pinched_and_lifted():
    record = _record("table")
    assert pb.lifted(record), record["actions"]
    assert record["outcome"] != "grasp"
