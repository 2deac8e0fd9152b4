"""Contact-adaptive sub-stepping: the physics step is divided while a body touches paper
and goes back to the plain step after the hold time (real pybullet)."""

from __future__ import annotations

import pybullet
import pytest

from desk_tamp.errors import InputError
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.paper import COLLISION_THICKNESS_M
from desk_tamp.sim.precision import (
    HOLD_S,
    PrecisionHook,
    contact_normal_force_n,
    install_precision_hook,
)
from desk_tamp.sim.simulation import Simulation, connect, per_substep_gain
from desk_tamp.sim.world import SimWorld, build_world

TABLE = {"top_z_m": 0.0, "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]}
HOLDER = {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1}
PAPER = {"id": "paper1", "kind": "paper", "gsm": 80, "pose": {"x_m": 0.55, "y_m": 0.0,
         "yaw_rad": 0.0}, "size": {"length_m": 0.297, "width_m": 0.21}}
PROBE_HALF_M = 0.008  # a 16 mm cube, about a fingertip
PROBE_MASS_KG = 0.05


def _world(config: SimConfig | None = None) -> SimWorld:
    scene = scene_from_dict({"format": "desk-tamp-scene", "version": 1, "name": "precision",
                             "table": TABLE, "pen_holder": HOLDER, "objects": [PAPER]})
    return build_world(scene, sim=Simulation(connect(), config or SimConfig()), seed=0)


def _engine_substeps(world: SimWorld) -> int:
    return world.sim.bc.getPhysicsEngineParameters()["numSubSteps"]


def _servoed_probe(world: SimWorld) -> tuple[int, int, PrecisionHook]:
    """A probe standing in for the robot, held by a servo-like fixed constraint (a test
    fixture, not a desk object) well above the sheet, and the precision hook watching it
    against paper1: (probe body, servo constraint, hook)."""
    bc = world.sim.bc
    shape = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[PROBE_HALF_M] * 3)
    probe = bc.createMultiBody(PROBE_MASS_KG, shape, -1, basePosition=[0.55, 0.0, 0.05])
    servo = bc.createConstraint(probe, -1, -1, -1, pybullet.JOINT_FIXED, [0.0, 0.0, 0.0],
                                [0.0, 0.0, 0.0], [0.55, 0.0, 0.05])
    hook = install_precision_hook(world.sim, robot_body=probe,
                                  paper_bodies=[world.objects["paper1"].body_id])
    return probe, servo, hook


def test_substeps_rise_on_contact_and_fall_after_the_hold_time():
    world = _world()
    sim, bc = world.sim, world.sim.bc
    _probe, servo, hook = _servoed_probe(world)
    sim.settle(0.1)
    assert not hook.precise and hook.substeps == 1 and _engine_substeps(world) == 0
    # Lowered onto the sheet (pressing 0.2 mm into it): sub-stepped while it touches.
    bc.changeConstraint(servo, [0.55, 0.0, COLLISION_THICKNESS_M + PROBE_HALF_M - 2e-4],
                        maxForce=3.0)
    sim.settle(0.5)
    assert hook.touching()
    assert hook.precise and _engine_substeps(world) == SimConfig().paper_press_substeps == 4
    # Lifted away: stays sub-stepped for the hold time, then back to the plain step.
    bc.changeConstraint(servo, [0.55, 0.0, 0.05], maxForce=3.0)
    sim.step(3)
    assert not hook.touching()
    sim.settle(HOLD_S * 0.5)
    assert hook.substeps == 4
    sim.settle(HOLD_S * 0.6)
    assert not hook.precise and _engine_substeps(world) == 0
    assert 0.4 < hook.precise_time_s < 0.5 + 2 * HOLD_S
    sim.close()


