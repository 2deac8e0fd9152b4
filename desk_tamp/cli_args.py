"""argparse value types shared by the ``desk-tamp`` subcommands.

Each raises ``argparse.ArgumentTypeError`` with what was given and what is valid, so
argparse reports one line and the CLI exits 2 before anything runs.
"""

from __future__ import annotations

import argparse
import math

MAX_SEED = 2**31 - 1
"""Largest seed a user may give: trials add offsets to it (``seed + k``, recoveries
``seed + 1000 k``), and OMPL takes seeds up to 2**32 - 2."""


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
