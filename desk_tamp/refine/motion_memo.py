"""Free motions already planned during one refinement, so an identical query is not
planned twice.

The alternatives of one action (edge choices, grasp yaws, holder directions) often begin
with the same free motion from the same configuration in the same world, and every IK
branch they try repeats the same replans inside the workspace box; on C333 half of the
refinement's 150 s went to queries planned before. A free motion's result is a function
of its query — the world's scene and robot margin, the allowed contacts, start and goal
(rad), the joint limits, the speed fraction, the seed and the workspace box — because
OMPL is seeded and its budgets count validity checks, not seconds. The one exception is a
motion the wall-clock safety net cut; such a result is never stored.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.collision.world import CollisionWorld
from desk_tamp.robot import JointLimits
from desk_tamp.safety.workspace import Workspace


def _array_key(values: NDArray[np.float64]) -> bytes:
    return np.ascontiguousarray(values, dtype=np.float64).tobytes()


@dataclass
class FreeMotionMemo:
    """Results of free-motion queries (value: what
    :func:`desk_tamp.refine.sketch.plan_free_motion_in` returned), local to one refinement.

    ``hits`` counts the queries answered from the memo.
    """

    _results: dict[tuple[Any, ...], Any] = field(default_factory=dict)
    hits: int = 0

    @staticmethod
    def key(world: CollisionWorld, allowed: AllowedContacts, q_start: NDArray[np.float64],
            q_goal: NDArray[np.float64], *, limits: JointLimits, speed_fraction: float,
            seed: int | None, workspace: Workspace | None) -> tuple[Any, ...]:
        """Everything a free motion's result depends on."""
        return (world.scene, world.robot_margin_m, allowed, _array_key(q_start),
                _array_key(q_goal), _array_key(limits.position_min),
                _array_key(limits.position_max), _array_key(limits.velocity_max),
                _array_key(limits.acceleration_max), float(speed_fraction), seed, workspace)

    def get(self, key: tuple[Any, ...]) -> Any | None:
        """The stored result of ``key``, or None."""
        found = self._results.get(key)
        if found is not None:
            self.hits += 1
        return found

    def put(self, key: tuple[Any, ...], result: Any) -> None:
        """Store ``result`` (a motion the clock cut must not be stored: callers check)."""
        self._results[key] = result
