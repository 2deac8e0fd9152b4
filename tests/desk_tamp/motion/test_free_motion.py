"""Free motion: straight-line fast path, RRTConnect around a real obstacle, failures."""

from __future__ import annotations

import time

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.motion import FreeMotionStatus, plan_free_motion, time_parameterize
from desk_tamp.robot import JointLimits, ik_closest_tcp

from .helpers import Q_HOME, Box, TableWorld, dense_states, top_down_tcp

LIMITS = JointLimits.ur5e_default()
BOX = Box((0.40, -0.08, 0.0), (0.65, 0.08, 0.30))
# The planner sees the box padded by 5 mm more than the independent check below, so the
# states between its 0.01-rad checks (< 5 mm of TCP travel from a checked one) are covered.
PLANNER_WORLD = TableWorld(boxes=(BOX,), radius_m=0.035)
CHECK_WORLD = TableWorld(boxes=(BOX,), radius_m=0.03)


def _config(x_m: float, y_m: float, z_m: float) -> np.ndarray:
    ik = ik_closest_tcp(top_down_tcp(x_m, y_m, z_m), Q_HOME)
    assert ik.q is not None
    return np.array(ik.q)


Q_A = _config(0.5, -0.3, 0.10)
Q_B = _config(0.5, 0.3, 0.10)


def _assert_dense_valid(path: np.ndarray, world: TableWorld, step_rad: float = 0.002) -> None:
    states = dense_states(path, step_rad)
    bad = [i for i, q in enumerate(states) if not world(q)]
    assert not bad, f"{len(bad)} of {len(states)} dense states invalid, first {states[bad[0]]}"


def test_straight_line_would_hit_the_box() -> None:
    assert PLANNER_WORLD(Q_A) and PLANNER_WORLD(Q_B)
    states = dense_states(np.stack([Q_A, Q_B]), 0.01)
    assert not all(CHECK_WORLD(q) for q in states)


def test_solves_around_box_and_path_is_collision_free_densely() -> None:
    result = plan_free_motion(Q_A, Q_B, is_valid=PLANNER_WORLD, limits=LIMITS, seed=1,
                              time_limit_s=2.0)
    assert result.status is FreeMotionStatus.SOLVED, result.detail
    assert not result.straight_line
    path = result.path_rad
    assert path.shape[1] == 6 and len(path) >= 3
    assert not path.flags.writeable
    np.testing.assert_allclose(path[0], Q_A, atol=1e-12)
    np.testing.assert_allclose(path[-1], Q_B, atol=1e-12)
    assert all(LIMITS.contains(q) for q in path)
    _assert_dense_valid(path, CHECK_WORLD)


def test_timed_free_motion_stays_collision_free() -> None:
    result = plan_free_motion(Q_A, Q_B, is_valid=PLANNER_WORLD, limits=LIMITS, seed=2,
                              time_limit_s=2.0)
    assert result.solved, result.detail
    timing = time_parameterize(result.path_rad, limits=LIMITS)
    assert timing.ok and timing.profile is not None, timing.detail
    q, _, _ = timing.profile.evaluate(np.linspace(0.0, timing.profile.duration_s, 4000))
    assert all(CHECK_WORLD(state) for state in q)


def test_seeded_planning_is_repeatable() -> None:
    runs = [plan_free_motion(Q_A, Q_B, is_valid=PLANNER_WORLD, limits=LIMITS, seed=7,
                             time_limit_s=2.0) for _ in range(2)]
    assert all(r.solved for r in runs), [r.detail for r in runs]
    np.testing.assert_array_equal(runs[0].path_rad, runs[1].path_rad)


def test_straight_line_fast_path_without_obstacles() -> None:
    world = TableWorld()
    result = plan_free_motion(Q_A, Q_B, is_valid=world, limits=LIMITS, seed=0)
    assert result.status is FreeMotionStatus.SOLVED and result.straight_line
    np.testing.assert_array_equal(result.path_rad, np.stack([Q_A, Q_B]))


def test_invalid_start_and_goal_are_reported() -> None:
    inside = _config(0.52, 0.0, 0.15)  # TCP inside the box
    assert not PLANNER_WORLD(inside)
    start = plan_free_motion(inside, Q_B, is_valid=PLANNER_WORLD, limits=LIMITS, seed=0)
    assert start.status is FreeMotionStatus.START_INVALID
    assert start.path_rad.shape == (0, 6)
    goal = plan_free_motion(Q_A, inside, is_valid=PLANNER_WORLD, limits=LIMITS, seed=0)
    assert goal.status is FreeMotionStatus.GOAL_INVALID
    beyond = Q_A.copy()
    beyond[2] = 3.5  # elbow limit is pi
    out = plan_free_motion(beyond, Q_B, is_valid=PLANNER_WORLD, limits=LIMITS, seed=0)
    assert out.status is FreeMotionStatus.START_INVALID and "limits" in out.detail


