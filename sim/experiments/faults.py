"""Injected faults: what a real desk does to a plan, done to a rollout through physics.

Five faults (the issue's, with its magnitudes), each drawn from a seeded generator
(:func:`fault_rng`), alone or together:

- ``noise``: the planner observes every pose off by Gaussian noise (σ = 3 mm in x and y,
  2° in yaw); physics, the per-action checks and the verdict keep the truth.
- ``friction``: every link of every body (objects, table, holder, floor, robot) gets
  its friction coefficients scaled by a factor drawn uniformly in [0.7, 1.3], before
  the first step.
- ``pressure``: the gripper's supply pressure is 20 % low throughout (weaker grasp).
- ``drop``: during the first carry (an action that picks an object up, from the gripper's
  "close" to its "open"), the valve vents for 0.3 s at an instant drawn uniformly in
  the carry: the supply pressure goes to zero and comes back, through the valve's
  first-order fill (an external fault, not a pose change).
- ``nudge``: once, between two actions (after action 2 or 3, drawn, is planned and
  before it runs, so the plan is stale), a person pushes one
  object (drawn among those not in the holder) 2-4 cm in a random direction: a servoed
  horizontal force over 0.2 s, capped at :data:`NUDGE_MAX_FORCE_N`, applied to every
  link in proportion to its mass; the desk then settles for 0.5 s. No pose is ever set.

:class:`FaultInjector` is the rollout's :class:`~desk_tamp.sim.rollout.RolloutHooks`;
:class:`NoisyObserver` its observer. Both record what they did (:meth:`record`).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from desk_tamp.errors import InputError
from desk_tamp.geometry import Pose2D, wrap_angle
from desk_tamp.refine.plan import ActionRefinement
from desk_tamp.scene.model import HOLDER, Scene
from desk_tamp.sim.experiments.crosscheck import crosscheck
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.world import SimWorld

FAULTS = ("noise", "friction", "pressure", "drop", "nudge")
"""The fault names, in report order."""
CONDITIONS = ("none", *FAULTS, "all")
"""What a fault trial injects: nothing, one fault, or all five together."""
NOISE_XY_SIGMA_M = 0.003
"""Observation noise on x and y (m, one σ), the issue's 3 mm."""
NOISE_YAW_SIGMA_RAD = math.radians(2.0)
"""Observation noise on yaw (rad, one σ), the issue's 2°."""
FRICTION_SCALE_RANGE = (0.7, 1.3)
"""Range of the per-body friction factor (uniform), the issue's ±30 %."""
LOW_PRESSURE_SCALE = 0.8
"""Supply pressure with the ``pressure`` fault: 20 % low."""
VENT_S = 0.3
"""How long the valve vents in the ``drop`` fault (s)."""
NUDGE_DISTANCE_M = (0.02, 0.04)
"""Range of the nudge's intended displacement (m, uniform)."""
NUDGE_S = 0.2
"""Duration of the nudge's push (s)."""
NUDGE_SETTLE_S = 0.5
"""The desk settles this long after a nudge (s), as after a failed action."""
NUDGE_MAX_FORCE_N = 20.0
"""Cap on the pushing force (N): a firm push of a hand on a desk object."""
NUDGE_NATURAL_HZ = 15.0
"""Bandwidth of the hand's servo along the push (Hz, critically damped)."""
CARRYING_ACTIONS = frozenset({"contact-grasp", "push-grasp-table-edge", "push-grasp-book-edge",
                              "pry-and-stack", "place-paper", "set-paper-aside"})
"""Domain actions that pick an object up and carry it (the ``drop`` fault's targets)."""


@dataclass(frozen=True)
class Faults:
    """Which faults a trial injects (plain data in a trial spec)."""

    noise: bool = False
    friction: bool = False
    pressure: bool = False
    drop: bool = False
    nudge: bool = False

    @classmethod
    def condition(cls, name: str) -> Faults:
        """The faults of condition ``name`` (one of :data:`CONDITIONS`)."""
        if name == "none":
            return cls()
        if name == "all":
            return cls(**{f: True for f in FAULTS})
        if name not in FAULTS:
            raise InputError("faults", f"{name!r}; valid: {', '.join(CONDITIONS)}")
        return cls(**{name: True})

    @property
    def names(self) -> tuple[str, ...]:
        """The injected faults, in :data:`FAULTS` order."""
        return tuple(f for f in FAULTS if getattr(self, f))


def fault_rng(scene_name: str, seed: int, fault: str) -> np.random.Generator:
    """The generator of one fault's draws in a trial (stable across runs and machines;
    one stream per fault, so a fault draws the same alone as combined with others)."""
    return np.random.default_rng([zlib.crc32(scene_name.encode("utf-8")), seed,
                                  zlib.crc32(fault.encode("utf-8"))])


