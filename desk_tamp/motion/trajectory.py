"""Timed arm trajectories with gripper events, and their JSON file format.

A :class:`Trajectory` is an ordered sequence of timed joint segments on one continuous
clock (seconds from the trajectory's start) plus gripper events. Segments never overlap
in time; a gap between two segments (left by a gripper dwell) means the arm holds its
last position. Consecutive segments must join: each starts at the joint vector the
previous one ended at. Build one with :meth:`Trajectory.empty` and the chaining methods
:meth:`~Trajectory.then_segment`, :meth:`~Trajectory.then_gripper` and
:meth:`~Trajectory.then`, each of which returns a new value.

File format ``desk-tamp-trajectory``, version 1 (UTF-8 JSON, one object)::

    {
      "format": "desk-tamp-trajectory",
      "version": 1,
      "joint_names": ["shoulder_pan_joint", ..., "wrist_3_joint"],
      "duration_s": 4.21,
      "segments": [
        {
          "kind": "free" | "cartesian",
          "label": "approach book1",              # free text, may be ""
          "t_s": [t0, t1, ...],                   # (N,) seconds, trajectory clock,
                                                  #   strictly increasing
          "q_rad": [[6 floats], ...],             # (N, 6) joint positions, rad
          "qd_rad_s": [[6 floats], ...],          # (N, 6) joint velocities, rad/s
          "qdd_rad_s2": [[6 floats], ...]         # (N, 6) joint accelerations, rad/s^2
        }, ...
      ],
      "gripper_events": [
        {"time_s": 1.52, "command": "open" | "close" | "relax"}, ...
      ]
    }

Joint columns follow ``joint_names`` (the UR5e's ``ARM_JOINT_NAMES``). Segments are in
time order and do not overlap; gripper events are sorted by time and lie within
``[0, duration_s]``. ``duration_s`` is the end of the last segment or event dwell.
Floats are written with Python's shortest round-trip repr, so a load of a saved file
reproduces the arrays exactly. :func:`load` validates all of the above and raises
:class:`TrajectoryFileError` (an :class:`~desk_tamp.errors.InputError`) naming the
offending field.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import InputError
from desk_tamp.motion.timing import TimedSegment
from desk_tamp.motion.validity import frozen
from desk_tamp.robot.ur5e import ARM_JOINT_NAMES, N_JOINTS
from desk_tamp.userfile import decode_text, parse_json, path_text, read_bytes, short

FORMAT_NAME = "desk-tamp-trajectory"
FORMAT_VERSION = 1
SEGMENT_KINDS = ("free", "cartesian")
GRIPPER_COMMANDS = ("open", "close", "relax")
# Consecutive segments must join to this (rad, per joint).
JOIN_TOL_RAD = 1e-6
MAX_FILE_BYTES = 64 * 1024 * 1024
"""Largest trajectory file read (bytes): a minute of motion sampled every 2 ms is ~11 MB."""


class TrajectoryFileError(InputError):
    """A trajectory file or value is malformed; the message names the field."""


@dataclass(frozen=True)
class GripperEvent:
    """A gripper command issued at ``time_s`` (s, trajectory clock)."""

    time_s: float
    command: str

    def __post_init__(self) -> None:
        if self.command not in GRIPPER_COMMANDS:
            raise TrajectoryFileError(
                "command", f"unknown gripper command {short(self.command)}; use one of "
                f"{', '.join(GRIPPER_COMMANDS)}")
        t = _finite(self.time_s)
        if t is None or t < 0.0:
            raise TrajectoryFileError("time_s", f"must be a finite time >= 0, got "
                                                f"{short(self.time_s)}")
        object.__setattr__(self, "time_s", t)


@dataclass(frozen=True, eq=False)
class TrajectorySegment:
    """One timed segment on the trajectory clock: arrays read-only, shapes (N,), (N, 6)."""

    kind: str
    label: str
    t_s: NDArray[np.float64]
    q_rad: NDArray[np.float64]
    qd_rad_s: NDArray[np.float64]
    qdd_rad_s2: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.kind not in SEGMENT_KINDS:
            kinds = ", ".join(SEGMENT_KINDS)
            raise TrajectoryFileError("kind", f"unknown kind {short(self.kind)}; use one of "
                                              f"{kinds}")
        if not isinstance(self.label, str):
            raise TrajectoryFileError("label", f"must be a string, got {short(self.label)}")
        t = _array(self.t_s, "t_s", (None,))
        n = len(t)
        if n < 1 or np.any(np.diff(t) <= 0.0) or t[0] < 0.0:
            raise TrajectoryFileError("t_s", "must be >= 1 strictly increasing times >= 0")
        object.__setattr__(self, "t_s", t)
        for name in ("q_rad", "qd_rad_s", "qdd_rad_s2"):
            object.__setattr__(self, name, _array(getattr(self, name), name, (n, N_JOINTS)))

    @property
    def start_s(self) -> float:
        """Time of the first sample (s)."""
        return float(self.t_s[0])

    @property
    def end_s(self) -> float:
        """Time of the last sample (s)."""
        return float(self.t_s[-1])

    def shifted(self, offset_s: float) -> TrajectorySegment:
        """This segment with every time moved by ``offset_s`` (s)."""
        return replace(self, t_s=self.t_s + float(offset_s))


def _finite(value: Any) -> float | None:
    """``value`` as a float when it is a finite JSON number (not a boolean), else None."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if np.isfinite(number) else None


