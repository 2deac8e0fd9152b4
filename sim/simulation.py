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

    def add_hook(self, hook: StepHook) -> None:
        """Run ``hook`` before every physics step (it applies joint torques)."""
        self._hooks.append(hook)

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps, running every hook before each."""
        for _ in range(n):
            for hook in self._hooks:
                hook()
            self.bc.stepSimulation()
            self.steps += 1
            self.time_s = self.steps * self.config.time_step_s

    def settle(self, duration_s: float) -> None:
        """Step for ``duration_s`` seconds (rounded up to whole steps)."""
        self.step(max(1, round(duration_s / self.config.time_step_s)))

    def close(self) -> None:
        """Disconnect the client."""
        self.bc.disconnect()
