"""Full rollouts in pybullet: the CLI, the zero-friction proof, honest failure reports."""

from __future__ import annotations

import dataclasses
import io
import itertools
import json
import math

import numpy as np
import pytest

from desk_tamp.cli import main
from desk_tamp.errors import InputError, PerceptionError
from desk_tamp.execution.loop import ActionStatus, Feedback, RolloutStatus
from desk_tamp.execution.report import print_rollout
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.rollout import rollout
from desk_tamp.sim.rollout_video import CAPTION_SHARE


@pytest.mark.slow
def test_without_friction_the_grasp_fails_and_the_rollout_says_so():
    """Grasps hold by friction alone: with the objects' friction at zero the pen escapes."""
    result = rollout(builtin_scene("C211"), config=SimConfig(object_friction_scale=0.0))
    assert result.status is RolloutStatus.ACTION_FAILED
    assert not result.tidy
    first = result.actions[0]
    assert first.step.action == "contact-grasp"
    assert first.status is ActionStatus.FAILED
    assert any("in-holder" in p or "fell off" in p for p in first.problems)
    assert "failed" in result.reason
    assert len(result.actions) == 1  # the pen fell off the table: no retry can reach the goal
    assert "not recoverable" in result.reason


def misplaced_once(target: str, offset_m: float, *, at_call: int = 0):
    """An observer that sees ``target`` ``offset_m`` sideways on its ``at_call``-th call
    (from 0), the truth on every other."""
    calls = itertools.count()

    def observe(world):
        scene = read_state(world).scene
        if next(calls) != at_call:
            return scene
        objects = []
        for o in scene.objects:
            if o.id == target:
                across = o.pose.yaw_rad + math.pi / 2
                pose = dataclasses.replace(o.pose, x_m=o.pose.x_m + offset_m * math.cos(across),
                                           y_m=o.pose.y_m + offset_m * math.sin(across))
                o = dataclasses.replace(o, pose=pose)
            objects.append(o)
        return dataclasses.replace(scene, objects=tuple(objects))

    return observe


def first_action_on(scene, target: str) -> int:
    """The index (from 0) of the first action on ``target`` in ``scene``'s symbolic plan: the
    closed loop observes the desk once before each action, so that look is call ``index``."""
    from desk_tamp.symbolic.solve import plan_scene

    plan = plan_scene(scene).result.plan
    return next(i for i, step in enumerate(plan) if target in step.args)


@pytest.mark.slow
def test_a_failed_grasp_is_observed_again_and_replanned():
    """A grasp planned 7 cm beside the pen misses; the desk is observed again, it is re-planned
    from where the pen really is, and the rollout ends tidy with the failure on record."""
    scene = builtin_scene("C211")
    k = first_action_on(scene, "pen1")
    result = rollout(scene, observe=misplaced_once("pen1", 0.07, at_call=k))
    assert all(a.status is ActionStatus.SUCCEEDED for a in result.actions[:k])
    first, second = result.actions[k:k + 2]
    assert first.step.action == "contact-grasp"
    assert first.status is ActionStatus.FAILED and "pen1" in str(first.step)
    assert second.step == first.step and second.status is ActionStatus.SUCCEEDED
    assert result.tidy and result.failed_actions == 1
    assert len(result.plans) == len(result.actions)  # every attempt planned from a new look
    out = io.StringIO()
    print_rollout(result, stream=out)
    assert "recovered from 1 failed action" in out.getvalue()


@pytest.mark.slow
def test_one_attempt_per_action_stops_at_the_first_failure():
    scene = builtin_scene("C211")
    k = first_action_on(scene, "pen1")
    result = rollout(scene, observe=misplaced_once("pen1", 0.07, at_call=k), max_attempts=1)
    assert result.status is RolloutStatus.ACTION_FAILED and len(result.actions) == k + 1
    assert result.actions[-1].status is ActionStatus.FAILED
    assert result.failed_actions == 1