def test_pressing_a_body_that_lies_on_the_sheet_sub_steps_too():
    """The squeeze one body removed (slide-off-paper presses a ruler on its sheet): the
    probe on a plate lying on the sheet sub-steps; the probe on the bare table does not."""
    world = _world()
    sim, bc = world.sim, world.sim.bc
    plate_half = [0.04, 0.015, 0.001]  # a 2 mm ruler-like plate on the sheet
    plate = bc.createMultiBody(0.014, bc.createCollisionShape(
        pybullet.GEOM_BOX, halfExtents=plate_half), -1,
        basePosition=[0.55, 0.0, COLLISION_THICKNESS_M + plate_half[2]])
    probe, servo, hook = _servoed_probe(world)
    sim.settle(0.2)
    assert not hook.touching() and not hook.precise
    top = COLLISION_THICKNESS_M + 2 * plate_half[2]
    bc.changeConstraint(servo, [0.55, 0.0, top + PROBE_HALF_M - 2e-4], maxForce=3.0)
    sim.settle(0.5)
    assert bc.getContactPoints(bodyA=probe, bodyB=plate)
    assert not bc.getContactPoints(bodyA=probe, bodyB=world.objects["paper1"].body_id)
    assert hook.touching()
    assert hook.precise and _engine_substeps(world) == SimConfig().paper_press_substeps
    # Pressed on the table beside the sheet (the table has no mass): the plain step.
    bc.changeConstraint(servo, [0.55, 0.0, 0.05], maxForce=3.0)
    sim.settle(0.3)
    bc.resetBasePositionAndOrientation(probe, [0.55, 0.3, 0.05], [0, 0, 0, 1])
    bc.changeConstraint(servo, [0.55, 0.3, PROBE_HALF_M - 2e-4], maxForce=3.0)
    sim.settle(HOLD_S + 0.3)
    assert bc.getContactPoints(bodyA=probe, bodyB=world.table_body)
    assert not hook.touching() and not hook.precise
    sim.close()


@pytest.mark.parametrize("substeps", [1, 4, 8])
def test_a_resting_probe_weighs_its_weight_at_every_sub_step_setting(substeps):
    # pybullet reports the last sub-step's impulse over the whole step (1/n of the
    # force); corrected by the sub-steps the step ran with, the probe weighs m g.
    # The probe stands in for the robot, resting on the sheet: sub-stepped throughout.
    world = _world(SimConfig(paper_press_substeps=substeps))
    sim, bc = world.sim, world.sim.bc
    shape = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[PROBE_HALF_M] * 3)
    probe = bc.createMultiBody(PROBE_MASS_KG, shape, -1,
                               basePosition=[0.55, 0.0, COLLISION_THICKNESS_M + PROBE_HALF_M])
    hook = install_precision_hook(sim, robot_body=probe,
                                  paper_bodies=[world.objects["paper1"].body_id])
    assert hook.substeps_of_last_step() == 1
    sim.settle(1.0)
    assert hook.touching()
    assert hook.substeps_of_last_step() == substeps
    contacts = bc.getContactPoints(bodyA=probe)
    assert contacts
    weight_n = PROBE_MASS_KG * SimConfig().gravity_m_s2
    measured_n = sum(contact_normal_force_n(c, substeps=hook.substeps_of_last_step())
                     for c in contacts)
    assert measured_n == pytest.approx(weight_n, rel=0.02)
    if substeps > 1:
        assert sum(c[9] for c in contacts) == pytest.approx(weight_n / substeps, rel=0.02)
    sim.close()


def _motor_error_after_one_step(substeps: int, gain: float) -> float:
    """A hinged plate (no gravity) 0.1 rad off its target, driven by a position motor of
    ``gain`` per step (0: the raw pybullet gain 0.1): the fraction of its error left after
    one 1/240 s step run as ``substeps`` sub-steps. (0.1 rad: a larger error asks more
    than pybullet's 100 rad/s joint speed cap.)"""
    sim = Simulation(connect(), SimConfig(gravity_m_s2=0.0))
    bc = sim.bc
    sim.set_precision(substeps=substeps, solver_iterations=50)
    box = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.05, 0.01, 0.001])
    body = bc.createMultiBody(0.0, -1, -1, [0.0, 0.0, 1.0], linkMasses=[0.01],
                              linkCollisionShapeIndices=[box], linkVisualShapeIndices=[-1],
                              linkPositions=[[0.05, 0.0, 0.0]],
                              linkOrientations=[[0.0, 0.0, 0.0, 1.0]],
                              linkInertialFramePositions=[[0.0, 0.0, 0.0]],
                              linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]],
                              linkParentIndices=[0], linkJointTypes=[pybullet.JOINT_REVOLUTE],
                              linkJointAxis=[[1.0, 0.0, 0.0]])
    bc.resetJointState(body, 0, 0.1, 0.0)
    bc.setJointMotorControl2(body, 0, pybullet.POSITION_CONTROL, targetPosition=0.0,
                             targetVelocity=0.0, force=100.0,
                             positionGain=per_substep_gain(gain, substeps) if gain else 0.1,
                             velocityGain=1.0)
    sim.step()
    left = bc.getJointState(body, 0)[0] / 0.1
    sim.close()
    return left


