"""What every ``desk-tamp`` subcommand shares: exit codes, the parser class, argparse
value types, and the scene-name checks.

Each value type raises ``argparse.ArgumentTypeError`` with what was given and what is
valid, so argparse reports one line and the CLI exits 2 before anything runs.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NoReturn

from desk_tamp.errors import InputError

EXIT_OK = 0
EXIT_FAILED = 1
"""No plan (unsolvable or timed out), an action failed, or the desk is not tidy."""
EXIT_BAD_INPUT = 2
"""Bad input (one line on stderr naming the field), or a refused run."""

MAX_SEED = 2**31 - 1
"""Largest seed a user may give: trials add offsets to it (``seed + k``, recoveries
``seed + 1000 k``), and OMPL takes seeds up to 2**32 - 2."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message} (see '{self.prog} --help')\n")


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def seed(text: str) -> int:
    """A seed: an integer in 0 .. :data:`MAX_SEED`."""
    value = _integer(text)
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{text!r}; valid: an integer from 0 to {MAX_SEED}")
    return value


def bounded_float(lo: float, hi: float, *, unit: str = ""):
    """A type accepting a finite number in [lo, hi] (``unit`` names it in the message)."""

    def parse(text: str) -> float:
        value = _number(text)
        if not (math.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError(f"{text!r}; valid: a number from {lo:g} to "
                                             f"{hi:g}{' ' + unit if unit else ''}")
        return value

    return parse


def positive_float(text: str) -> float:
    """A positive finite number."""
    value = _number(text)
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def fraction(text: str) -> float:
    """A number in (0, 1]."""
    value = positive_float(text)
    if value > 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer of at least 1."""
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def object_range(text: str) -> tuple[int, int]:
    """``A-B`` (or ``A``): a range of object counts, 1 <= A <= B <= the scene format's
    ``MAX_OBJECTS`` (200)."""
    from desk_tamp.scene.io import MAX_OBJECTS

    low, sep, high = text.partition("-")
    try:
        bounds = (int(low), int(high if sep else low))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a range A-B of object counts") from None
    if not 1 <= bounds[0] <= bounds[1] <= MAX_OBJECTS:
        raise argparse.ArgumentTypeError(f"must be A-B with 1 <= A <= B <= {MAX_OBJECTS}, "
                                         f"got {text!r}")
    return bounds


def check_builtin_names(names: Iterable[str], *, field: str = "scenes") -> None:
    """Raise :class:`InputError` on ``field`` for the first name that is not built in."""
    from desk_tamp.scene.builtin import BUILTIN_NAMES

    unknown = [n for n in names if n not in BUILTIN_NAMES]
    if unknown:
        raise InputError(field, f"{unknown[0]!r} is not a built-in scene; see "
                                "'desk-tamp scenes'")


def resolve_scene(name: str | None, *, field: str = "scene") -> Any:
    """Load ``name`` as a scene file, else as a built-in scene; None gives the default.

    An unknown name raises InputError on ``field`` (the argument that named it).
    """
    from desk_tamp.scene import load
    from desk_tamp.scene.builtin import BUILTIN_NAMES, DEFAULT_SCENE, builtin_scene

    if name is None:
        return builtin_scene(DEFAULT_SCENE)
    path = Path(name)
    if path.exists() or name.endswith(".json"):
        return load(path)
    if name in BUILTIN_NAMES:
        return builtin_scene(name)
    raise InputError(field, f"{name!r} is neither a scene file nor a built-in scene; "
                            "see 'desk-tamp scenes'")