def blind_at(call: int):
    """An observer that sees the truth on every call but the ``call``-th (from 0), where
    it fails the way perception does (a PerceptionError saying why)."""
    calls = itertools.count()

    def observe(world):
        if next(calls) == call:
            raise PerceptionError("no pen holder in the image")
        return read_state(world).scene

    return observe


def test_a_failed_look_ends_the_run_and_the_report_says_why():
    result = rollout(builtin_scene("C211"), observe=blind_at(0))
    assert result.status is RolloutStatus.NO_PLAN and not result.actions and not result.plans
    assert result.reason == "observing the desk failed: no pen holder in the image"
    out = io.StringIO()
    print_rollout(result, stream=out)
    assert "observing the desk failed: no pen holder in the image" in out.getvalue()


@pytest.mark.parametrize("attempts", [0, -1, 1.5, True])
def test_rollout_rejects_a_bad_attempt_count(attempts):
    with pytest.raises(InputError, match="max_attempts"):
        rollout(builtin_scene("C211"), max_attempts=attempts)


def test_run_rejects_zero_attempts(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "C211", "--attempts", "0"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1 and "--attempts" in err


@pytest.mark.slow
def test_with_friction_the_same_grasp_succeeds():
    result = rollout(builtin_scene("C211"), feedback=Feedback.OPEN_LOOP)
    first = result.actions[0]
    assert first.status is ActionStatus.SUCCEEDED, first.problems
    assert result.plans and len(result.plans) == 1  # open loop refines once
    # Tracking: free and Cartesian motions stay within 5 mrad; pressing on things within 20.
    assert 0.0 < first.execution.max_tracking_error_rad < 0.005
    assert result.max_tracking_error_rad < 0.02


@pytest.mark.slow
def test_run_json_record(capfd):
    code = main(["run", "C211", "--json"])
    out = capfd.readouterr().out
    record = json.loads(out)  # stdout holds nothing but the record (no pybullet banner)
    assert record["scene"] == "C211"
    assert code == (0 if record["tidy"] else 1)
    assert record["actions"] and record["actions"][0]["action"] == "contact-grasp"
    assert record["sim_time_s"] > 0 and record["real_time_factor"] > 0
    assert record["failed_actions"] == sum(a["status"] == "failed" for a in record["actions"])
    assert {o["id"] for o in record["objects"]} == {"paper1", "pen1", "pen2"}


@pytest.mark.parametrize("video", ["out.avi", "out", "clip.mp4.txt"])
def test_run_rejects_a_video_name_without_a_video_extension(tmp_path, capsys, video):
    code = main(["run", "C211", "--video", str(tmp_path / video)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "--video" in err and ".mp4" in err and ".gif" in err
    assert list(tmp_path.iterdir()) == []


def test_run_rejects_an_unknown_scene(capsys):
    assert main(["run", "nosuchdesk"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "scene" in err


@pytest.mark.slow
def test_run_with_perception_plans_from_the_camera(capsys):
    code = main(["run", "C213", "--perception", "--json"])
    record = json.loads(capsys.readouterr().out)
    assert record["observation"].startswith("perception:")
    assert record["planning"]["calls"] == len(record["actions"])  # observed before each action
    assert record["actions"][0]["action"] == "push-apart"
    assert code == (0 if record["tidy"] else 1)


# CI scenes: each must end tidy on every one of CI_SEEDS perturbed copies (the
# experiments' stack-preserving perturbation, sim/experiments/perturb.py; trial seed k
# seeds the perturbation and the rollout, as in `bench scenes`), so a rounding difference
# cannot flip CI. Between them: contact grasps into the holder (pens, an eraser, a lead
# case), the separating push, the ruler push-grasp from a book edge, and reorientation.
# Selected by `desk-tamp bench scenes C211 C212 C213 C321 C322 C323 C331 C351 C353 C442
# --seeds 5 --attempts 3`, keeping the 5/5 scenes (README, "CI scenes", says which failed).
CI_SCENES = ("C321", "C323", "C331")
CI_SEEDS = tuple(range(5))


@pytest.fixture(scope="module")
def ci_rollouts():
    """Rollouts of the CI scenes' perturbed copies, run once per module (by (name, seed))."""
    from desk_tamp.sim.experiments.perturb import perturb_scene

    done: dict[tuple[str, int], object] = {}

    def get(name: str, seed: int):
        if (name, seed) not in done:
            perturbed = perturb_scene(builtin_scene(name), seed=seed)
            assert not perturbed.skipped
            done[name, seed] = rollout(perturbed.scene, seed=seed)
        return done[name, seed]

    return get


_CI_CASES = [(n, k) for n in CI_SCENES for k in CI_SEEDS]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), _CI_CASES)
def test_ci_scene_ends_tidy_on_every_perturbed_seed(ci_rollouts, name, seed):
    result = ci_rollouts(name, seed)
    assert result.tidy, result.reason
    assert result.verdict.tidy and not result.off_table
    assert result.max_tracking_error_rad < 0.05
    assert not result.cut_by_time_limit


@pytest.mark.slow
def test_ci_scenes_cover_the_primitives(ci_rollouts):
    used = {a.step.action for n in CI_SCENES for k in CI_SEEDS for a in ci_rollouts(n, k).actions
            if a.status is ActionStatus.SUCCEEDED}
    assert {"contact-grasp", "push-apart", "push-grasp-book-edge", "reorient"} <= used


@pytest.mark.slow
def test_run_writes_a_gif(tmp_path, capsys):
    video = tmp_path / "run.gif"
    main(["run", "C213", "--video", str(video)])
    capsys.readouterr()
    from PIL import Image

    with Image.open(video) as gif:
        assert gif.n_frames > 20
        first = np.asarray(gif.convert("RGB"), dtype=float)
        gif.seek(gif.n_frames // 2)
        middle = np.asarray(gif.convert("RGB"), dtype=float)
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"), dtype=float)
    band = middle[-round(CAPTION_SHARE * middle.shape[0]):]
    assert band.mean() < 0.5 * middle[:-len(band)].mean()  # the caption's dark band
    assert np.any(np.all(band > 230, axis=2))  # and its text
    assert last.mean() < 0.6 * first.mean()  # the dimmed verdict frame
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]


@pytest.mark.slow
@pytest.mark.parametrize("perception", [False, True])
def test_bench_rollout_records(capfd, perception):
    args = ["bench", "rollout", "C221", "--json"] + (["--perception"] if perception else [])
    assert main(args) == 0
    (record,) = json.loads(capfd.readouterr().out)  # fd 1 too: no pybullet banner in it
    assert record["scene"] == "C221" and record["actions"]
    assert record["observation"].startswith("perception:") == perception
    assert record["real_time_factor"] > 0


@pytest.mark.slow
def test_a_pry_with_the_padded_gripper_stacks_a_booklet_over_several_seeds():
    """The pry study's desk with 2.5 mm books (the paper's thinnest), the gripper with
    fingertip pads: the pried book ends resting on the target in every seed, square in
    most (measured: 4/4 stacked, 3/4 also square at seeds 0-3)."""
    from desk_tamp.sim.experiments.pry_rig import PRIED, TARGET, rig_scene
    from desk_tamp.sim.experiments.trial import Overrides

    overrides = Overrides(pads=True)
    tidy = 0
    for seed in range(4):
        result = rollout(rig_scene(0.0025, seed=seed), seed=seed, max_attempts=1,
                         params=overrides.primitive_params(), gripper=overrides.gripper())
        book = next(o for o in result.verdict.objects if o.id == PRIED)
        assert book.support == TARGET, (seed, result.reason)
        assert not result.off_table
        assert result.actions[0].step.action == "pry-and-stack"
        tidy += result.tidy
    assert tidy >= 3