@pytest.mark.parametrize("substeps", [1, 4, 8])
def test_a_motor_gain_per_step_corrects_the_same_fraction_at_any_sub_steps(substeps):
    # pybullet's position motor takes its dt from the sub-step: a gain of 0.1 corrects
    # 1 - 0.9^n of the error per step; rescaled, a tenth per step at any n.
    assert _motor_error_after_one_step(substeps, 0.1) == pytest.approx(0.9, abs=0.01)
    raw = _motor_error_after_one_step(substeps, 0.0)
    assert raw == pytest.approx(0.9 ** substeps, abs=0.01)


def test_the_hook_and_the_config_reject_bad_settings():
    sim = Simulation(connect(), SimConfig())
    with pytest.raises(ValueError):
        PrecisionHook(sim, robot_body=0, paper_bodies=[], hold_s=-1.0)
    sim.close()
    with pytest.raises(InputError, match="paper_press_substeps"):
        SimConfig(paper_press_substeps=0)
    with pytest.raises(InputError, match="paper_press_iterations"):
        SimConfig(paper_press_iterations=10)
    with pytest.raises(InputError, match="paper_strip_width_m"):
        SimConfig(paper_strip_width_m=0.0)


def _jaws_on_lifted_sheet(*, lower_jaw_gap_m: float) -> tuple[SimWorld, PrecisionHook]:
    """The sheet moved 5 cm above the table (a test fixture) and a fixed two-link probe
    standing in for the hand: its base 0.1 mm into the first strip's top face, its one
    link ``lower_jaw_gap_m`` below the strip's bottom face (negative: into it); two steps
    (the sheet falls 0.3 mm meanwhile)."""
    world = _world()
    bc = world.sim.bc
    paper = world.objects["paper1"].body_id
    position, orientation = bc.getBasePositionAndOrientation(paper)
    lifted = [position[0], position[1], position[2] + 0.05]
    bc.resetBasePositionAndOrientation(paper, lifted, orientation)
    half_strip = COLLISION_THICKNESS_M / 2
    box = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[PROBE_HALF_M] * 3)
    top = lifted[2] + half_strip + PROBE_HALF_M - 1e-4
    drop = 2 * (half_strip + PROBE_HALF_M) + lower_jaw_gap_m
    jaws = bc.createMultiBody(0.0, box, -1, basePosition=[lifted[0], lifted[1], top],
                              linkMasses=[0.0], linkCollisionShapeIndices=[box],
                              linkVisualShapeIndices=[-1], linkPositions=[[0.0, 0.0, -drop]],
                              linkOrientations=[[0.0, 0.0, 0.0, 1.0]],
                              linkInertialFramePositions=[[0.0, 0.0, 0.0]],
                              linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]],
                              linkParentIndices=[0], linkJointTypes=[pybullet.JOINT_FIXED],
                              linkJointAxis=[[0.0, 0.0, 1.0]])
    hook = install_precision_hook(world.sim, robot_body=jaws, paper_bodies=[paper])
    world.sim.step(2)
    return world, hook


def test_a_sheet_pinched_between_two_links_of_the_hand_sub_steps_in_the_air():
    """A fold held between the fingers is squeezed too (at the plain step the tips sank
    through the strips of a lifted fold and threw the sheet, C353 seed 3): two links on
    a sheet that touches nothing else sub-step; one link on it alone does not."""
    world, hook = _jaws_on_lifted_sheet(lower_jaw_gap_m=-2e-4)
    paper = world.objects["paper1"].body_id
    assert not world.sim.bc.getContactPoints(bodyA=paper, bodyB=world.table_body)
    assert hook.touching() and hook.precise
    world.sim.close()
    world, hook = _jaws_on_lifted_sheet(lower_jaw_gap_m=0.02)
    assert not hook.touching() and not hook.precise
    world.sim.close()
