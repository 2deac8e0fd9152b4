"""Refinement coverage in CI: 10 seeded random varied desks, planned and refined end to end.

The CI share of ``desk-tamp bench coverage`` (without ``--symbolic-only``): small desks
(1-8 objects) keep its runtime to a few minutes. Every desk either refines, or fails with
a reason that names the action, its objects and why; and at least ``REFINED_AT_LEAST``
of the 10 refine (the share measured on this branch; the issue's target is 98 %).
"""

from __future__ import annotations

import pytest

from desk_tamp.bench.coverage import desk_specs, run_desk

DESKS = desk_specs(desks=10, objects=(1, 8), seed=0)
REFINED_AT_LEAST = 6
"""Measured on this branch: 6 of these 10 refine. The four others: three contact grasps
of an item beside the pen holder whose contents rise above it (the hand or upper arm
hits the holder in every holder direction and wrist), and an A3 sheet with no free
table spot to be laid aside on (``set-paper-aside`` says so)."""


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
