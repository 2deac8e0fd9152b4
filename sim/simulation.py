"""One pybullet client with a clock and the per-step force hooks of the models in it.

Spring-loaded joints (paper hinges, the gripper's passive finger compliance) need a
torque computed from the current joint state before every step; their owners register
a hook here instead of stepping the engine themselves, so every ``step`` advances all
models together.
"""

from __future__ import annotations

from collections.abc import Callable

import pybullet
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.warm_start import enable_articulated_warm_starting

StepHook = Callable[[], None]


def per_substep_gain(gain_per_step: float, substeps: int) -> float:
    """The position gain of a pybullet joint motor that corrects ``gain_per_step`` of its
    error per base step when the step runs ``substeps`` sub-steps.

    pybullet's position motor (``v_target = kp * (q_ref - q) / dt + ...``) takes ``dt`` as
    the *sub-step*, so a gain ``kp`` corrects ``1 - (1 - kp)^n`` of the error per step at
    ``n`` sub-steps (measured: kp 0.1 leaves 0.9, 0.81, 0.66 of a joint's error after one
    step at 1, 2, 4 sub-steps); ``1 - (1 - gain)^(1/n)`` restores the per-step rate."""
    if substeps < 1:
        raise ValueError(f"substeps {substeps} < 1")
    if not 0.0 <= gain_per_step <= 1.0:
        raise ValueError(f"gain_per_step {gain_per_step}; valid: 0 to 1")
    if substeps == 1:
        return gain_per_step
    return 1.0 - (1.0 - gain_per_step) ** (1.0 / substeps)


def connect(*, gui: bool = False) -> BulletClient:
    """A new pybullet client: DIRECT (headless) by default, the GUI with ``gui=True``."""
    return BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)


class Simulation:
    """A pybullet client configured by a :class:`SimConfig`, with a clock (s) and hooks."""

    def __init__(self, bc: BulletClient, config: SimConfig) -> None:
        self.bc = bc
        self.config = config
        self.time_s = 0.0
        self.steps = 0
        #: Physics sub-steps of the coming step (1 = the plain step); see :meth:`set_precision`.
        self.substeps = 1
        #: Physics sub-steps the last completed step ran with (pybullet's contact forces
        #: read now are that step's; see :mod:`desk_tamp.sim.precision`).
        self.last_step_substeps = 1
        self._hooks: list[StepHook] = []
        bc.resetSimulation()
        bc.setGravity(0.0, 0.0, -config.gravity_m_s2)
        bc.setPhysicsEngineParameter(
            fixedTimeStep=config.time_step_s,
            numSolverIterations=config.solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
        )
        if config.articulated_warm_starting > 0.0:
            enable_articulated_warm_starting(bc._client,
                                             factor=config.articulated_warm_starting)

    @property
    def dt_s(self) -> float:
        """The physics step (s)."""
        return self.config.time_step_s

    def add_hook(self, hook: StepHook, *, first: bool = False) -> None:
        """Run ``hook`` before every physics step (it applies joint torques); ``first``
        puts it before the hooks already registered."""
        if first:
            self._hooks.insert(0, hook)
        else:
            self._hooks.append(hook)

    def set_precision(self, *, substeps: int, solver_iterations: int) -> None:
        """Run the coming steps with ``substeps`` equal sub-steps (1 = the plain step) and
        ``solver_iterations`` solver iterations per sub-step. Joint motors whose gain is
        per step read :attr:`substeps` (:func:`per_substep_gain`)."""
        if substeps < 1:
            raise ValueError(f"substeps {substeps} < 1")
        # pybullet: 0 sub-steps = the plain fixed step.
        self.bc.setPhysicsEngineParameter(numSubSteps=substeps if substeps > 1 else 0,
                                          numSolverIterations=solver_iterations)
        self.substeps = substeps

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps, running every hook before each."""
        for _ in range(n):
            for hook in self._hooks:
                hook()
            self.bc.stepSimulation()
            self.last_step_substeps = self.substeps
            self.steps += 1
            self.time_s = self.steps * self.config.time_step_s

    def settle(self, duration_s: float) -> None:
        """Step for ``duration_s`` seconds (rounded up to whole steps)."""
        self.step(max(1, round(duration_s / self.config.time_step_s)))

    def close(self) -> None:
        """Disconnect the client."""
        self.bc.disconnect()
