"""The readable rollout video: the view fitted to the desk, the hand inset in contact
phases, the caption band, the verdict frame and the recorder's stills."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.sim.camera import Renderer, overview_pose, render
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.rollout_video import (
    CAPTION_SHARE,
    RolloutOverlay,
    desk_points_m,
    draw_caption,
    fitted_view,
)
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.video import VideoRecorder, video_intrinsics
from desk_tamp.sim.world import build_world

from .rotated_desk import rotated_scene


@pytest.fixture(scope="module")
def demo():
    sim = Simulation(connect(), SimConfig())
    world = build_world(builtin_scene("demo"), sim=sim, seed=0)
    SimRobot.load(sim, q_rad=HOME_Q_RAD)
    yield world
    sim.close()


def _table_share(world, pose, intrinsics) -> float:
    frame = render(world.sim.bc, intrinsics=intrinsics, T_world_camera=pose,
                   renderer=Renderer.TINY)
    return float(np.mean(frame.seg == world.table_body))


def test_fitted_view_frames_the_whole_desk_and_fills_the_frame(demo):
    intrinsics = video_intrinsics("clip.mp4")
    pose = fitted_view(demo.scene, intrinsics=intrinsics)
    uv, _ = pose.project(intrinsics, desk_points_m(demo.scene))
    assert np.all((uv >= 0) & (uv < [intrinsics.width_px, intrinsics.height_px]))
    fitted = _table_share(demo, pose, intrinsics)
    assert fitted > 0.30  # measured 0.37 for the demo desk (the old overview: 0.08)
    assert fitted > 3.0 * _table_share(demo, overview_pose(), intrinsics)


def test_fitted_view_follows_a_turned_desk():
    sim = Simulation(connect(), SimConfig())
    world = build_world(rotated_scene("demo", angle_deg=10.0), sim=sim, seed=0)
    intrinsics = video_intrinsics("clip.gif")
    pose = fitted_view(world.scene, intrinsics=intrinsics)
    uv, _ = pose.project(intrinsics, desk_points_m(world.scene))
    assert np.all((uv >= 0) & (uv < [intrinsics.width_px, intrinsics.height_px]))
    assert _table_share(world, pose, intrinsics) > 0.25
    sim.close()


def test_caption_is_drawn_in_its_band_only():
    rgb = np.full((240, 320, 3), 200, dtype=np.uint8)
    out = draw_caption(rgb, "1/3 contact-grasp pen1 | attempt 1 | running 50%")
    band = round(CAPTION_SHARE * 240)
    assert np.array_equal(out[:240 - band], rgb[:240 - band])
    caption = out[240 - band:]
    assert np.any(np.all(caption > 230, axis=2))  # white text
    assert np.mean(caption) < 100  # on a dark band
    other = draw_caption(rgb, "2/3 contact-grasp pen2 | attempt 2 | succeeded")
    assert not np.array_equal(other[240 - band:], caption)


def test_inset_shows_the_hand_only_near_the_table(demo):
    intrinsics = video_intrinsics("clip.mp4")
    pose = fitted_view(demo.scene, intrinsics=intrinsics)
    rgb = render(demo.sim.bc, intrinsics=intrinsics, T_world_camera=pose,
                 renderer=Renderer.TINY).rgb
    overlay = RolloutOverlay(demo.sim.bc, scene=demo.scene, renderer=Renderer.TINY,
                             main_pose=pose, intrinsics=intrinsics)
    band = round(CAPTION_SHARE * intrinsics.height_px)
    tcp = [np.array([0.5, 0.0, 0.30])]
    overlay.follow(lambda: tcp[0])
    high = overlay(rgb)
    assert overlay.inset_frames == 0
    assert np.array_equal(high[:-band], rgb[:-band])
    touching = [True]
    overlay.follow(lambda: tcp[0], touching=lambda: touching[0])
    overlay(rgb)
    assert overlay.inset_frames == 1  # high, but holding something
    touching[0] = False
    tcp[0] = np.array([0.55, -0.1, 0.03])  # fingers at a book's height
    low = overlay(rgb)
    assert overlay.inset_frames == 2
    third = intrinsics.width_px // 3
    columns = slice(0, third) if overlay.inset_left else slice(2 * third, None)
    corner = (slice(0, intrinsics.height_px // 3), columns)
    # The holder (demo: near the robot at +y) stays visible: the inset is on the other side.
    uv, _ = pose.project(intrinsics, [(demo.scene.holder.x_m, demo.scene.holder.y_m, 0.0)])
    assert uv[0, 0] > third if overlay.inset_left else uv[0, 0] < 2 * third
    assert np.mean(np.any(low[corner] != rgb[corner], axis=2)) > 0.5


def test_verdict_frame_says_each_object(demo):
    rgb = np.full((480, 640, 3), 180, dtype=np.uint8)
    overlay = RolloutOverlay(demo.sim.bc, scene=demo.scene, renderer=Renderer.TINY,
                             main_pose=overview_pose(), intrinsics=video_intrinsics("v.mp4"))
    frame = overlay.verdict_frame(rgb, headline="demo: NOT TIDY",
                                  lines=[("pen1: in the holder", True),
                                         ("book1: on the table", False)])
    green = np.all(frame == (120, 255, 120), axis=2)
    red = np.all(frame == (255, 110, 110), axis=2)
    assert green.sum() > 20 and red.sum() > 20
    assert np.nonzero(green)[0].mean() < np.nonzero(red)[0].mean()  # in the given order


def test_a_still_lengthens_the_video_and_the_clock_resumes(tmp_path, demo):
    recorder = VideoRecorder(demo.sim.bc, path=tmp_path / "v.gif", renderer=Renderer.TINY,
                             intrinsics=video_intrinsics("v.gif"),
                             T_world_camera=overview_pose())
    assert recorder.maybe_capture(0.0)
    assert recorder.hold(recorder.last_rgb, duration_s=1.0) == 10
    assert recorder.frames_written == 11
    assert recorder.maybe_capture(0.1)  # the next frame period, not 1.1 s later
    assert recorder.frames_written == 12
    with pytest.raises(ValueError, match="shape"):
        recorder.hold(np.zeros((10, 10, 3), np.uint8), duration_s=1.0)
    recorder.close()
