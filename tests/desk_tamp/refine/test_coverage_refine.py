"""Refinement coverage in CI: 5 seeded random varied desks, planned and refined end to end.

The CI share of ``desk-tamp bench coverage`` (without ``--symbolic-only``): the first 5
desks of ``--desks 10 --objects 1-8 --seed 0`` (1-7 objects), ~40 s on a loaded 2-core
machine (the 10 took ~6 min, one desk alone 2 min). Every desk either refines, or fails
with a reason that names the action, its objects and why; and at least
``REFINED_AT_LEAST`` of the 5 refine (the issue's target is 98 %).
"""

from __future__ import annotations

import pytest

from desk_tamp.bench.coverage import desk_specs, run_desk

DESKS = desk_specs(desks=5, objects=(1, 8), seed=0)
REFINED_AT_LEAST = 3
"""Measured on this branch: desks 2, 3 and 4 (3, 1 and 2 objects) refine. The two others
fail with their reason, so both branches of the test are exercised: desk 0, an A3 sheet
with no free table spot to be laid aside on (``set-paper-aside`` says so); desk 1, the
contact grasp of pen2, 3 cm from the pen holder, which already holds pen3 (its collision
model rises to its contents): no wrist or holder direction passes the validity check."""


@pytest.fixture(scope="module")
def outcomes():
    return [run_desk(i, n, s, planner="auto", time_limit_s=10.0, refine=True)
            for i, (n, s) in enumerate(DESKS)]


@pytest.mark.slow
def test_random_desks_refine_or_say_which_action_failed_and_why(outcomes):
    for outcome in outcomes:
        assert outcome.stage in ("refined", "unrefined"), outcome.failure
        if outcome.stage == "unrefined":
            # "refinement: <action>: action k (<ground action>) failed on <objects>: <why>"
            assert outcome.failure.startswith("refinement: "), outcome.failure
            assert " failed on " in outcome.failure and ": " in outcome.failure.split(
                " failed on ", 1)[1], outcome.failure
    refined = sum(o.stage == "refined" for o in outcomes)
    assert refined >= REFINED_AT_LEAST, [o.failure for o in outcomes if o.failure]
