"""Articulated warm starting: a light sheet strip carries a sustained press at the default
solver iterations only when the multibody solver is warm started (real pybullet)."""
# The press runs as the rollout runs it: the precision hook sub-steps while the probe
# (standing in for a fingertip) touches the sheet.

from __future__ import annotations

import pybullet
import pytest

from desk_tamp.scene.io import scene_from_dict
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.paper import COLLISION_THICKNESS_M
from desk_tamp.sim.precision import install_precision_hook
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.warm_start import WarmStartError, enable_articulated_warm_starting
from desk_tamp.sim.world import build_world

TABLE = {"top_z_m": 0.0, "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]}
HOLDER = {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1}
PAPER = {"id": "paper1", "kind": "paper", "gsm": 80, "pose": {"x_m": 0.55, "y_m": 0.0,
         "yaw_rad": 0.0}, "size": {"length_m": 0.297, "width_m": 0.21}}
PROBE_HALF_M = 0.008  # a 16 mm cube, about a fingertip
PROBE_MASS_KG = 0.05
PRESS_N = 2.0
PRESS_RAMP_S = 0.25


def _press_box_on_sheet(config: SimConfig) -> tuple[float, float]:
    """Press a 50 g, 16 mm box onto an 80 GSM sheet, the force rising to 2 N over 0.25 s,
    for 1 s; return the box's bottom height (m) and the normal force (N) on the paper."""
    scene = scene_from_dict({"format": "desk-tamp-scene", "version": 1, "name": "press",
                             "table": TABLE, "pen_holder": HOLDER, "objects": [PAPER]})
    sim = Simulation(connect(), config)
    world = build_world(scene, sim=sim, seed=0)
    bc = sim.bc
    paper = world.objects["paper1"].body_id
    shape = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[PROBE_HALF_M] * 3)
    probe = bc.createMultiBody(PROBE_MASS_KG, shape, -1,
                               basePosition=[0.55, 0.0, COLLISION_THICKNESS_M + PROBE_HALF_M])
    install_precision_hook(sim, robot_body=probe, paper_bodies=[paper])
    start_s = sim.time_s

    def press() -> None:
        at = bc.getBasePositionAndOrientation(probe)[0]
        force_n = PRESS_N * min(1.0, (sim.time_s - start_s) / PRESS_RAMP_S)
        bc.applyExternalForce(probe, -1, [0.0, 0.0, -force_n], at, pybullet.WORLD_FRAME)

    sim.add_hook(press)
    sim.settle(1.0)
    bottom_m = bc.getBasePositionAndOrientation(probe)[0][2] - PROBE_HALF_M
    # pybullet reports the last sub-step's impulse over the whole step: scale it back.
    substeps = max(1, bc.getPhysicsEngineParameters()["numSubSteps"])
    force_n = substeps * sum(c[9] for c in bc.getContactPoints(bodyA=probe, bodyB=paper))
    sim.close()
    return bottom_m, force_n


def test_the_sheet_carries_a_pressed_box_only_when_warm_started():
    load_n = PRESS_N + PROBE_MASS_KG * 9.81
    # Bullet's default cold start at 50 iterations and the plain step: the box sinks
    # through the 1 mm sheet onto the table, and the sheet carries a fraction of it
    # (cold with 2 sub-steps: on the table too, 0.93 N; cold with the default 4: 2.5 N).
    bottom_m, force_n = _press_box_on_sheet(SimConfig(articulated_warm_starting=0.0,
                                                      paper_press_substeps=1))
    assert bottom_m < 0.2 * COLLISION_THICKNESS_M
    assert force_n < 0.2 * load_n
    # Warm started (the default config), same iterations and sub-steps: the sheet
    # carries the press.
    assert SimConfig().solver_iterations == 50
    bottom_m, force_n = _press_box_on_sheet(SimConfig())
    assert bottom_m > 0.5 * COLLISION_THICKNESS_M  # on the sheet (sunk ~0.05 mm into it)
    assert force_n > 0.9 * load_n


def test_enabling_rejects_bad_factors_and_unconnected_clients():
    client = pybullet.connect(pybullet.DIRECT)
    try:
        enable_articulated_warm_starting(client, factor=0.5)  # a connected client: fine
        with pytest.raises(WarmStartError, match="factor"):
            enable_articulated_warm_starting(client, factor=1.5)
    finally:
        pybullet.disconnect(client)
    with pytest.raises(WarmStartError, match="not connected"):
        enable_articulated_warm_starting(client, factor=1.0)
    with pytest.raises(WarmStartError, match="outside"):
        enable_articulated_warm_starting(10**6, factor=1.0)


def test_the_config_checks_the_warm_start_fraction():
    with pytest.raises(Exception, match="articulated_warm_starting"):
        SimConfig(articulated_warm_starting=1.2)
