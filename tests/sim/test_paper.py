"""The paper chain: flat and still at rest, stable on a book, bends when its edge is
lifted, and stiffer at higher grammage (real pybullet)."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from desk_tamp.scene.io import scene_from_dict
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.paper import (
    COLLISION_THICKNESS_M,
    air_drag_rate_per_s,
    bending_stiffness_n_m,
    paper_layout,
)
from desk_tamp.sim.precision import install_precision_hook
from desk_tamp.sim.readback import Placement, read_state
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import SimWorld, build_world

TABLE = {"top_z_m": 0.0, "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]}
HOLDER = {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1}


def _paper(gsm: float, **extra) -> dict:
    return {"id": "paper1", "kind": "paper", "gsm": gsm,
            "pose": {"x_m": 0.55, "y_m": 0.0, "yaw_rad": 0.2},
            "size": {"length_m": 0.297, "width_m": 0.21}, **extra}


def _world(objects: list[dict]) -> SimWorld:
    scene = scene_from_dict({"format": "desk-tamp-scene", "version": 1, "name": "paper-test",
                             "table": TABLE, "pen_holder": HOLDER, "objects": objects})
    sim = Simulation(connect(), SimConfig())
    return build_world(scene, sim=sim, seed=0)


def _strip_positions(world: SimWorld) -> np.ndarray:
    so = world.objects["paper1"]
    bc = world.sim.bc
    out = [bc.getBasePositionAndOrientation(so.body_id)[0]]
    out += [bc.getLinkState(so.body_id, link)[0] for link in so.link_indices[1:]]
    return np.array(out)


def _hinge_angles(world: SimWorld) -> np.ndarray:
    so = world.objects["paper1"]
    joints = list(so.link_indices[1:])
    return np.array([s[0] for s in world.sim.bc.getJointStates(so.body_id, joints)])


def test_hinge_stiffness_follows_plate_theory():
    # D = E t^3 / 12 with E = 4 GPa, t = 0.1 mm at 80 GSM; k = D * L / w.
    assert bending_stiffness_n_m(80.0) == pytest.approx(4e9 * 1e-12 / 12.0, rel=1e-9)
    scene = scene_from_dict({"format": "desk-tamp-scene", "version": 1, "table": TABLE,
                             "pen_holder": HOLDER, "objects": [_paper(80)]})
    layout = paper_layout(scene.get("paper1"), strip_width_m=SimConfig().paper_strip_width_m)
    assert layout.strips == 10
    assert layout.hinge_stiffness_n_m_rad == pytest.approx(3.333e-4 * 0.297 / 0.021, rel=1e-3)
    assert layout.strip_mass_kg * layout.strips == pytest.approx(0.080 * 0.297 * 0.21)
    # Grammage cubed: 120 GSM is (120/60)^3 = 8 times stiffer than 60 GSM.
    assert bending_stiffness_n_m(120.0) / bending_stiffness_n_m(60.0) == pytest.approx(8.0)


def test_sheet_lies_flat_and_still_at_rest():
    world = _world([_paper(80)])
    world.sim.settle(1.0)
    before = _strip_positions(world)
    world.sim.settle(1.0)
    after = _strip_positions(world)
    # Flat on the table: every strip's centre at half the collision thickness.
    assert np.all(np.abs(after[:, 2] - COLLISION_THICKNESS_M / 2.0) < 5e-5)
    assert np.max(np.abs(_hinge_angles(world))) < 1e-3
    # No jitter, no sinking, no creep over a second.
    assert np.max(np.abs(after - before)) < 1e-5
    state = read_state(world)
    r = state.get("paper1")
    assert r.placement is Placement.TABLE
    assert math.hypot(r.pose.x_m - 0.55, r.pose.y_m) < 1e-3
    assert abs(r.pose.yaw_rad - 0.2) < math.radians(0.2)
    world.sim.close()


def test_sheet_on_a_book_is_stable():
    book = {"id": "book1", "kind": "book", "pose": {"x_m": 0.55, "y_m": 0.0, "yaw_rad": 0.2},
            "size": {"length_m": 0.26, "width_m": 0.185, "height_m": 0.012}}
    world = _world([book, _paper(80, on="book1")])
    world.sim.settle(1.0)
    before = _strip_positions(world)
    world.sim.settle(1.0)
    after = _strip_positions(world)
    assert np.max(np.abs(after - before)) < 2e-5
    state = read_state(world)
    assert state.get("paper1").placement is Placement.ON_OBJECT
    assert state.get("paper1").support == "book1"
    world.sim.close()


def _lift_edge(gsm: float, force_n: float) -> tuple[np.ndarray, np.ndarray]:
    """Pull the +y edge strip up with a constant force; strip heights and hinge angles."""
    world = _world([_paper(gsm)])
    so = world.objects["paper1"]
    bc = world.sim.bc
    edge = so.link_indices[-1]

    def pull() -> None:
        at = bc.getLinkState(so.body_id, edge)[0]
        bc.applyExternalForce(so.body_id, edge, [0.0, 0.0, force_n], at, pybullet.WORLD_FRAME)

    world.sim.add_hook(pull)
    world.sim.settle(4.0)
    z, q = _strip_positions(world)[:, 2], _hinge_angles(world)
    world.sim.settle(0.5)
    # Settled on a static equilibrium: the air drag has damped the lifted flap's slow
    # swing (~2 Hz) to a standstill (within 0.3 mm; it wandered by 1.5 mm undamped).
    assert np.max(np.abs(_strip_positions(world)[:, 2] - z)) < 3e-4
    world.sim.close()
    return z, q


def test_sheet_bends_when_its_edge_is_lifted_and_heavier_paper_is_stiffer():
    force_n = 0.02  # 20 mN: 2.7 (120 GSM) and 5.4 (60 GSM) times the edge strip's weight
    z60, q60 = _lift_edge(60.0, force_n)
    z120, q120 = _lift_edge(120.0, force_n)
    for z, q in ((z60, q60), (z120, q120)):
        assert z[-1] > 0.001                                  # the edge rose
        assert z[0] < COLLISION_THICKNESS_M                   # the far edge stayed down
        assert np.max(np.abs(q)) > math.radians(1.0)          # by bending, not tilting
    # Under the same load the 120 GSM sheet bends less (8x the stiffness, 2x the weight).
    assert np.max(np.abs(q120)) < 0.6 * np.max(np.abs(q60))


def test_air_drag_matches_the_terminal_velocity_of_a_falling_sheet():
    # 80 GSM falling flat: v_t = sqrt(2 * 0.08 * 9.81 / (1.2 * 1.17)) = 1.057 m/s.
    assert 9.81 / air_drag_rate_per_s(80.0) == pytest.approx(1.057, abs=0.002)
    # Heavier paper falls faster: less drag per unit mass.
    assert air_drag_rate_per_s(120.0) < air_drag_rate_per_s(60.0)


def test_a_bent_sheet_springs_back_flat_when_released():
    world = _world([_paper(120)])
    so = world.objects["paper1"]
    bc = world.sim.bc
    edge = so.link_indices[-1]
    lifting = [True]

    def pull() -> None:
        if lifting[0]:
            at = bc.getLinkState(so.body_id, edge)[0]
            bc.applyExternalForce(so.body_id, edge, [0.0, 0.0, 0.03], at, pybullet.WORLD_FRAME)

    world.sim.add_hook(pull)
    world.sim.settle(1.0)
    assert _strip_positions(world)[-1, 2] > 0.005
    lifting[0] = False
    world.sim.settle(2.0)
    assert np.all(np.abs(_strip_positions(world)[:, 2] - COLLISION_THICKNESS_M / 2.0) < 1e-4)
    assert np.max(np.abs(_hinge_angles(world))) < 2e-3
    world.sim.close()


def test_a_sheet_pinched_under_a_pressed_box_stays_stable():
    # Pinched between a pressed box and the table, the strips stay flat and still under
    # their in-solver hinge motors, and (with the precise solver) carry the box.
    world = _world([_paper(80)])
    sim, bc = world.sim, world.sim.bc
    so = world.objects["paper1"]
    half_m = 0.008
    shape = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[half_m] * 3)
    box = bc.createMultiBody(0.05, shape, -1,
                             basePosition=[0.55, 0.0, COLLISION_THICKNESS_M + half_m])
    install_precision_hook(sim, robot_body=box, paper_bodies=[so.body_id])
    start_s = sim.time_s

    def press() -> None:
        at = bc.getBasePositionAndOrientation(box)[0]
        force_n = 3.0 * min(1.0, (sim.time_s - start_s) / 0.25)
        bc.applyExternalForce(box, -1, [0.0, 0.0, -force_n], at, pybullet.WORLD_FRAME)

    sim.add_hook(press)
    sim.settle(2.0)
    z = _strip_positions(world)[:, 2]
    assert np.all(np.abs(z - COLLISION_THICKNESS_M / 2.0) < 2e-4)
    assert np.max(np.abs(_hinge_angles(world))) < math.radians(2.0)
    # It rests on the sheet (Bullet lets it sink ~0.1 mm into the 0.5 mm strip), not the table.
    assert bc.getBasePositionAndOrientation(box)[0][2] - half_m > 0.5 * COLLISION_THICKNESS_M
    sim.close()


def test_a_sleeping_sheet_wakes_when_something_lands_on_it():
    # The sheet overhangs its book by 35 mm at its +y long edge; after 3 s at rest it is
    # asleep (Bullet's deactivation). A 20 g box dropped on the overhang wakes it: the
    # overhang bends down under the box (it stays put if the sheet were not woken).
    book = {"id": "book1", "kind": "book", "pose": {"x_m": 0.55, "y_m": -0.035, "yaw_rad": 0.0},
            "size": {"length_m": 0.26, "width_m": 0.21, "height_m": 0.012}}
    sheet = dict(_paper(80, on="book1"), pose={"x_m": 0.55, "y_m": 0.0, "yaw_rad": 0.0})
    world = _world([book, sheet])
    world.sim.settle(3.0)
    before = _strip_positions(world)
    bc = world.sim.bc
    half_m = 0.01
    shape = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[half_m] * 3)
    top_m = before[-1, 2] + COLLISION_THICKNESS_M / 2
    bc.createMultiBody(0.02, shape, -1, basePosition=[0.55, 0.095, top_m + half_m + 0.01])
    world.sim.settle(1.0)
    after = _strip_positions(world)
    assert after[-1, 2] < before[-1, 2] - 0.002  # the edge strip went down
    assert np.max(np.abs(after[:3, 2] - before[:3, 2])) < 5e-4  # the far part stays on the book
    world.sim.close()
