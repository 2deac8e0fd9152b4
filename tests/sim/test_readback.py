"""Reading the simulated desk back: every built-in scene reads back as itself, a pen in
the cup reads HOLDER, an object pushed off the table reads OFF_TABLE (real pybullet)."""

from __future__ import annotations

import dataclasses
import math

import pybullet
import pytest

from desk_tamp.geometry import wrap_angle
from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import Kind
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.holder import holder_inner_radius_m
from desk_tamp.sim.readback import Placement, read_state
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import SimObject, build_world
from desk_tamp.symbolic.grounding import symbolic_state

TABLE = {"top_z_m": 0.0, "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]}
HOLDER = {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1}
PEN_SIZE = {"length_m": 0.14, "width_m": 0.01, "height_m": 0.01}


def _scene(objects: list[dict]):
    return scene_from_dict({"format": "desk-tamp-scene", "version": 1, "name": "readback",
                            "table": TABLE, "pen_holder": HOLDER, "objects": objects})


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_builtin_scene_reads_back_as_itself(name):
    scene = builtin_scene(name)
    sim = Simulation(connect(), SimConfig())
    world = build_world(scene, sim=sim, seed=0)
    sim.settle(1.0)
    state = read_state(world)
    assert state.off_table == ()
    for obj in scene.objects:
        r = state.get(obj.id)
        assert math.hypot(r.pose.x_m - obj.pose.x_m, r.pose.y_m - obj.pose.y_m) < 0.003, obj.id
        assert abs(wrap_angle(r.pose.yaw_rad - obj.pose.yaw_rad)) < math.radians(1.0), obj.id
        assert r.support == obj.support, obj.id
        expected = Placement.TABLE if obj.support == "table" else Placement.ON_OBJECT
        assert r.placement is expected, obj.id
        assert abs(r.z_bottom_m - obj.z_m) < 0.003, obj.id
        assert r.tilt_rad < math.radians(1.0), obj.id
    assert [o.id for o in state.scene.objects] == [o.id for o in scene.objects]
    assert symbolic_state(state.scene) == symbolic_state(scene)
    sim.close()


def test_a_long_ruler_leaning_in_the_cup_reads_back_as_holder():
    """Its foot inside the cup, leaning on the rim: in the holder, though its centre lies
    outside the cup's radius; a pen lying across the rim is not in it."""
    scene = _scene([
        {"id": "ruler1", "kind": "ruler", "pose": {"x_m": 0.3, "y_m": 0.36, "yaw_rad": 0.0},
         "size": {"length_m": 0.3, "width_m": 0.03, "height_m": 0.002}, "on": "holder"},
    ])
    sim = Simulation(connect(), SimConfig())
    world = build_world(scene, sim=sim, seed=0)
    sim.settle(1.5)
    state = read_state(world)
    ruler = state.get("ruler1")
    assert math.hypot(ruler.pose.x_m - 0.3, ruler.pose.y_m - 0.36) > scene.holder.radius_m
    assert ruler.placement is Placement.HOLDER
    # A pen laid across the top of the cup rests on the rim: not in the holder.
    bc = sim.bc
    shape = bc.createCollisionShape(pybullet.GEOM_CYLINDER, radius=0.005, height=0.14,
                                    collisionFrameOrientation=pybullet.getQuaternionFromEuler(
                                        (0.0, math.pi / 2, 0.0)))
    pen = bc.createMultiBody(0.01, shape, basePosition=[0.3, 0.36, 0.11])
    template = scene_from_dict({"format": "desk-tamp-scene", "version": 1, "name": "rim",
                                "table": TABLE, "pen_holder": HOLDER, "objects": [
                                    {"id": "pen9", "kind": "pen", "size": PEN_SIZE,
                                     "pose": {"x_m": 0.6, "y_m": 0.0, "yaw_rad": 0.0}}]})
    rim_world = dataclasses.replace(world, objects={"pen9": SimObject("pen9", Kind.PEN, pen)},
                                    scene=template)
    sim.settle(0.5)
    assert read_state(rim_world).get("pen9").placement is not Placement.HOLDER
    sim.close()


def test_pen_in_the_holder_reads_back_as_holder():
    scene = _scene([
        {"id": "pen1", "kind": "pen", "pose": {"x_m": 0.3, "y_m": 0.36, "yaw_rad": 0.0},
         "size": PEN_SIZE, "on": "holder"},
        {"id": "pen2", "kind": "pen", "pose": {"x_m": 0.5, "y_m": 0.0, "yaw_rad": 0.3},
         "size": PEN_SIZE},
    ])
    sim = Simulation(connect(), SimConfig())
    world = build_world(scene, sim=sim, seed=0)
    sim.settle(1.0)
    state = read_state(world)
    pen = state.get("pen1")
    assert pen.placement is Placement.HOLDER and pen.support == "holder"
    # Standing in the cup, leaning on its wall: centre inside, underside on the cup floor.
    d = math.hypot(pen.pose.x_m - 0.3, pen.pose.y_m - 0.36)
    assert d < holder_inner_radius_m(scene.holder)
    assert 0.0 < pen.z_bottom_m < 0.01
    # Its length axis is near vertical (its z axis near horizontal): leaning 10-45°.
    assert math.radians(45.0) < pen.tilt_rad < math.radians(80.0)
    assert pen.top_z_m > scene.holder.height_m                # sticking out of the cup
    assert state.get("pen2").placement is Placement.TABLE
    assert ("in-holder", "pen1") in symbolic_state(state.scene)
    assert symbolic_state(state.scene) == symbolic_state(scene)
    sim.close()


def test_object_pushed_off_the_table_reads_back_off_table():
    scene = _scene([
        {"id": "eraser1", "kind": "eraser", "pose": {"x_m": 0.76, "y_m": 0.0, "yaw_rad": 0.0},
         "size": {"length_m": 0.06, "width_m": 0.022, "height_m": 0.011}},
        {"id": "pen1", "kind": "pen", "pose": {"x_m": 0.5, "y_m": 0.2, "yaw_rad": 0.3},
         "size": PEN_SIZE},
    ])
    sim = Simulation(connect(), SimConfig())
    world = build_world(scene, sim=sim, seed=0)
    body = world.objects["eraser1"].body_id
    bc = sim.bc

    def push() -> None:  # a 0.5 N push towards +x, the table's far edge at x = 0.8 m
        if sim.time_s < 1.0:
            at = bc.getBasePositionAndOrientation(body)[0]
            bc.applyExternalForce(body, -1, [0.5, 0.0, 0.0], at, pybullet.WORLD_FRAME)

    sim.add_hook(push)
    sim.settle(0.3)
    # Still on the table while it slides towards the edge.
    assert read_state(world).get("eraser1").placement in (Placement.TABLE, Placement.OFF_TABLE)
    sim.settle(1.5)
    state = read_state(world)
    eraser = state.get("eraser1")
    assert eraser.placement is Placement.OFF_TABLE and eraser.support is None
    assert eraser.z_bottom_m < -0.7                        # on the floor, 0.75 m down
    assert state.off_table == ("eraser1",)
    assert "eraser1" not in state.scene
    assert state.get("pen1").placement is Placement.TABLE
    sim.close()


def test_lifted_object_reads_back_unsupported():
    scene = _scene([
        {"id": "pen1", "kind": "pen", "pose": {"x_m": 0.5, "y_m": 0.0, "yaw_rad": 0.3},
         "size": PEN_SIZE},
    ])
    sim = Simulation(connect(), SimConfig())
    world = build_world(scene, sim=sim, seed=0)
    body = world.objects["pen1"].body_id
    bc = sim.bc
    mass = bc.getDynamicsInfo(body, -1)[0]

    def lift() -> None:  # twice its weight, upwards, for 0.1 s
        if sim.time_s < 0.6:
            at = bc.getBasePositionAndOrientation(body)[0]
            bc.applyExternalForce(body, -1, [0.0, 0.0, 2.0 * mass * 9.81], at,
                                  pybullet.WORLD_FRAME)

    sim.add_hook(lift)
    sim.settle(0.1)
    state = read_state(world)
    assert state.get("pen1").placement is Placement.UNSUPPORTED
    assert state.get("pen1").support is None
    assert state.scene.get("pen1").support == "table"   # the scene's best guess
    sim.settle(1.0)
    assert read_state(world).get("pen1").placement is Placement.TABLE
    sim.close()
