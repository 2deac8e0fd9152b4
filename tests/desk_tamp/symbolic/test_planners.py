"""Planner backends: every built-in scene plans and validates; backends agree; limits hold."""

from __future__ import annotations

import time

import pytest

from desk_tamp.scene import scene_from_dict, scene_to_dict
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene
from desk_tamp.scene.random_desk import random_desk
from desk_tamp.symbolic.fast_downward import available as fd_available
from desk_tamp.symbolic.planner import PlanStatus
from desk_tamp.symbolic.solve import plan_scene

from .helpers import desk, obj

needs_fd = pytest.mark.skipif(not fd_available(), reason="Fast Downward extra not installed")


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_every_builtin_scene_plans_and_replays_to_the_goal(name):
    result = plan_scene(builtin_scene(name))
    assert result.result.status is PlanStatus.SOLVED, (result.result.reason,
                                                        result.grounding.notes)
    assert result.replay.valid and result.replay.goal_reached, result.replay.reason
    assert not result.grounding.notes


@pytest.mark.fd
@needs_fd
@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_fast_downward_agrees_and_its_plans_validate(name):
    scene = builtin_scene(name)
    ours = plan_scene(scene)
    theirs = plan_scene(scene, planner="fd")
    assert theirs.result.status is ours.result.status
    assert theirs.replay.goal_reached, theirs.replay.reason
    assert len(ours.result.plan) <= len(theirs.result.plan) + 1


@pytest.mark.parametrize("n", [1, 3, 5, 10, 15, 20])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_desks_plan_and_validate(n, seed):
    result = plan_scene(random_desk(n, seed=seed))
    if result.grounding.notes:
        # A desk can be honestly unsolvable (e.g. a ruler with no usable push path);
        # then the planner must say so, not invent a plan.
        assert result.result.status is PlanStatus.UNSOLVABLE
        return
    assert result.result.solved, result.result.reason
    assert result.replay.goal_reached, result.replay.reason


def test_most_random_desks_are_solvable():
    solved = sum(plan_scene(random_desk(12, seed=s)).result.solved for s in range(10))
    assert solved >= 8


@pytest.mark.parametrize("planner", ["pyperplan", pytest.param("fd", marks=[pytest.mark.fd,
                                                                            needs_fd])])
def test_unreachable_goal_is_reported_unsolvable(planner):
    scene = desk(obj("book1", "book", 0.5, 0.0), obj("pen1", "pen", 0.4, 0.2),
                 goal=[["in-holder", "pen1"], ["stack-top", "pen1"]])
    result = plan_scene(scene, planner=planner)
    assert result.result.status is PlanStatus.UNSOLVABLE
    assert result.result.reason and result.result.plan == ()


def test_a_book_in_a_rulers_only_push_path_is_pushed_aside_first():
    # On a desk larger than the arm's reach, three edges are out of reach and the lone
    # book (which stays where it is) lies between the ruler and the fourth: the book is
    # pushed aside before the push-grasp.
    scene = desk(obj("book1", "book", 0.33, 0.0, 0.0, size={"length_m": 0.21, "width_m": 0.15,
                                                             "height_m": 0.02}),
                 obj("ruler1", "ruler", 0.6, 0.0, 0.0),
                 outline=[[0.2, -0.9], [1.1, -0.9], [1.1, 0.9], [0.2, 0.9]])
    result = plan_scene(scene)
    assert result.result.solved and result.replay.goal_reached, result.result.reason
    plan = result.result.plan
    push = next(i for i, s in enumerate(plan) if s.action == "push-apart")
    assert set(plan[push].args[:2]) == {"book1", "ruler1"}
    assert push < next(i for i, s in enumerate(plan) if s.action == "push-grasp-table-edge")


def test_ruler_without_a_push_path_is_unsolvable_with_a_one_line_note():
    # Three edges out of reach, the pen holder in the way to the fourth: nothing can help.
    data = scene_to_dict(desk(obj("ruler1", "ruler", 0.6, 0.0, 0.0),
                              outline=[[0.2, -0.9], [1.1, -0.9], [1.1, 0.9], [0.2, 0.9]]))
    data["pen_holder"].update({"x_m": 0.3, "y_m": 0.0})
    result = plan_scene(scene_from_dict(data))
    assert result.result.status is PlanStatus.UNSOLVABLE
    notes = [n for n in result.grounding.notes if n.startswith("ruler1:")]
    assert len(notes) == 1 and "\n" not in notes[0]
    assert "push-grasp-table-edge" in notes[0] and "behind the pen holder" in notes[0]
    assert notes[0].count("out of reach") == 3
    assert notes[0] in result.result.reason


def test_time_limit_is_enforced():
    scene = random_desk(60, seed=3)
    start = time.perf_counter()
    result = plan_scene(scene, time_limit_s=0.05)
    elapsed = time.perf_counter() - start
    assert result.result.status is PlanStatus.TIMEOUT
    assert result.result.cut_by_time_limit
    assert "0.05" in result.result.reason
    assert result.result.time_s < 0.5
    assert elapsed - result.grounding_time_s < 0.5


