"""Fault injection and the independent cross-check: each fault acts through physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from desk_tamp.cli.bench_sweeps import FAULT_CONDITIONS
from desk_tamp.execution.judge import judge
from desk_tamp.motion.trajectory import GripperEvent, Trajectory
from desk_tamp.refine.plan import HOME_Q_RAD, ActionRefinement
from desk_tamp.refine.sketch import SketchTiming
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.experiments.crosscheck import crosscheck
from desk_tamp.sim.experiments.faults import (
    CONDITIONS,
    FRICTION_SCALE_RANGE,
    LOW_PRESSURE_SCALE,
    VENT_S,
    FaultInjector,
    Faults,
    NoisyObserver,
    carry_window_s,
    fault_rng,
    push_object,
    scale_friction,
)
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import build_world
from desk_tamp.symbolic.planner import PlanStep


def _scene(*objects: dict) -> dict:
    return {"format": "desk-tamp-scene", "version": 1, "name": "faults",
            "table": {"top_z_m": 0.0, "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45],
                                                    [0.2, 0.45]]},
            "pen_holder": {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1},
            "objects": list(objects)}


ERASER = {"id": "eraser1", "kind": "eraser", "pose": {"x_m": 0.5, "y_m": 0.0, "yaw_rad": 0.3},
          "size": {"length_m": 0.06, "width_m": 0.022, "height_m": 0.011}}
BOOK = {"id": "book1", "kind": "book", "pose": {"x_m": 0.55, "y_m": -0.2, "yaw_rad": 0.0},
        "size": {"length_m": 0.24, "width_m": 0.17, "height_m": 0.015}}


@pytest.fixture
def world_and_robot():
    made = []

    def make(*objects: dict):
        sim = Simulation(connect(), SimConfig())
        made.append(sim)
        world = build_world(scene_from_dict(_scene(*objects)), sim=sim, seed=0)
        return world, SimRobot.load(sim, q_rad=HOME_Q_RAD)

    yield make
    for sim in made:
        sim.close()


def test_the_cli_offers_every_condition():
    assert FAULT_CONDITIONS == CONDITIONS
    assert Faults.condition("all").names == ("noise", "friction", "pressure", "drop", "nudge")
    assert Faults.condition("none").names == ()


@pytest.mark.parametrize("distance_m", [0.02, 0.04])
def test_a_nudge_pushes_an_object_by_force_as_far_as_drawn(world_and_robot, distance_m):
    world, robot = world_and_robot(ERASER, BOOK)
    before = read_state(world)
    moved = push_object(world, robot, "eraser1", direction_rad=math.pi / 2,
                        distance_m=distance_m)
    after = read_state(world)
    e0, e1 = before.get("eraser1").pose, after.get("eraser1").pose
    assert moved == pytest.approx(distance_m, abs=0.005)
    assert e1.y_m - e0.y_m == pytest.approx(distance_m, abs=0.005)
    assert abs(e1.x_m - e0.x_m) < 0.003
    assert after.get("eraser1").placement is before.get("eraser1").placement  # still on table
    b0, b1 = before.get("book1").pose, after.get("book1").pose
    assert math.dist((b0.x_m, b0.y_m), (b1.x_m, b1.y_m)) < 1e-4  # nothing else moved
    # A heavy book moves too (the force is capped but enough for a 2 cm shove).
    assert push_object(world, robot, "book1", direction_rad=0.0,
                       distance_m=0.02) == pytest.approx(0.02, abs=0.006)


def test_friction_factors_scale_every_link_of_every_body(world_and_robot):
    world, robot = world_and_robot(ERASER)
    bc = world.sim.bc
    bodies = [world.objects["eraser1"].body_id, world.table_body, robot.body_id]
    before = {b: [bc.getDynamicsInfo(b, k)[1] for k in range(-1, bc.getNumJoints(b))]
              for b in bodies}
    factors = scale_friction(world, robot, fault_rng("faults", 0, "friction"))
    assert all(FRICTION_SCALE_RANGE[0] <= f <= FRICTION_SCALE_RANGE[1] for f in factors)
    assert len(set(factors)) == len(factors)  # one draw per body
    order = [world.objects["eraser1"].body_id, world.table_body, world.holder_body,
             world.floor_body, robot.body_id]
    for body in bodies:
        factor = factors[order.index(body)]
        now = [bc.getDynamicsInfo(body, k)[1] for k in range(-1, bc.getNumJoints(body))]
        assert now == pytest.approx([f * factor for f in before[body]])


def test_low_pressure_bends_a_free_finger_less(world_and_robot):
    bends = []
    for scale in (1.0, LOW_PRESSURE_SCALE):
        world, robot = world_and_robot()
        robot.set_pressure_scale(scale)
        robot.grip("open")  # open: the fingers bend back freely, touching nothing
        world.sim.settle(1.0)
        bends.append(float(np.mean(robot.finger_bend_rad())))
    assert bends[0] < 0.0
    assert bends[1] / bends[0] == pytest.approx(LOW_PRESSURE_SCALE, rel=0.05)


def _carry_action(events: list[tuple[float, str]], duration_s: float,
                  name: str = "contact-grasp") -> ActionRefinement:
    """An action whose trajectory is only gripper events (times in s)."""
    trajectory = Trajectory((), tuple(GripperEvent(t, c) for t, c in events), duration_s)
    return ActionRefinement(index=0, step=PlanStep(name, ("pen1", "table")), variant="test",
                            trajectory=trajectory, sketches_tried=1, timing=SketchTiming())


def test_the_vent_falls_inside_the_carry():
    action = _carry_action([(1.0, "open"), (2.0, "close"), (5.0, "open")], 6.0)
    start, end = carry_window_s(action, fill_time_s=0.08)
    assert start == pytest.approx(2.08) and end == pytest.approx(5.0 - VENT_S)
    assert carry_window_s(_carry_action([(2.0, "close")], 4.0), fill_time_s=0.08)[1] == (
        pytest.approx(4.0 - VENT_S))
    push = _carry_action([(2.0, "close"), (5.0, "open")], 6.0, name="push-apart")
    assert carry_window_s(push, fill_time_s=0.08) is None  # a push carries nothing


def test_the_vent_drops_the_pressure_for_its_duration_then_restores_it(world_and_robot):
    world, robot = world_and_robot(ERASER)
    injector = FaultInjector(Faults(drop=True, pressure=True), scene_name="faults", seed=0)
    injector.on_world(world, robot)
    action = _carry_action([(0.1, "close"), (2.0, "open")], 2.5)
    injector.before_action(world, robot, index=1, action=action)
    vent = injector.record()["vent"]
    assert vent["action"] == 1 and 0.18 <= vent["at_s"] <= 1.7
    scales = []
    dt = world.sim.dt_s
    for _ in range(round(2.5 / dt)):
        world.sim.step(1)
        scales.append(robot._gripper.pressure_scale)
    vented = np.flatnonzero(np.array(scales) == 0.0)
    assert len(vented) * dt == pytest.approx(VENT_S, abs=2 * dt)
    assert vented[0] * dt == pytest.approx(vent["at_s"], abs=2 * dt)
    assert scales[-1] == LOW_PRESSURE_SCALE  # back to the (low) supply pressure
    injector.at_end(world)
    assert injector.record()["vent_happened"] is True


def test_noisy_observation_moves_what_the_planner_sees_only(world_and_robot):
    world, _ = world_and_robot(ERASER, BOOK)
    truth = read_state(world).scene
    seen = NoisyObserver(lambda w: read_state(w).scene, fault_rng("faults", 0, "noise"))(world)
    offsets = [math.dist((a.pose.x_m, a.pose.y_m), (b.pose.x_m, b.pose.y_m))
               for a, b in zip(truth.objects, seen.objects, strict=True)]
    assert all(0.0 < d < 0.02 for d in offsets)
    assert read_state(world).scene == truth  # the world did not move


def test_the_crosscheck_agrees_with_the_judge_on_built_worlds(world_and_robot):
    pen = {"id": "pen1", "kind": "pen", "pose": {"x_m": 0.3, "y_m": 0.36, "yaw_rad": 0.0},
           "size": {"length_m": 0.14, "width_m": 0.01, "height_m": 0.01}, "on": "holder"}
    world, _ = world_and_robot(pen)
    check, state = crosscheck(world), read_state(world)
    assert check.tidy and judge(world.scene, state.scene).tidy
    world, _ = world_and_robot(ERASER, BOOK)
    check, state = crosscheck(world), read_state(world)
    assert not check.tidy and check.failed == ("(in-holder eraser1)",)
    assert not judge(world.scene, state.scene).tidy


@pytest.mark.slow
def test_a_trial_under_every_fault_reports_what_happened_and_no_false_tidy(tmp_path):
    from desk_tamp.sim.experiments.faults_bench import (
        false_tidy,
        fault_tables,
        fault_trials,
        write_fault_report,
    )
    from desk_tamp.sim.experiments.sweep import run_sweep

    specs = fault_trials(names=("C321",), seeds=1, conditions=("all",), attempts=(3,))
    (record,) = run_sweep(specs, out_dir=tmp_path, progress=None)
    assert record["status"] != "error", record.get("reason")
    injected = record["injected"]
    assert injected["faults"] == ["noise", "friction", "pressure", "drop", "nudge"]
    assert len(injected["friction_factors"]) == 3 + 3 + 1  # objects, fixtures, robot
    assert injected["pressure_scale"] == LOW_PRESSURE_SCALE
    assert injected["vent"] is not None and injected["vent_happened"] is True
    assert "crosscheck" in injected and not false_tidy(record)
    assert record["tidy"] == injected["crosscheck"]["tidy"]
    assert "Gaussian noise" in record["observation"]
    (row,) = fault_tables([record])[0].rows
    assert row[0] == "all" and row[4] == 0  # no false tidy verdict
    report = write_fault_report([record], tmp_path)
    assert "false tidy" in report.read_text() and (tmp_path / "faults.png").is_file()
