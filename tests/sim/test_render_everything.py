"""Every body the simulation builds is drawn by the camera model (TinyRenderer), on a
desk whose table outline is turned off the axes (a convex-mesh slab)."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.perception.pipeline import perceive_scene
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.sim.camera import (
    Renderer,
    check_drawable,
    d415_intrinsics,
    programmatic_mesh_bodies,
    render,
    top_down_pose,
)
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.desk_snapshot import render_snapshot
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import build_world

from .rotated_desk import rotated_scene

TURN_DEG = 10.0


def _world(name: str):
    sim = Simulation(connect(), SimConfig())
    return build_world(rotated_scene(name, angle_deg=TURN_DEG), sim=sim, seed=0)


def test_turned_table_is_drawn_at_its_top_height():
    world = _world("C211")
    scene = world.scene
    centre = np.asarray(scene.table.outline_m).mean(axis=0)
    height_m = 0.93
    frame = render(world.sim.bc, intrinsics=d415_intrinsics(),
                   T_world_camera=top_down_pose(above_xy_m=tuple(centre), height_m=height_m,
                                                table_z_m=scene.table.top_z_m),
                   renderer=Renderer.TINY)
    v, u = (d415_intrinsics().height_px - 1) // 2, (d415_intrinsics().width_px - 1) // 2
    assert world.table_body in programmatic_mesh_bodies(world.sim.bc)  # the mesh slab
    assert frame.seg[v, u] == world.table_body
    assert frame.depth_m[v, u] == pytest.approx(height_m, abs=0.002)
    # Inside the outline nothing shows the floor: a pixel just inside each corner in
    # view sees the slab or what stands on it; one just outside sees the floor.
    corners = np.asarray(scene.table.outline_m)
    for scale, inside in ((0.95, True), (1.05, False)):
        uv, _ = frame.pose.project(frame.intrinsics, np.c_[centre + scale * (corners - centre),
                                                           np.zeros(4)])
        for cu, cv in np.round(uv).astype(int):
            if 0 <= cu < frame.intrinsics.width_px and 0 <= cv < frame.intrinsics.height_px:
                assert bool(frame.seg[cv, cu] != world.floor_body) is inside
    world.sim.close()


def test_every_body_of_a_busy_turned_desk_is_drawn():
    world = _world("demo")
    robot = SimRobot.load(world.sim, q_rad=HOME_Q_RAD)
    bc = world.sim.bc
    frame = render(bc, intrinsics=d415_intrinsics(),
                   T_world_camera=top_down_pose(above_xy_m=(0.35, 0.0), height_m=2.0),
                   renderer=Renderer.TINY)
    seen = set(np.unique(frame.seg).tolist())
    bodies = {bc.getBodyUniqueId(k) for k in range(bc.getNumBodies())}
    assert robot.body_id in bodies
    assert bodies <= seen, f"bodies not drawn: {sorted(bodies - seen)}"
    world.sim.close()


def test_turned_desk_is_perceived():
    scene = rotated_scene("C211", angle_deg=TURN_DEG)
    result = perceive_scene(render_snapshot(scene, seed=0))
    assert result.table.top_z_m == pytest.approx(scene.table.top_z_m, abs=0.002)
    assert sorted(o.kind for o in result.scene.objects) == sorted(o.kind for o in scene.objects)
    h = result.scene.holder
    assert np.hypot(h.x_m - scene.holder.x_m, h.y_m - scene.holder.y_m) < 0.005


def test_egl_refuses_a_desk_with_vertex_meshes():
    world = _world("C211")
    with pytest.raises(InputError, match="renderer"):
        check_drawable(world.sim.bc, Renderer.EGL)
    check_drawable(world.sim.bc, Renderer.TINY)
    world.sim.close()