class NoisyObserver:
    """What ``inner`` observes (the simulated state read back), with every pose off by
    Gaussian noise."""

    def __init__(self, inner: Callable[[SimWorld], Scene], rng: np.random.Generator) -> None:
        self._inner = inner
        self._rng = rng

    def __call__(self, world: SimWorld) -> Scene:
        """The observed scene with noisy poses (the world is not touched)."""
        scene = self._inner(world)
        objects = []
        for obj in scene.objects:
            dx, dy = self._rng.normal(0.0, NOISE_XY_SIGMA_M, size=2)
            dyaw = self._rng.normal(0.0, NOISE_YAW_SIGMA_RAD)
            pose = Pose2D(obj.pose.x_m + float(dx), obj.pose.y_m + float(dy),
                          wrap_angle(obj.pose.yaw_rad + float(dyaw)))
            objects.append(dataclasses.replace(obj, pose=pose))
        return dataclasses.replace(scene, objects=tuple(objects))


def _bodies(world: SimWorld, robot: SimRobot) -> list[int]:
    ids = [so.body_id for so in world.objects.values()]
    return [*ids, world.table_body, world.holder_body, world.floor_body, robot.body_id]


def scale_friction(world: SimWorld, robot: SimRobot, rng: np.random.Generator) -> list[float]:
    """Scale every link's lateral and rolling friction by its body's drawn factor."""
    bc = world.sim.bc
    factors = []
    for body in _bodies(world, robot):
        factor = float(rng.uniform(*FRICTION_SCALE_RANGE))
        factors.append(factor)
        for link in range(-1, bc.getNumJoints(body)):
            info = bc.getDynamicsInfo(body, link)
            bc.changeDynamics(body, link, lateralFriction=info[1] * factor,
                              rollingFriction=info[6] * factor)
    return factors