def _has_bool(values: Any) -> bool:
    """Whether nested lists hold a JSON ``true``/``false`` (numpy would read it as 1/0)."""
    stack = [values]
    while stack:
        value = stack.pop()
        if isinstance(value, bool):
            return True
        if isinstance(value, list | tuple):
            stack.extend(value)
    return False


def _array(values: Any, field: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    try:
        if _has_bool(values):
            raise TypeError("booleans")
        raw = np.array(values)
        if raw.dtype.kind not in "iuf":
            raise TypeError(f"{raw.dtype} values")
        array = raw.astype(np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise TrajectoryFileError(field, "expected numbers") from exc
    if array.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, array.shape, strict=True)
    ):
        raise TrajectoryFileError(field, f"expected shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise TrajectoryFileError(field, "values must be finite")
    return frozen(array)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Timed segments and gripper events on one clock (s); see the module docstring.

    ``end_s`` is where the next segment or event would go: the end of the last segment
    or the end of the last gripper dwell, whichever is later.
    """

    segments: tuple[TrajectorySegment, ...] = ()
    gripper_events: tuple[GripperEvent, ...] = ()
    end_s: float = 0.0
    joint_names: tuple[str, ...] = ARM_JOINT_NAMES

    def __post_init__(self) -> None:
        if tuple(self.joint_names) != ARM_JOINT_NAMES:
            raise TrajectoryFileError("joint_names", f"expected {list(ARM_JOINT_NAMES)}")
        for i, (a, b) in enumerate(zip(self.segments[:-1], self.segments[1:], strict=True)):
            if b.start_s < a.end_s:
                raise TrajectoryFileError(f"segments[{i + 1}].t_s", "overlaps the previous segment")
            if float(np.max(np.abs(b.q_rad[0] - a.q_rad[-1]))) > JOIN_TOL_RAD:
                raise TrajectoryFileError(
                    f"segments[{i + 1}].q_rad", "does not start where the previous segment ends")
        times = [e.time_s for e in self.gripper_events]
        if times != sorted(times):
            raise TrajectoryFileError("gripper_events", "must be sorted by time_s")
        last = max([s.end_s for s in self.segments] + times + [0.0])
        if float(self.end_s) < last:
            raise TrajectoryFileError("duration_s", f"must be >= {last} (last segment or event)")
        object.__setattr__(self, "end_s", float(self.end_s))

    @classmethod
    def empty(cls) -> Trajectory:
        """A trajectory with nothing in it (duration 0)."""
        return cls()

    @property
    def duration_s(self) -> float:
        """Total duration (s): the end of the last segment or gripper dwell."""
        return self.end_s

    def then_segment(self, segment: TimedSegment, *, kind: str, label: str = "") -> Trajectory:
        """Append a timed segment (its own clock from 0) at the current end time.

        ``kind`` is ``"free"`` or ``"cartesian"``. It must start where the previous
        segment ended (to 1e-6 rad), else :class:`TrajectoryFileError`.
        """
        seg = TrajectorySegment(kind, label, np.asarray(segment.t_s) + self.end_s,
                                segment.q_rad, segment.qd_rad_s, segment.qdd_rad_s2)
        return Trajectory((*self.segments, seg), self.gripper_events, seg.end_s)

    def then_gripper(self, command: str, *, dwell_s: float = 0.0) -> Trajectory:
        """Issue a gripper ``command`` at the current end time; hold still for ``dwell_s``."""
        dwell = float(dwell_s)
        if not np.isfinite(dwell) or dwell < 0.0:
            raise TrajectoryFileError("dwell_s", f"must be a finite time >= 0, got {dwell_s!r}")
        event = GripperEvent(self.end_s, command)
        return Trajectory(self.segments, (*self.gripper_events, event), self.end_s + dwell)

    def then(self, other: Trajectory) -> Trajectory:
        """``other`` appended after this one, its clock shifted by this one's duration."""
        offset = self.end_s
        return Trajectory(
            self.segments + tuple(s.shifted(offset) for s in other.segments),
            self.gripper_events + tuple(GripperEvent(e.time_s + offset, e.command)
                                        for e in other.gripper_events),
            offset + other.end_s,
        )

    def to_dict(self) -> dict[str, Any]:
        """The trajectory as a JSON-ready dict in the documented format."""
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "joint_names": list(self.joint_names),
            "duration_s": self.end_s,
            "segments": [
                {"kind": s.kind, "label": s.label, "t_s": s.t_s.tolist(),
                 "q_rad": s.q_rad.tolist(), "qd_rad_s": s.qd_rad_s.tolist(),
                 "qdd_rad_s2": s.qdd_rad_s2.tolist()}
                for s in self.segments
            ],
            "gripper_events": [{"time_s": e.time_s, "command": e.command}
                               for e in self.gripper_events],
        }

    def to_json(self) -> str:
        """The trajectory as JSON text in the documented format."""
        return json.dumps(self.to_dict(), separators=(",", ":"))

    @classmethod
    def from_dict(cls, data: Any) -> Trajectory:
        """Parse and validate a dict in the documented format."""
        if not isinstance(data, dict):
            raise TrajectoryFileError("(root)", "expected a JSON object")
        if data.get("format") != FORMAT_NAME:
            got = data.get("format")
            raise TrajectoryFileError("format", f"expected {FORMAT_NAME!r}, got {short(got)}")
        if data.get("version") != FORMAT_VERSION:
            got = data.get("version")
            raise TrajectoryFileError(
                "version", f"unsupported version {short(got)}; this reads {FORMAT_VERSION}")
        names = data.get("joint_names")
        if not isinstance(names, list) or tuple(names) != ARM_JOINT_NAMES:
            raise TrajectoryFileError("joint_names", f"expected {list(ARM_JOINT_NAMES)}")
        segments = []
        for i, raw in enumerate(_list(data, "segments")):
            try:
                if not isinstance(raw, dict):
                    raise TrajectoryFileError("(segment)", "expected an object")
                keys = ("kind", "label", "t_s", "q_rad", "qd_rad_s", "qdd_rad_s2")
                missing = [k for k in keys if k not in raw]
                if missing:
                    raise TrajectoryFileError(missing[0], "missing")
                segments.append(TrajectorySegment(*(raw[k] for k in keys)))
            except TrajectoryFileError as exc:
                raise TrajectoryFileError(f"segments[{i}].{exc.field}", exc.problem) from exc
        events = []
        for i, raw in enumerate(_list(data, "gripper_events")):
            if not isinstance(raw, dict) or "time_s" not in raw or "command" not in raw:
                raise TrajectoryFileError(f"gripper_events[{i}]", "expected {time_s, command}")
            try:
                events.append(GripperEvent(raw["time_s"], raw["command"]))
            except (TrajectoryFileError, TypeError, ValueError) as exc:
                raise TrajectoryFileError(f"gripper_events[{i}]", str(exc)) from exc
        duration = _finite(data.get("duration_s"))
        if duration is None:
            raise TrajectoryFileError("duration_s", f"expected a finite number, got "
                                                    f"{short(data.get('duration_s'))}")
        return cls(tuple(segments), tuple(events), duration)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the trajectory to ``path`` as JSON, atomically (temp file + rename)."""
        target = Path(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as handle:
                handle.write(self.to_json())
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return target


def _list(data: dict[str, Any], key: str) -> list[Any]:
    value = data.get(key)
    if not isinstance(value, list):
        raise TrajectoryFileError(key, "expected a list")
    return value


def load(path: str | os.PathLike[str]) -> Trajectory:
    """Read and validate a trajectory file written by :meth:`Trajectory.save` (a regular
    file of at most :data:`MAX_FILE_BYTES`; duplicate keys and deep nesting rejected)."""
    source = path_text(path)
    try:
        raw = read_bytes(path, field="(file)", max_bytes=MAX_FILE_BYTES,
                         error=TrajectoryFileError)
        data = parse_json(decode_text(raw, field="(file)", error=TrajectoryFileError),
                          field="(file)", error=TrajectoryFileError)
        return Trajectory.from_dict(data)
    except TrajectoryFileError as exc:
        raise exc.with_source(source) from None