def test_the_evaluation_budget_decides_whatever_the_clock():
    """The search stops after the same number of heuristic evaluations with a generous and a
    tight (but sufficient) time limit; a solved plan is the same either way. The planner
    object plans the task as one part (``decompose=False``), as one search."""
    from desk_tamp.symbolic.pyperplan_backend import PyperplanPlanner

    scene = random_desk(20, seed=0)  # needs ~170 evaluations as one part (73 in parts)
    short = [plan_scene(scene, planner=PyperplanPlanner(max_evaluations=60), time_limit_s=t,
                        decompose=False)
             for t in (60.0, 5.0)]
    for r in short:
        assert r.result.status is PlanStatus.BUDGET_EXHAUSTED, r.result.reason
        assert not r.result.cut_by_time_limit and r.result.expanded == 60
        assert "60 heuristic evaluations" in r.result.reason
    solved = [plan_scene(scene, planner=PyperplanPlanner(), time_limit_s=t, decompose=False)
              for t in (60.0, 5.0)]
    assert all(r.result.solved and not r.result.cut_by_time_limit for r in solved)
    assert solved[0].result.plan == solved[1].result.plan
    assert solved[0].result.expanded == solved[1].result.expanded


def test_a_bad_evaluation_budget_is_an_input_error():
    from desk_tamp.errors import InputError
    from desk_tamp.symbolic.pyperplan_backend import PyperplanPlanner

    with pytest.raises(InputError, match="max_evaluations"):
        PyperplanPlanner(max_evaluations=0)


def test_unknown_planner_is_an_input_error():
    from desk_tamp.errors import InputError

    with pytest.raises(InputError, match="valid: auto, pyperplan, fd"):
        plan_scene(desk(obj("pen1", "pen", 0.5, 0.0)), planner="lama")


def test_plans_do_not_depend_on_python_hash_seed():
    import json
    import os
    import subprocess
    import sys

    plans = set()
    for seed in ("1", "2", "3"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        out = subprocess.run([sys.executable, "-P", "-m", "desk_tamp.cli", "plan", "demo",
                              "--symbolic-only", "--json"], capture_output=True, text=True,
                             env=env, check=True).stdout
        plans.add(json.dumps(json.loads(out)["plan"]))
    assert len(plans) == 1


def test_emit_pddl_writes_a_domain_and_problem_pyperplan_reads(tmp_path, capsys):
    from desk_tamp.cli import main
    from desk_tamp.symbolic.pyperplan_backend import _parse

    out = tmp_path / "pddl"
    assert main(["plan", "C331", "--symbolic-only", "--emit-pddl", str(out)]) == 0
    domain, problem = (out / "domain.pddl").read_text(), (out / "problem.pddl").read_text()
    assert "(define (domain desk)" in domain and "(:domain desk)" in problem
    parsed = _parse(domain, problem)
    assert "ruler1" in parsed.objects
    assert "push-grasp-book-edge" in capsys.readouterr().out


def test_a_timed_out_subprocess_leaves_no_child_behind(tmp_path):
    # Fast Downward's driver starts the search binary as its own child; a timeout must
    # kill the whole group. A stand-in driver starts a long-lived child the same way.
    import subprocess
    import sys

    from desk_tamp.symbolic.fast_downward import _run

    marker = f"desk-tamp-test-child-{time.time_ns()}"
    script = (f"import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', "
              f"'import time; time.sleep(30)', '{marker}']); time.sleep(30)")
    assert _run([sys.executable, "-c", script], cwd=tmp_path, stdin_path=None,
                time_limit_s=0.5) is None

    def children() -> int:
        out = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
        return sum(marker in line for line in out.splitlines())

    deadline = time.perf_counter() + 2.0
    while children() and time.perf_counter() < deadline:
        time.sleep(0.05)
    assert children() == 0


@pytest.mark.fd
@needs_fd
def test_fast_downward_timeout_is_reported():
    result = plan_scene(random_desk(80, seed=2), planner="fd", time_limit_s=0.01)
    assert result.result.status is PlanStatus.TIMEOUT
    assert "0.01 s" in result.result.reason


def test_time_limit_survives_a_swallowed_interrupt():
    # A SIGALRM can land in a gc callback or a broad `except`, which swallows it; the
    # alarm must fire again rather than let the planner run on.
    from desk_tamp.symbolic.pyperplan_backend import _alarm, _DeadlineError

    start = time.perf_counter()

    swallowed: list[float] = []

    def swallow_one() -> None:
        # The whole loop, back edge included, sits inside the `try`: Python runs signal
        # handlers at calls and backward jumps, and one outside would escape uncounted.
        try:
            while time.perf_counter() - start < 5.0:
                sum(range(1000))
        except _DeadlineError:
            swallowed.append(time.perf_counter())

    with pytest.raises(_DeadlineError), _alarm(0.05):
        for _ in range(3):
            swallow_one()
        while time.perf_counter() - start < 5.0:
            sum(range(1000))
    assert len(swallowed) == 3
    assert time.perf_counter() - start < 1.0
