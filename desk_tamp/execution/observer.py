"""What the loop sees of the desk: the ``Observer`` (for planning) and the ``StateReader``
(for the checks and the verdict).

In simulation the planner may see the simulated state read back (ground truth) or what
perception makes of a rendered camera frame, while the checks always read the
simulated state. On the real robot both are perception of a camera frame. Either may
need the arm out of the camera's view first (``needs_clear_view``); the loop then moves
it there before asking.

Both take a ``reference`` scene: what the desk is expected to look like now (the scene
the last refined action intends to leave, at first the scene file). A camera-based
reader uses it only to *label* what it sees with the scene's ids; poses, classes and
supports stay its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from desk_tamp.scene.model import Scene


@dataclass(frozen=True)
class DeskState:
    """An observed desk: the scene, and the ids of objects seen to have fallen off it."""

    scene: Scene
    off_table: tuple[str, ...] = ()


class Observer(Protocol):
    """The desk as the planner sees it (one object: its name, its view needs, the look)."""

    @property
    def name(self) -> str:
        """What this observation is, for the reports."""
        ...

    @property
    def needs_clear_view(self) -> bool:
        """Whether the arm must leave the camera's view before :meth:`observe`."""
        ...

    def observe(self, *, reference: Scene) -> Scene:
        """The desk now (must not change it); raises a DeskTampError when it cannot."""
        ...


class StateReader(Protocol):
    """The desk as the per-action checks and the final verdict read it."""

    @property
    def needs_clear_view(self) -> bool:
        """Whether the arm must leave the camera's view before :meth:`read`."""
        ...

    def read(self, *, reference: Scene) -> DeskState:
        """The desk now (must not change it)."""
        ...