def _centre(world: SimWorld, object_id: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Mass-weighted centre (m), velocity (m/s) and total mass (kg) of one object."""
    bc = world.sim.bc
    so = world.objects[object_id]
    positions, velocities, masses = [], [], []
    for link in so.link_indices:
        masses.append(bc.getDynamicsInfo(so.body_id, link)[0])
        if link < 0:
            positions.append(bc.getBasePositionAndOrientation(so.body_id)[0])
            velocities.append(bc.getBaseVelocity(so.body_id)[0])
        else:
            state = bc.getLinkState(so.body_id, link, computeLinkVelocity=1)
            positions.append(state[0])
            velocities.append(state[6])
    m = np.asarray(masses)
    total = float(m.sum())
    return (np.asarray(positions).T @ m / total, np.asarray(velocities).T @ m / total, total)


def push_object(world: SimWorld, robot: SimRobot, object_id: str, *, direction_rad: float,
                distance_m: float) -> float:
    """Push ``object_id`` ``distance_m`` along ``direction_rad`` (base frame) as a hand
    would; return the horizontal distance it actually moved (m) after settling.

    The hand servos the object's centre along a smooth (cubic) path over NUDGE_S with a
    horizontal force capped at NUDGE_MAX_FORCE_N, shared by its links by mass; the arm
    holds still; then the desk settles for NUDGE_SETTLE_S.
    """
    sim, bc = world.sim, world.sim.bc
    so = world.objects[object_id]
    start, _, total = _centre(world, object_id)
    u = np.array([math.cos(direction_rad), math.sin(direction_rad), 0.0])
    omega = 2.0 * math.pi * NUDGE_NATURAL_HZ
    steps = max(1, round(NUDGE_S / sim.dt_s))
    q_hold = robot.arm_q_rad()
    masses = [bc.getDynamicsInfo(so.body_id, link)[0] for link in so.link_indices]
    for k in range(steps):
        s = (k + 1) / steps
        target = start + u * distance_m * (3 * s**2 - 2 * s**3)
        v_target = u * distance_m * (6 * s - 6 * s**2) / NUDGE_S
        position, velocity, _ = _centre(world, object_id)
        accel = omega**2 * (target - position) + 2.0 * omega * (v_target - velocity)
        force = total * accel
        force[2] = 0.0
        norm = float(np.linalg.norm(force))
        if norm > NUDGE_MAX_FORCE_N:
            force *= NUDGE_MAX_FORCE_N / norm
        for link, mass in zip(so.link_indices, masses, strict=True):
            at = (bc.getBasePositionAndOrientation(so.body_id)[0] if link < 0
                  else bc.getLinkState(so.body_id, link)[0])
            bc.applyExternalForce(so.body_id, link, (force * mass / total).tolist(), at,
                                  bc.WORLD_FRAME)
        robot.command_arm(q_rad=q_hold, qd_rad_s=np.zeros_like(q_hold))
        sim.step(1)
    for _ in range(max(1, round(NUDGE_SETTLE_S / sim.dt_s))):
        robot.command_arm(q_rad=q_hold, qd_rad_s=np.zeros_like(q_hold))
        sim.step(1)
    end, _, _ = _centre(world, object_id)
    return float(np.linalg.norm((end - start)[:2]))


def carry_window_s(action: ActionRefinement, *, fill_time_s: float) -> tuple[float, float] | None:
    """When ``action`` carries its object (s on its trajectory clock): from the first
    "close" plus the valve's fill time to the next "open" less VENT_S; None if none."""
    if action.step.action not in CARRYING_ACTIONS:
        return None
    events = action.trajectory.gripper_events
    closes = [e.time_s for e in events if e.command == "close"]
    if not closes:
        return None
    opens = [e.time_s for e in events if e.command == "open" and e.time_s > closes[0]]
    end = (opens[0] if opens else action.trajectory.duration_s) - VENT_S
    start = closes[0] + fill_time_s
    return (start, end) if end > start else None


class FaultInjector:
    """The rollout hooks of a fault trial (see the module docstring); records what it did
    and, at the end, the independent cross-check of the final state
    (:func:`~.crosscheck.crosscheck`). ``scene_name`` and ``seed`` seed the draws."""

    def __init__(self, faults: Faults, *, scene_name: str, seed: int) -> None:
        self.faults = faults
        self._rngs = {f: fault_rng(scene_name, seed, f) for f in FAULTS}
        self._robot: SimRobot | None = None
        self._world: SimWorld | None = None
        self._nominal_pressure = LOW_PRESSURE_SCALE if faults.pressure else 1.0
        self._vent_start_s: float | None = None
        self._vent_state = "armed" if faults.drop else "off"
        self._nudge_at: int | None = None
        self.log: dict[str, Any] = {"faults": list(faults.names)}

    def on_world(self, world: SimWorld, robot: SimRobot) -> None:
        """Scale frictions, lower the pressure, install the vent's step hook."""
        self._world, self._robot = world, robot
        if self.faults.friction:
            self.log["friction_factors"] = scale_friction(world, robot, self._rngs["friction"])
        if self.faults.pressure:
            robot.set_pressure_scale(LOW_PRESSURE_SCALE)
            self.log["pressure_scale"] = LOW_PRESSURE_SCALE
        if self.faults.drop:
            world.sim.add_hook(self._vent_step)
            self.log["vent"] = None
        if self.faults.nudge:
            self.log["nudge"] = None

    def before_action(self, world: SimWorld, robot: SimRobot, *, index: int,
                      action: ActionRefinement) -> None:
        """Arm the vent on the first carry; nudge an object before the drawn action."""
        if self._vent_state == "armed":
            window = carry_window_s(action, fill_time_s=robot.gripper.fill_time_s)
            if window is not None:
                at = float(self._rngs["drop"].uniform(*window))
                self._vent_start_s = world.sim.time_s + at
                self._vent_state = "pending"
                self.log["vent"] = {"action": index, "step": str(action.step),
                                    "at_s": at, "duration_s": VENT_S}
        if self.faults.nudge and self._nudge_at is None:
            # Drawn at the first action: before action 2 or 3, i.e. between two actions;
            # the object, direction and distance are drawn when it happens.
            self._nudge_at = int(self._rngs["nudge"].integers(2, 4))
        if self.faults.nudge and index == self._nudge_at and self.log["nudge"] is None:
            self._nudge(world, robot, index)

    def _nudge(self, world: SimWorld, robot: SimRobot, index: int) -> None:
        state = read_state(world)
        free = sorted(r.id for r in state.objects if r.support not in (HOLDER, None))
        if not free:
            self.log["nudge"] = {"before_action": index, "object": None}
            return
        rng = self._rngs["nudge"]
        target = free[int(rng.integers(len(free)))]
        direction = float(rng.uniform(-math.pi, math.pi))
        distance = float(rng.uniform(*NUDGE_DISTANCE_M))
        moved = push_object(world, robot, target, direction_rad=direction, distance_m=distance)
        self.log["nudge"] = {"before_action": index, "object": target,
                             "direction_rad": direction, "intended_m": distance,
                             "moved_m": moved}

    def _vent_step(self) -> None:
        """Step hook: vent the valve from the drawn instant for VENT_S, then restore it."""
        if self._vent_state not in ("pending", "venting") or self._robot is None:
            return
        assert self._world is not None and self._vent_start_s is not None
        now = self._world.sim.time_s
        if self._vent_state == "pending" and now >= self._vent_start_s:
            self._robot.set_pressure_scale(0.0)
            self._vent_state = "venting"
        elif self._vent_state == "venting" and now >= self._vent_start_s + VENT_S:
            self._robot.set_pressure_scale(self._nominal_pressure)
            self._vent_state = "done"

    def observer(self, inner: Callable[[SimWorld], Scene]) -> Callable[[SimWorld], Scene]:
        """The trial's observer: ``inner`` with the ``noise`` fault's noise, if injected."""
        return NoisyObserver(inner, self._rngs["noise"]) if self.faults.noise else inner

    def at_end(self, world: SimWorld) -> None:
        """Cross-check the final state; record which faults actually happened."""
        self.log["crosscheck"] = crosscheck(world).record()
        if self.faults.drop:
            self.log["vent_happened"] = self._vent_state == "done"
        if self.faults.nudge:
            nudge = self.log.get("nudge")
            self.log["nudge_happened"] = bool(nudge and nudge.get("object"))

    def record(self) -> dict[str, Any]:
        """What was injected, JSON-ready (m, rad, s)."""
        return dict(self.log)
