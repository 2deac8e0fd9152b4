"""The dry run's URScript program: the whole plan as servoj targets at 500 Hz, and its parser.

:func:`write_urscript` writes a self-contained program for URSim or the teach pendant:
a ``movej`` to the first target (at the run's speed scaling of the joint limits), then
one ``servoj(q, 0, 0, t, lookahead_time, gain)`` per controller period — exactly the
targets the servo loop would stream (:func:`desk_tamp.motion.sampling.servo_stream`),
each trajectory followed by the loop's hold — and ``stopj`` at the end. The Rochu
gripper is commanded over Modbus-RTU from the PC, not by the controller, so each gripper
event is a comment plus a ``textmsg`` at its period (watch the log), and the program
runs with no gripper attached. Floats are written with Python's shortest round-trip
repr, so :func:`parse_urscript` reads back the very targets written.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import InputError
from desk_tamp.motion.sampling import servo_stream
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.robot.ur5e import CONTROLLER_PERIOD_S, JointLimits
from desk_tamp.robot.ur5e import N_JOINTS as _N

PROGRAM_NAME = "desk_tamp_dry_run"
_SERVOJ = re.compile(r"^\s*servoj\(\[([^\]]*)\],\s*0,\s*0,\s*([^,]+),\s*([^,]+),\s*([^)]+)\)\s*$")
_MOVEJ = re.compile(r"^\s*movej\(\[([^\]]*)\],\s*a=([^,]+),\s*v=([^)]+)\)\s*$")
_GRIPPER = re.compile(r"^\s*textmsg\(\"desk-tamp: gripper (open|close|relax)\"\)\s*$")


@dataclass(frozen=True)
class ScriptMotion:
    """One labelled trajectory of the program (an action, or a retreat)."""

    label: str
    trajectory: Trajectory


@dataclass(frozen=True, eq=False)
class UrScriptProgram:
    """A parsed dry-run program: the ``movej`` start (rad), the servoj targets (N, 6) in
    order, their period and servoj settings, and the gripper commands as
    ``(index of the next servoj target, command)``."""

    start_q_rad: NDArray[np.float64]
    targets_rad: NDArray[np.float64]
    period_s: float
    lookahead_s: float
    gain: float
    gripper: tuple[tuple[int, str], ...]


def _vector(q: Sequence[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in q) + "]"


def write_urscript(motions: Sequence[ScriptMotion], *, q_start_rad: Sequence[float],
                   speed_fraction: float, lookahead_s: float, gain: float, settle_s: float,
                   header: Sequence[str] = (), limits: JointLimits | None = None,
                   period_s: float = CONTROLLER_PERIOD_S) -> str:
    """The program text for ``motions`` in order, starting from ``q_start_rad`` (rad)."""
    limits = limits or JointLimits.ur5e_default()
    velocity = speed_fraction * float(np.min(limits.velocity_max))
    acceleration = speed_fraction**2 * float(np.min(limits.acceleration_max))
    hold_ticks = math.ceil(settle_s / period_s - 1e-9)
    lines = [f"# {line}" for line in header]
    lines += [f"def {PROGRAM_NAME}():",
              '  textmsg("desk-tamp: moving to the start")',
              f"  movej({_vector(q_start_rad)}, a={acceleration!r}, v={velocity!r})"]
    q_end = np.asarray(q_start_rad, dtype=np.float64)
    for motion in motions:
        stream = servo_stream(motion.trajectory, q_hold_rad=q_end, period_s=period_s)
        lines.append(f"  # {motion.label}: {stream.ticks} periods of {period_s} s")
        events = list(stream.gripper_ticks)
        ticks = stream.ticks + hold_ticks
        for k in range(ticks):
            while events and events[0][0] <= k:
                _, command = events.pop(0)
                lines += [f"  # gripper {command} at t = {k * period_s:.3f} s: Modbus-RTU "
                          "from the PC, not sent by this program",
                          f'  textmsg("desk-tamp: gripper {command}")']
            q = stream.q_rad[min(k + 1, stream.ticks)]
            lines.append(f"  servoj({_vector(q)}, 0, 0, {period_s!r}, {lookahead_s!r}, "
                         f"{gain!r})")
        q_end = stream.q_rad[-1]
    lines += ["  stopj(2.0)", '  textmsg("desk-tamp: done")', "end", f"{PROGRAM_NAME}()", ""]
    return "\n".join(lines)


def parse_urscript(text: str) -> UrScriptProgram:
    """Read a program written by :func:`write_urscript` back (InputError if it is not one)."""
    start = None
    targets: list[list[float]] = []
    settings: set[tuple[float, float, float]] = set()
    gripper: list[tuple[int, str]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if (m := _SERVOJ.match(line)) is not None:
            targets.append(_floats(m.group(1), number))
            settings.add((float(m.group(2)), float(m.group(3)), float(m.group(4))))
        elif (m := _MOVEJ.match(line)) is not None and start is None:
            start = _floats(m.group(1), number)
        elif (m := _GRIPPER.match(line)) is not None:
            gripper.append((len(targets), m.group(1)))
    if start is None or not targets:
        raise InputError("urscript", "no movej start or no servoj targets: not a desk-tamp "
                                     "dry-run program")
    if len(settings) != 1:
        raise InputError("urscript", f"servoj settings vary: {sorted(settings)}")
    period, lookahead, gain = settings.pop()
    return UrScriptProgram(np.array(start), np.array(targets), period, lookahead, gain,
                           tuple(gripper))


def _floats(text: str, line: int) -> list[float]:
    values = [float(v) for v in text.split(",")]
    if len(values) != _N:
        raise InputError(f"urscript line {line}", f"expected {_N} joint values, got {len(values)}")
    return values