def _pocket(q: np.ndarray) -> bool:
    """The goal sits in a pocket enclosed by an invalid joint-space shell: no path exists."""
    d = float(np.linalg.norm(q - Q_B))
    return (d < 0.1 or d > 0.3) and CHECK_WORLD(q)


def test_time_limit_is_honoured_when_goal_is_enclosed() -> None:
    t0 = time.perf_counter()
    result = plan_free_motion(Q_A, Q_B, is_valid=_pocket, limits=LIMITS, seed=0,
                              time_limit_s=0.3, max_search_checks=10**9)
    wall = time.perf_counter() - t0
    assert result.status is FreeMotionStatus.TIMEOUT, result.detail
    assert result.cut_by_time_limit and "safety net" in result.detail
    # Generous margins: the 2-core CI machine is noisy; running on for seconds is the bug.
    assert result.planning_time_s <= 0.3 + 0.2
    assert wall <= 0.3 + 0.4


def test_the_check_budget_ends_a_hopeless_search_at_the_same_point_every_time() -> None:
    runs = [plan_free_motion(Q_A, Q_B, is_valid=_pocket, limits=LIMITS, seed=0,
                             max_search_checks=600) for _ in range(2)]
    for result in runs:
        assert result.status is FreeMotionStatus.BUDGET_EXHAUSTED, result.detail
        assert not result.cut_by_time_limit
        assert 600 <= result.search_checks < 600 + 200  # stops within one RRT iteration
    assert runs[0].search_checks == runs[1].search_checks
    assert runs[0].detail == runs[1].detail  # no wall time in the detail


def test_a_slow_machine_plans_the_same_path() -> None:
    """The budgets count checks, so a validity check of 1.5 ms (about 4x an FCL check, a
    loaded machine) changes neither the search nor the simplification. With the old clock
    budget (0.5 s, half of what the search left for simplification) the slow run came
    back unsimplified and the fast one simplified."""
    def slow(q: np.ndarray) -> bool:
        end = time.perf_counter() + 1.5e-3
        while time.perf_counter() < end:
            pass
        return PLANNER_WORLD(q)

    fast = plan_free_motion(Q_A, Q_B, is_valid=PLANNER_WORLD, limits=LIMITS, seed=3)
    loaded = plan_free_motion(Q_A, Q_B, is_valid=slow, limits=LIMITS, seed=3)
    assert fast.solved and loaded.solved, (fast.detail, loaded.detail)
    assert not fast.cut_by_time_limit and not loaded.cut_by_time_limit
    assert loaded.planning_time_s > 2 * fast.planning_time_s
    assert (fast.search_checks, fast.simplify_checks) == (loaded.search_checks,
                                                          loaded.simplify_checks)
    assert fast.simplify_checks > 0
    np.testing.assert_array_equal(fast.path_rad, loaded.path_rad)
    assert fast.detail == loaded.detail


def test_validity_errors_propagate() -> None:
    def broken(q: np.ndarray) -> bool:
        if q[0] > Q_A[0] + 0.5:
            raise ValueError("collision world exploded")
        return CHECK_WORLD(q)

    with pytest.raises(ValueError, match="exploded"):
        plan_free_motion(Q_A, Q_B, is_valid=broken, limits=LIMITS, seed=0, time_limit_s=2.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"q_start": np.zeros(5)}, "q_start"),
        ({"q_goal": [0.0] * 5 + [np.nan]}, "q_goal"),
        ({"time_limit_s": 0.0}, "time_limit_s"),
        ({"seed": -1}, "seed"),
        ({"resolution_rad": 0.0}, "resolution_rad"),
        ({"max_search_checks": 0}, "max_search_checks"),
        ({"max_simplify_checks": 1.5}, "max_simplify_checks"),
    ],
)
def test_bad_arguments_name_the_field(kwargs: dict, field: str) -> None:
    args = {"q_start": Q_A, "q_goal": Q_B, "is_valid": CHECK_WORLD, "limits": LIMITS}
    args.update(kwargs)
    with pytest.raises(InputError) as info:
        plan_free_motion(args.pop("q_start"), args.pop("q_goal"), **args)
    assert info.value.field == field
