"""The judge: expected effects per action and the final verdict, on hand-made states."""

from __future__ import annotations

import copy

from desk_tamp.execution.judge import EndPlacement, check_action, expected_effects, judge
from desk_tamp.scene.builtin import builtin_scene, builtin_scene_dict
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.symbolic.planner import PlanStep


def _tidy_c221() -> dict:
    """C221 (2 books + pen) tidied by hand: pen in the holder, book2 square on book1."""
    data = builtin_scene_dict("C221")
    objs = {o["id"]: o for o in data["objects"]}
    objs["pen1"]["on"] = "holder"
    objs["pen1"]["pose"] = {"x_m": 0.30, "y_m": 0.36, "yaw_rad": 0.0}
    b1 = objs["book1"]["pose"]
    objs["book2"]["pose"] = dict(b1)
    objs["book2"]["on"] = "book1"
    return data


def test_untidy_builtin_is_not_tidy():
    scene = builtin_scene("C221")
    verdict = judge(scene, scene)
    assert not verdict.tidy
    assert "in-holder pen1" in " ".join(verdict.missing_goal)
    pen = next(o for o in verdict.objects if o.id == "pen1")
    assert pen.placement is EndPlacement.ON_TABLE and not pen.goal_met


def test_tidy_state_is_tidy():
    original = builtin_scene("C221")
    final = scene_from_dict(_tidy_c221())
    verdict = judge(original, final)
    assert verdict.tidy, verdict.summary()
    where = {o.id: o.placement for o in verdict.objects}
    assert where["pen1"] is EndPlacement.IN_HOLDER
    assert where["book2"] is EndPlacement.STACKED


def test_misaligned_stack_is_not_tidy():
    data = _tidy_c221()
    book2 = next(o for o in data["objects"] if o["id"] == "book2")
    book2["pose"]["yaw_rad"] += 0.2  # 11 degrees off the book below
    verdict = judge(builtin_scene("C221"), scene_from_dict(data))
    assert not verdict.tidy
    assert any("neat book2" in m for m in verdict.missing_goal)


def test_fallen_object_is_reported_off_the_table():
    data = _tidy_c221()
    data["objects"] = [o for o in data["objects"] if o["id"] != "pen1"]
    verdict = judge(builtin_scene("C221"), scene_from_dict(data), off_table=["pen1"])
    assert not verdict.tidy
    pen = next(o for o in verdict.objects if o.id == "pen1")
    assert pen.placement is EndPlacement.OFF_TABLE


def test_expected_effects_are_physical_only():
    must, must_not = expected_effects(PlanStep("contact-grasp", ("pen1", "table", "many",
                                                                 "many")))
    assert must == {("in-holder", "pen1")}
    assert must_not == {("on", "pen1", "table")}


def test_check_action_accepts_its_effect_and_rejects_a_miss():
    before = builtin_scene("C221")
    data = builtin_scene_dict("C221")
    pen = next(o for o in data["objects"] if o["id"] == "pen1")
    pen["on"], pen["pose"] = "holder", {"x_m": 0.30, "y_m": 0.36, "yaw_rad": 0.0}
    step = PlanStep("contact-grasp", ("pen1", "table", "many", "many"))
    assert check_action(step, before=before, after=scene_from_dict(data)) == ()
    problems = check_action(step, before=before, after=before)
    assert any("expected (in-holder pen1)" in p for p in problems)


def test_check_action_reports_collateral_disturbance_and_falls():
    before = builtin_scene("C222")  # pen1 lies on book1
    data = copy.deepcopy(builtin_scene_dict("C222"))
    pen = next(o for o in data["objects"] if o["id"] == "pen1")
    pen["on"] = "table"
    pen["pose"] = {"x_m": 0.40, "y_m": 0.30, "yaw_rad": 0.0}
    step = PlanStep("push-apart", ("book1", "book2", "d1", "d0", "d1", "d0"))
    problems = check_action(step, before=before, after=scene_from_dict(data))
    assert any(p.startswith("pen1 was disturbed") for p in problems)
    problems = check_action(step, before=before, after=before, off_table=["pen1"])
    assert "pen1 fell off the table" in problems


def test_an_object_resting_on_nothing_meets_no_goal():
    """A book held in the gripper above its target reads back 'on' it as a stand-in; the
    judge and the action check must not count that."""
    data = _tidy_c221()
    assert judge(builtin_scene("C221"), scene_from_dict(data)).tidy
    verdict = judge(builtin_scene("C221"), scene_from_dict(data), unsupported=["book2"])
    assert not verdict.tidy
    assert any("book2" in m for m in verdict.missing_goal)
    book2 = next(o for o in verdict.objects if o.id == "book2")
    assert book2.placement is EndPlacement.ON_NOTHING and book2.support is None
    step = PlanStep("pry-and-stack", ("book2", "table", "book1", "many", "many"))
    before = builtin_scene("C221")
    after = scene_from_dict(data)
    problems = check_action(step, before=before, after=after, unsupported=["book2"])
    assert any("book2 rests on nothing" in p for p in problems)
    assert any("(on book2 book1), not observed" in p for p in problems)
