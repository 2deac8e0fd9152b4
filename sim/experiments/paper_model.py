"""Sheet models compared by measurement: rest, press, grasp-and-place, cost.

Every candidate is a :class:`~desk_tamp.sim.config.SimConfig` (strip width, warm
starting, the press sub-steps and iterations) run through the same code as any rollout:

- *rest*: an 80 GSM A4 sheet alone on the table for 10 s; the largest distance of a
  strip from flat (mm), and the CPU cost per step (ms) in the first second and the last;
- *press*: the open fingertips pressed on the sheet as the paper grasp presses them,
  for its 0.5 s dwell (``tests/sim/test_paper_grasp_physics.py``); the least
  fingertip-table contact distance (mm; negative = a tip reached the table through it);
- *grasp*: the paper study's scene (A4 on the table, a B5 book beside it) perturbed by
  seed 0 … n-1, rolled out with one attempt: how often the sheet was lifted 5 cm, how
  often ``place-paper`` succeeded, how often the sheet ended within 5 mm and 3° of the
  planned pose (centred on the book with its yaw), and the real-time factor of the
  rollout's execution by CPU time (simulated s per CPU s: independent of other work on
  the machine, unlike wall time).

Run: ``python -m desk_tamp.sim.experiments.paper_model [--trials N] [--gsm G]``; it
prints a Markdown table (``docs/paper-model.md`` holds the last one).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from desk_tamp.execution.loop import RolloutEvent
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import Scene
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.experiments.perturb import perturb_scene
from desk_tamp.sim.experiments.primitives_bench import paper_scene
from desk_tamp.sim.experiments.scenes_bench import PLACE_TOL_DEG, PLACE_TOL_M
from desk_tamp.sim.paper import COLLISION_THICKNESS_M
from desk_tamp.sim.rollout import rollout
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import SimWorld, build_world

PLACE_TOL_RAD = math.radians(PLACE_TOL_DEG)
"""A placement is exact when the sheet's centre is within ``PLACE_TOL_M`` of the planned
one and its yaw within this of the planned yaw (rad; the scene benchmark's tolerance)."""
LIFT_M = 0.05
"""A sheet whose strips all rose this much above the table was lifted (m)."""


@dataclass(frozen=True)
class Candidate:
    """A sheet model to measure: its name and the simulation settings that make it."""

    name: str
    config: SimConfig


CANDIDATES: tuple[Candidate, ...] = (
    Candidate("15 mm strips, cold start, 600 iterations while touched (main before)",
              SimConfig(paper_strip_width_m=0.015, articulated_warm_starting=0.0,
                        paper_press_substeps=1, paper_press_iterations=600)),
    Candidate("15 mm strips, warm start 0.85, 2 sub-steps while pressed",
              SimConfig(paper_strip_width_m=0.015, paper_press_substeps=2)),
    Candidate("21 mm strips, warm start 0.85, 2 sub-steps while pressed",
              SimConfig(paper_press_substeps=2)),
    Candidate("21 mm strips, warm start 0.85, 4 sub-steps while pressed (chosen)", SimConfig()),
    Candidate("21 mm strips, warm start 0.85, plain step", SimConfig(paper_press_substeps=1)),
    Candidate("30 mm strips, warm start 0.85, 4 sub-steps while pressed",
              SimConfig(paper_strip_width_m=0.030)),
)
"""The strip chains compared (pybullet's cloth is measured apart: see the docs)."""


def _sheet_world(config: SimConfig, *, gsm: float) -> SimWorld:
    scene = scene_from_dict({
        "format": "desk-tamp-scene", "version": 1, "name": "sheet",
        "table": {"top_z_m": 0.0,
                  "outline_m": [[0.2, -0.45], [0.8, -0.45], [0.8, 0.45], [0.2, 0.45]]},
        "pen_holder": {"x_m": 0.3, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.1},
        "objects": [{"id": "paper1", "kind": "paper", "gsm": gsm,
                     "pose": {"x_m": 0.5, "y_m": 0.0, "yaw_rad": 0.0},
                     "size": {"length_m": 0.297, "width_m": 0.21}}]})
    return build_world(scene, sim=Simulation(connect(), config), seed=0)


def _strip_z_m(world: SimWorld) -> np.ndarray:
    so = world.objects["paper1"]
    bc = world.sim.bc
    return np.array([bc.getBasePositionAndOrientation(so.body_id)[0][2] if link < 0
                     else bc.getLinkState(so.body_id, link)[0][2] for link in so.link_indices])


def rest(config: SimConfig, *, gsm: float) -> tuple[float, float, float]:
    """(largest distance from flat over 10 s in mm, CPU ms per step in the first second,
    in the last second)."""
    world = _sheet_world(config, gsm=gsm)
    steps = round(1.0 / world.sim.dt_s)
    worst, costs = 0.0, []
    for _ in range(10):
        t0 = time.process_time()
        world.sim.step(steps)
        costs.append((time.process_time() - t0) / steps * 1000.0)
        worst = max(worst, float(np.max(np.abs(_strip_z_m(world) - COLLISION_THICKNESS_M / 2))))
    world.sim.close()
    return worst * 1000.0, costs[0], costs[-1]


@dataclass(frozen=True)
class GraspTrial:
    """One grasp-and-place rollout: what happened to the sheet, and what it cost."""

    lifted: bool
    succeeded: bool
    error_m: float
    error_rad: float
    sim_s: float
    cpu_s: float


def grasp_trial(config: SimConfig, *, gsm: float, seed: int) -> GraspTrial:
    """The paper study's scene at ``gsm``, perturbed by ``seed``, rolled out once."""
    scene: Scene = perturb_scene(scene_from_dict(json.loads(json.dumps(paper_scene(gsm)))),
                                 seed=seed).scene
    book = scene.get("book1")
    lowest_m = [-math.inf]
    world_box: list[SimWorld] = []
    cpu = {"start": 0.0, "total": 0.0}

    def observe(world: SimWorld) -> Scene:
        from desk_tamp.sim.readback import read_state

        if not world_box:
            world_box.append(world)
        return read_state(world).scene

    def on_event(event: RolloutEvent) -> None:
        if event.stage == "action" and event.fraction == 0.0:
            cpu["start"] = time.process_time()
        if event.stage == "action" and world_box:
            lowest_m[0] = max(lowest_m[0], float(np.min(_strip_z_m(world_box[0]))))
        if event.stage == "done":
            cpu["total"] += time.process_time() - cpu["start"]

    result = rollout(scene, seed=seed, config=config, max_attempts=1, observe=observe,
                     on_event=on_event)
    places = [a for a in result.actions if a.step.action == "place-paper"]
    succeeded = bool(places) and places[0].status.value == "succeeded"
    final = result.final_scene.get("paper1") if "paper1" in result.final_scene else None
    if final is None:
        error_m, error_rad = math.inf, math.inf
    else:
        error_m = math.hypot(final.pose.x_m - book.pose.x_m, final.pose.y_m - book.pose.y_m)
        d = (final.pose.yaw_rad - book.pose.yaw_rad + math.pi / 2) % math.pi - math.pi / 2
        error_rad = abs(d)
    return GraspTrial(lifted=lowest_m[0] > LIFT_M, succeeded=succeeded, error_m=error_m,
                      error_rad=error_rad, sim_s=result.sim_time_s, cpu_s=cpu["total"])


PRESS_HOLD_S = 0.5
"""How long the open tips are held pressed: the paper grasp's dwell before it closes (s)."""
PRESS_XY_M = (0.5, 0.01)
"""Where :func:`press_gap_m` presses: the open tips land 8 and 9 mm from strip seams."""


@dataclass(frozen=True)
class PressMeasurement:
    """The fingertips pressed on a sheet and held (:func:`press`): ``least_gap_m`` the
    least distance (m) Bullet reported between a fingertip and the table (negative: a tip
    reached the table through the sheet); ``tip_force_n`` each fingertip's normal force
    (N) on the sheet, fingers 1..4, averaged over the hold's second half and corrected
    for sub-steps (:func:`desk_tamp.sim.precision.contact_normal_force_n`)."""

    least_gap_m: float
    tip_force_n: tuple[float, ...]


def press(config: SimConfig, *, open_fingers: bool, hold_s: float,
          gsm: float = 80.0) -> PressMeasurement:
    """Fingertips pressed onto a sheet on the table and held ``hold_s`` (s): open, as the
    paper grasp presses them (the open tips' lowest points 2 mm below the sheet's top),
    or relaxed (straight) with the TCP 4 mm below the sheet's top."""
    from desk_tamp.motion.timing import time_parameterize
    from desk_tamp.motion.trajectory import Trajectory
    from desk_tamp.primitives.base import top_down
    from desk_tamp.primitives.paper_grasp import DEFAULT_PAPER_GRASP_PARAMS, open_tip
    from desk_tamp.refine.plan import HOME_Q_RAD
    from desk_tamp.robot import JointLimits, ik_closest_tcp
    from desk_tamp.sim.executor import PybulletExecutor
    from desk_tamp.sim.precision import contact_normal_force_n, install_precision_hook
    from desk_tamp.sim.robot import SimRobot

    world = _sheet_world(config, gsm=gsm)
    sim, bc = world.sim, world.sim.bc
    press_z_m = COLLISION_THICKNESS_M - (
        open_tip().lift_m + DEFAULT_PAPER_GRASP_PARAMS.press_depth_m if open_fingers else 0.004)
    q = []
    for z_m in (press_z_m + 0.05, press_z_m):
        found = ik_closest_tcp(top_down(x_m=PRESS_XY_M[0], y_m=PRESS_XY_M[1], z_m=z_m,
                                        yaw_rad=math.pi / 2), q[-1] if q else HOME_Q_RAD)
        q.append(np.array(found.q))
    robot = SimRobot.load(sim, q_rad=q[0])
    paper = world.objects["paper1"].body_id
    hook = install_precision_hook(sim, robot_body=robot.body_id, paper_bodies=[paper])
    fingers = robot.finger_link_indices
    least = [math.inf]
    forces: list[tuple[float, list[float]]] = []

    def watch() -> None:
        gaps = [c[8] for c in bc.getContactPoints(bodyA=robot.body_id, bodyB=world.table_body)
                if c[3] in fingers]
        least[0] = min([least[0], *gaps])
        n = hook.substeps_of_last_step()
        on_sheet = bc.getContactPoints(bodyA=robot.body_id, bodyB=paper)
        forces.append((sim.time_s, [sum(contact_normal_force_n(c, substeps=n)
                                        for c in on_sheet if c[3] == link)
                                    for link in fingers]))

    sim.add_hook(watch)
    grip = "open" if open_fingers else "relax"
    descent = time_parameterize(np.array(q), limits=JointLimits.ur5e_default(),
                                speed_fraction=0.2)
    assert descent.segment is not None, descent.detail
    trajectory = (Trajectory.empty().then_gripper(grip, dwell_s=0.5)
                  .then_segment(descent.segment, kind="cartesian", label="press")
                  .then_gripper(grip, dwell_s=hold_s))
    PybulletExecutor(sim, robot).execute(trajectory)
    end_s = sim.time_s
    sim.close()
    held = [f for t, f in forces if t >= end_s - hold_s / 2.0]
    return PressMeasurement(least_gap_m=least[0],
                            tip_force_n=tuple(float(v) for v in np.mean(held, axis=0)))


def press_gap_m(config: SimConfig, *, open_fingers: bool, hold_s: float,
                gsm: float = 80.0) -> float:
    """:func:`press`'s least fingertip-table distance (m)."""
    return press(config, open_fingers=open_fingers, hold_s=hold_s, gsm=gsm).least_gap_m


def measure(candidates: Sequence[Candidate], *, trials: int, gsm: float) -> list[str]:
    """The Markdown table rows (header first) of ``candidates``."""
    rows = ["| model | rest: off flat (mm) | rest: ms/step awake / asleep (CPU) "
            "| press: tip-table gap (mm) | lifted | place-paper succeeded "
            f"| within {PLACE_TOL_M * 1000:.0f} mm, {math.degrees(PLACE_TOL_RAD):.0f}° "
            "| RTF (CPU) |",
            "|---|---|---|---|---|---|---|---|"]
    for c in candidates:
        flat_mm, awake_ms, asleep_ms = rest(c.config, gsm=gsm)
        gap_mm = 1000.0 * press_gap_m(c.config, open_fingers=True, hold_s=PRESS_HOLD_S,
                                      gsm=gsm)
        ts = [grasp_trial(c.config, gsm=gsm, seed=k) for k in range(trials)]
        exact = sum(t.error_m <= PLACE_TOL_M and t.error_rad <= PLACE_TOL_RAD for t in ts)
        rtf = sum(t.sim_s for t in ts) / max(1e-9, sum(t.cpu_s for t in ts))
        rows.append(f"| {c.name} | {flat_mm:.3f} | {awake_ms:.2f} / {asleep_ms:.2f} "
                    f"| {gap_mm:+.3f} | {sum(t.lifted for t in ts)}/{trials} "
                    f"| {sum(t.succeeded for t in ts)}/{trials} | {exact}/{trials} "
                    f"| {rtf:.1f} |")
        print(rows[-1], flush=True)
    return rows


def main(argv: Sequence[str] | None = None) -> None:
    """Measure every candidate and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=5, help="grasp trials per model")
    parser.add_argument("--gsm", type=float, default=80.0, help="sheet grammage (g/m²)")
    args = parser.parse_args(argv)
    rows = measure(CANDIDATES, trials=args.trials, gsm=args.gsm)
    print("\n".join(rows))


if __name__ == "__main__":
    main()
