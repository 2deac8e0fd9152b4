"""The rollout report: a Markdown page with the plan, before/after images per action and
the timeline (``desk-tamp run --report DIR``)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from PIL import Image

from desk_tamp.cli import main
from desk_tamp.errors import InputError
from desk_tamp.execution.loop import ActionStatus
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.sim.camera import Renderer, d415_intrinsics, render, top_down_pose
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.rollout import rollout
from desk_tamp.sim.rollout_report import (
    OVERHEAD_HEIGHT_M,
    OVERHEAD_SIZE_PX,
    ReportLog,
    check_report_dir,
)
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import build_world


def test_report_folder_must_be_usable(tmp_path):
    (tmp_path / "file").write_text("x")
    for bad in (tmp_path / "file", tmp_path / "missing" / "deeper"):
        with pytest.raises(InputError, match="--report"):
            check_report_dir(bad)
    check_report_dir(tmp_path / "new")  # to be made
    check_report_dir(tmp_path)


def test_run_report_to_a_file_exits_2_in_one_line(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["run", "C211", "--report", str(tmp_path / "file")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--report" in err[0]


def test_overhead_images_leave_the_arm_out_and_restore_it(tmp_path):
    sim = Simulation(connect(), SimConfig())
    world = build_world(builtin_scene("C211"), sim=sim, seed=0)
    robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
    bc = sim.bc
    colours = [s[7] for s in bc.getVisualShapeData(robot.body_id)]
    log = ReportLog(world, robot, renderer=Renderer.TINY, folder=tmp_path)
    image = np.asarray(Image.open(tmp_path / log.overhead("x.png")))
    assert [s[7] for s in bc.getVisualShapeData(robot.body_id)] == colours
    w, h = OVERHEAD_SIZE_PX
    with_arm = render(bc, intrinsics=d415_intrinsics(width_px=w, height_px=h),
                      T_world_camera=top_down_pose(above_xy_m=(0.5, 0.0),
                                                   height_m=OVERHEAD_HEIGHT_M),
                      renderer=Renderer.TINY)
    arm = with_arm.seg == robot.body_id
    assert arm.sum() > 1000  # the arm at home is in view ...
    assert np.mean(np.any(image[arm] != with_arm.rgb[arm], axis=1)) > 0.9  # ... not drawn
    assert np.array_equal(image[~arm], with_arm.rgb[~arm])
    sim.close()


@pytest.mark.slow
def test_report_of_a_rollout_has_every_action_and_its_images(tmp_path):
    folder = tmp_path / "report"
    result = rollout(builtin_scene("C211"), report_dir=folder)
    text = (folder / "report.md").read_text()
    sections = re.findall(r"^### (\d+)\. (.+) \((\w+)\)$", text, flags=re.M)
    assert [int(k) for k, _, _ in sections] == [a.index for a in result.actions]
    assert [s for _, _, s in sections] == [a.status.value for a in result.actions]
    for a in result.actions:
        before = np.asarray(Image.open(folder / f"action{a.index}-before.png"))
        after = np.asarray(Image.open(folder / f"action{a.index}-after.png"))
        if a.status is ActionStatus.SUCCEEDED:
            assert np.mean(np.any(before != after, axis=2)) > 0.002  # something moved
    for name in ("plan.png", "timeline.png"):
        assert (folder / name).stat().st_size > 5_000 and f"]({name})" in text
    assert result.verdict.summary().split(":")[0].lower() in text.lower()
