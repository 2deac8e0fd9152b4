"""The workspace box: where the TCP and every fingertip may go (robot base frame, m).

One axis-aligned box with two floors: ``floor_z_m`` holds while no contact is planned,
``contact_floor_z_m`` (lower) while one is, i.e. during the straight Cartesian moves
in which the primitives press fingertips on the table (the free motions between them
are collision-checked clear of everything).

Default (:meth:`Workspace.around`): the axis-aligned box around the table outline
grown by ``DEFAULT_MARGIN_M`` on every side, from the table top (table top − 1 cm while
a contact is planned) up to ``DEFAULT_CEILING_M`` above it. A run that observes the
desk through a camera first moves the arm out of its view, behind the base
(:data:`desk_tamp.refine.retreat.OBSERVE_Q_RAD`, the home pose turned half a turn about
the base axis), and the hand swings round the base on the way; with
``behind_base=True`` the box is the table box turned about the base axis through every
angle (the square around the circle of its farthest corner), so that motion fits in it.

File format ``desk-tamp-workspace`` version 1 (JSON; ``--workspace FILE``)::

    {"format": "desk-tamp-workspace", "version": 1,
     "min_xyz_m": [x, y, z], "max_xyz_m": [x, y, z],
     "contact_floor_z_m": z,            # optional, default min z - 0.01
     "max_speed_fraction": 0.25}        # optional, the setup's validated speed limit

``min_xyz_m[2]`` is the floor without contact. ``max_speed_fraction`` is the largest
``--speed`` this setup has been cleared for (default :data:`FIRST_RUN_MAX_SPEED_FRACTION`
on hardware); raise it in the file once the setup has run safely.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.robot.ur5e import TCP_OFFSET_M
from desk_tamp.scene.model import Scene

FORMAT_NAME = "desk-tamp-workspace"
FORMAT_VERSION = 1
DEFAULT_MARGIN_M = 0.05
"""The default box extends this far beyond the table outline on every side (m; issue 18)."""
CONTACT_FLOOR_DEPTH_M = 0.01
"""While a contact is planned the floor is this far below the table top (m; issue 18).
The deepest planned fingertip of the built-in desks is 5.6 mm below the top (a ruler's
push-grasp presses the soft finger on the table)."""
DEFAULT_CEILING_M = 0.6
"""Default box top above the table top (m): the highest primitive waypoint is the ruler
lift, 0.25 m above a pen holder 0.1 m tall, i.e. fingertips 0.35 m up; 0.6 m leaves
room for the free motions between without letting the hand swing over the desk."""
FIRST_RUN_MAX_SPEED_FRACTION = 0.25
"""The largest ``--speed`` on hardware unless the workspace file clears more (issue 18)."""

TOOL_POINTS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("tcp", (0.0, 0.0, TCP_OFFSET_M)),
    *((f"{name} tip", (x, y, TCP_OFFSET_M))
      for name, x, y in SOFT_GRIPPER.finger_roots_xy_tool0_m),
)
"""Points kept in the workspace, in tool0's frame (m): the TCP and each straight fingertip
of the gripper (:data:`desk_tamp.robot.gripper.SOFT_GRIPPER`; its tips are at the TCP's
height along tool0's z)."""


def tool_points_m(frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """:data:`TOOL_POINTS` in the base frame (N, 5, 3), m, from chain frames (N, 8, 4, 4).

    ``frames`` as :meth:`desk_tamp.collision.robot_geometry.ChainKinematics.frames_many`
    returns them (the last is tool0).
    """
    local = np.array([[*p, 1.0] for _, p in TOOL_POINTS])
    return np.tensordot(frames[:, -1, :3], local, axes=([2], [1])).transpose(0, 2, 1)


class WorkspaceError(InputError):
    """A workspace file or value is malformed; the message names the field."""


@dataclass(frozen=True)
class Workspace:
    """An axis-aligned box (m, base frame) with a lower floor while a contact is planned.

    ``min_xyz_m``/``max_xyz_m`` are the box corners (``min_xyz_m[2]`` the floor without
    contact), ``contact_floor_z_m`` the floor during planned contacts (<= the floor),
    ``max_speed_fraction`` the largest speed scaling this setup is cleared for.
    """

    min_xyz_m: tuple[float, float, float]
    max_xyz_m: tuple[float, float, float]
    contact_floor_z_m: float
    max_speed_fraction: float = 1.0

    def __post_init__(self) -> None:
        lo = _triple(self.min_xyz_m, "min_xyz_m")
        hi = _triple(self.max_xyz_m, "max_xyz_m")
        if any(a >= b for a, b in zip(lo, hi, strict=True)):
            raise WorkspaceError("max_xyz_m", f"{list(hi)} must exceed min_xyz_m {list(lo)} on "
                                              "every axis")
        floor = _number(self.contact_floor_z_m, "contact_floor_z_m")
        if floor > lo[2]:
            raise WorkspaceError("contact_floor_z_m", f"{floor} m; valid: at most the floor "
                                                      f"min_xyz_m[2] = {lo[2]} m")
        speed = _number(self.max_speed_fraction, "max_speed_fraction")
        if not 0.0 < speed <= 1.0:
            raise WorkspaceError("max_speed_fraction", f"{speed}; valid: 0 < f <= 1")
        object.__setattr__(self, "min_xyz_m", lo)
        object.__setattr__(self, "max_xyz_m", hi)
        object.__setattr__(self, "contact_floor_z_m", floor)
        object.__setattr__(self, "max_speed_fraction", speed)

    @classmethod
    def around(cls, scene: Scene, *, behind_base: bool = False,
               max_speed_fraction: float = 1.0) -> Workspace:
        """The default box of ``scene`` (module docstring); ``behind_base`` for camera runs."""
        outline = np.asarray(scene.table.outline_m)
        lo = outline.min(axis=0) - DEFAULT_MARGIN_M
        hi = outline.max(axis=0) + DEFAULT_MARGIN_M
        if behind_base:  # the table box swept about the base axis (z through the origin)
            reach = float(np.max(np.hypot(*np.meshgrid([lo[0], hi[0]], [lo[1], hi[1]]))))
            lo, hi = np.array([-reach, -reach]), np.array([reach, reach])
        top = scene.table.top_z_m
        return cls((float(lo[0]), float(lo[1]), top), (float(hi[0]), float(hi[1]),
                                                       top + DEFAULT_CEILING_M),
                   contact_floor_z_m=top - CONTACT_FLOOR_DEPTH_M,
                   max_speed_fraction=max_speed_fraction)

    def shrunk(self, margin_m: float) -> Workspace:
        """This box with its sides and top moved ``margin_m`` inwards (floors unchanged)."""
        lo, hi = self.min_xyz_m, self.max_xyz_m
        return Workspace((lo[0] + margin_m, lo[1] + margin_m, lo[2]),
                         (hi[0] - margin_m, hi[1] - margin_m, hi[2] - margin_m),
                         contact_floor_z_m=self.contact_floor_z_m,
                         max_speed_fraction=self.max_speed_fraction)

    def clearance_m(self, points_m: ArrayLike, *, contact: ArrayLike | bool = False
                    ) -> NDArray[np.float64]:
        """Signed distance (m) of each point (..., 3) to the box surface, inside positive.

        ``contact`` (broadcast to the points' leading shape) selects the contact floor.
        """
        p = np.asarray(points_m, dtype=np.float64)
        floor = np.where(np.asarray(contact, dtype=bool), self.contact_floor_z_m,
                         self.min_xyz_m[2])
        lo = np.broadcast_to(np.array(self.min_xyz_m), p.shape).copy()
        lo[..., 2] = floor
        hi = np.array(self.max_xyz_m)
        return np.minimum((p - lo).min(axis=-1), (hi - p).min(axis=-1))

    def to_dict(self) -> dict[str, Any]:
        """The workspace in the documented file format."""
        return {"format": FORMAT_NAME, "version": FORMAT_VERSION,
                "min_xyz_m": list(self.min_xyz_m), "max_xyz_m": list(self.max_xyz_m),
                "contact_floor_z_m": self.contact_floor_z_m,
                "max_speed_fraction": self.max_speed_fraction}

    @classmethod
    def from_dict(cls, data: Any, *, default_max_speed_fraction: float = 1.0) -> Workspace:
        """Parse and validate the documented file format."""
        if not isinstance(data, dict):
            raise WorkspaceError("(root)", "expected a JSON object")
        if data.get("format") != FORMAT_NAME:
            raise WorkspaceError("format", f"expected {FORMAT_NAME!r}, got {data.get('format')!r}")
        if data.get("version") != FORMAT_VERSION:
            raise WorkspaceError("version", f"unsupported version {data.get('version')!r}; "
                                            f"this reads {FORMAT_VERSION}")
        known = {"format", "version", "min_xyz_m", "max_xyz_m", "contact_floor_z_m",
                 "max_speed_fraction"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise WorkspaceError(unknown[0], f"unknown field; valid: {', '.join(sorted(known))}")
        for key in ("min_xyz_m", "max_xyz_m"):
            if key not in data:
                raise WorkspaceError(key, "missing; give [x, y, z] in metres (base frame)")
        lo = _triple(data["min_xyz_m"], "min_xyz_m")
        floor = data.get("contact_floor_z_m", lo[2] - CONTACT_FLOOR_DEPTH_M)
        return cls(lo, data["max_xyz_m"], contact_floor_z_m=floor,
                   max_speed_fraction=data.get("max_speed_fraction",
                                               default_max_speed_fraction))

    @classmethod
    def load(cls, path: str | Path, *, default_max_speed_fraction: float = 1.0) -> Workspace:
        """Read a workspace file; errors name the file and the field."""
        source = str(path)
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError) as exc:
            raise WorkspaceError("(file)", f"cannot read: {exc}", source=source) from exc
        except json.JSONDecodeError as exc:
            raise WorkspaceError("(file)", f"not valid JSON: {exc}", source=source) from exc
        try:
            return cls.from_dict(data, default_max_speed_fraction=default_max_speed_fraction)
        except WorkspaceError as exc:
            raise exc.with_source(source) from exc


def _number(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise WorkspaceError(field, f"expected a finite number, got {value!r}")
    return float(value)


def _triple(values: Any, field: str) -> tuple[float, float, float]:
    if not isinstance(values, list | tuple) or len(values) != 3:
        raise WorkspaceError(field, f"expected [x, y, z] in metres, got {values!r}")
    x, y, z = (_number(v, f"{field}[{i}]") for i, v in enumerate(values))
    return (x, y, z)
