"""The plan picture: one numbered mark per action, where the action acts, on a PNG that
shows the desk (``desk-tamp plan SCENE --show FILE.png``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from desk_tamp.cli import main
from desk_tamp.refine.tamp import plan_and_refine
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.symbolic.solve import plan_scene
from desk_tamp.viz.colours import TABLE_RGBA
from desk_tamp.viz.plan_picture import MarkKind, PlannedAction, draw_plan


def _table_share(path) -> float:
    """Share of the picture's pixels in the table's colour."""
    rgb = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    table = 255.0 * np.asarray(TABLE_RGBA[:3])
    return float(np.mean(np.all(np.abs(rgb - table) < 12.0, axis=2)))


def test_refined_plan_has_one_mark_per_action_at_its_grasp(tmp_path):
    scene = builtin_scene("C211")
    tamp = plan_and_refine(scene, seed=0)
    assert tamp.status.value == "solved"
    actions = [PlannedAction(a.step, a.sketch) for a in tamp.actions]
    path = tmp_path / "plan.png"
    picture = draw_plan(scene, actions, path=path)
    assert [m.number for m in picture.marks] == list(range(1, len(actions) + 1))
    assert [m.action for m in picture.marks] == [a.step.action for a in tamp.actions]
    for mark, action in zip(picture.marks, tamp.actions, strict=True):
        if action.step.action == "contact-grasp":
            obj = scene.get(action.step.args[0])
            assert mark.kind is MarkKind.GRASP
            # The fingers close over the object's footprint (within its length).
            assert np.hypot(mark.xy_m[0] - obj.pose.x_m,
                            mark.xy_m[1] - obj.pose.y_m) < obj.size.length_m / 2
    assert 0.2 < _table_share(path) < 0.8


def test_symbolic_plan_is_numbered_at_each_actions_object(tmp_path):
    scene = builtin_scene("C221")
    plan = plan_scene(scene).result.plan
    picture = draw_plan(scene, [PlannedAction(s) for s in plan], path=tmp_path / "p.png")
    assert len(picture.marks) == len(plan) > 0
    assert all(m.kind is MarkKind.OBJECT for m in picture.marks)
    first = scene.get(plan[0].args[0])
    assert picture.marks[0].xy_m == pytest.approx((first.pose.x_m, first.pose.y_m))


def test_an_empty_desk_picture_is_the_desk_alone(tmp_path):
    scene = builtin_scene("C211")
    path = tmp_path / "empty.png"
    assert draw_plan(scene, [], path=path).marks == ()
    assert _table_share(path) > 0.2


def test_plan_show_writes_the_picture(tmp_path, capsys):
    path = tmp_path / "c221.png"
    assert main(["plan", "C221", "--symbolic-only", "--json", "--show", str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["picture"] == str(path)
    assert path.stat().st_size > 10_000


@pytest.mark.parametrize("name", ["plan.jpg", "missing/plan.png"])
def test_plan_show_rejects_a_bad_path_in_one_line(tmp_path, capsys, name):
    assert main(["plan", "C221", "--symbolic-only", "--show", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--show" in err[0]
