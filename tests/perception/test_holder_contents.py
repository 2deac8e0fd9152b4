"""Objects standing in the pen holder: seen above the rim, reported with support "holder".

Built-in scenes are changed so that some of their objects start in the cup (the sim world
stands them leaning in it), rendered with D415 noise and perceived from the snapshot only.
"""

from __future__ import annotations

import math

import pytest

from desk_tamp.perception.pipeline import perceive_scene
from desk_tamp.scene.builtin import builtin_scene_dict
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import HOLDER, Kind, Scene
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.desk_snapshot import render_snapshot
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import build_world


def _with_in_holder(name: str, ids: set[str]) -> Scene:
    data = builtin_scene_dict(name)
    for raw in data["objects"]:
        if raw["id"] in ids:
            raw["on"] = HOLDER
    return scene_from_dict(data)


def _settled(scene: Scene, seed: int) -> Scene:
    sim = Simulation(connect(), SimConfig())
    try:
        return read_state(build_world(scene, sim=sim, seed=seed)).scene
    finally:
        sim.close()


@pytest.mark.slow
@pytest.mark.parametrize(("name", "ids"), [("C211", {"pen1", "pen2"}), ("C321", {"pen1"})])
def test_pens_in_the_holder_are_reported_near_their_simulated_xy(name: str,
                                                                  ids: set[str]) -> None:
    scene = _with_in_holder(name, ids)
    truth = _settled(scene, 0)
    perceived = perceive_scene(render_snapshot(scene, seed=0)).scene
    in_holder = [o for o in perceived.objects if o.support == HOLDER]
    assert len(in_holder) == len(ids)
    unmatched = {o.id: o for o in truth.objects if o.id in ids}
    for p in in_holder:
        assert p.kind is Kind.PEN
        t = min(unmatched.values(),
                key=lambda t: math.hypot(t.pose.x_m - p.pose.x_m, t.pose.y_m - p.pose.y_m))
        error_m = math.hypot(t.pose.x_m - p.pose.x_m, t.pose.y_m - p.pose.y_m)
        assert error_m <= 0.015, f"{t.id}: {1000 * error_m:.1f} mm"
        assert abs(p.size.length_m - t.size.length_m) <= 0.025
        assert p.size.width_m <= 0.016
        del unmatched[t.id]
    desk = [o for o in perceived.objects if o.support != HOLDER]
    assert len(desk) == len(scene.objects) - len(ids)


@pytest.mark.slow
def test_an_eraser_below_the_rim_stays_unreported() -> None:
    scene = _with_in_holder("C321", {"pen1", "eraser1"})
    perceived = perceive_scene(render_snapshot(scene, seed=0)).scene
    assert [o.kind for o in perceived.objects if o.support == HOLDER] == [Kind.PEN]
    assert all(o.kind is not Kind.ERASER for o in perceived.objects)


@pytest.mark.slow
def test_a_pen_standing_upright_in_the_cup_is_not_taken_for_the_holder(tmp_path) -> None:
    """A pen stood straight up in the cup is tall and round like a cup: the holder must
    still be the cup (right place and radius), the pen reported in it, and the CLI's
    summary and overlay must list it (they once crashed on objects in the holder)."""
    from desk_tamp.cli import main
    from desk_tamp.perception.snapshot import save_snapshot
    from desk_tamp.sim.camera import select_renderer
    from desk_tamp.sim.desk_snapshot import capture_snapshot, desk_camera

    scene = _with_in_holder("C211", {"pen1"})
    sim = Simulation(connect(), SimConfig())
    try:
        renderer = select_renderer(sim.bc, prefer_egl=False)
        world = build_world(scene, sim=sim, seed=0)
        h = scene.holder
        pen = world.objects["pen1"]
        # Test set-up, not a rollout: the pen stood upright on the cup's floor.
        z = scene.table.top_z_m + 0.003 + scene.get("pen1").size.length_m / 2 + 0.001
        sim.bc.resetBasePositionAndOrientation(
            pen.body_id, [h.x_m + 0.01, h.y_m, z],
            sim.bc.getQuaternionFromEuler([0.0, -math.pi / 2, 0.0]))
        sim.step(60)
        snapshot = capture_snapshot(sim.bc, camera=desk_camera(scene), renderer=renderer,
                                    seed=0, source="pen upright in the cup")
    finally:
        sim.close()
    result = perceive_scene(snapshot)
    perceived = result.scene
    assert math.hypot(perceived.holder.x_m - h.x_m, perceived.holder.y_m - h.y_m) <= 0.005
    assert abs(perceived.holder.radius_m - h.radius_m) <= 0.005
    (upright,) = [o for o in perceived.objects if o.support == HOLDER]
    assert upright.kind is Kind.PEN
    # No lean to measure: its yaw runs along the cup wall (tangential), not noise.
    radial = math.atan2(upright.pose.y_m - perceived.holder.y_m,
                        upright.pose.x_m - perceived.holder.x_m)
    off = (upright.pose.yaw_rad - radial) % math.pi
    assert abs(off - math.pi / 2) <= math.radians(10.0)
    assert sorted(o.id for o in perceived.objects if o.support != HOLDER) == ["paper1", "pen1"]
    snap = save_snapshot(snapshot, tmp_path / "snap")
    overlay = tmp_path / "overlay.png"
    assert main(["perceive", str(snap), "--overlay", str(overlay)]) == 0
    assert overlay.stat().st_size > 0
