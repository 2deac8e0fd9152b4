"""``desk-tamp dataset``: seeded synthetic RGB-D desks (:mod:`desk_tamp.dataset`):
snapshots, ground truth and YOLO labels in a new or empty folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from desk_tamp.dataset import MAX_DESKS
from desk_tamp.errors import InputError


def add_dataset_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``dataset`` subcommand's arguments (call with its sub-parser)."""
    parser.add_argument("--desks", type=int, required=True, metavar="N",
                        help=f"how many desks to generate (1 to {MAX_DESKS})")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of the whole dataset (default: 0)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output folder (new or empty)")


def cmd_dataset(args: argparse.Namespace) -> int:
    """``desk-tamp dataset``: check the arguments, then write the dataset."""
    if not 1 <= args.desks <= MAX_DESKS:
        raise InputError("--desks", f"{args.desks}; valid: 1 to {MAX_DESKS}")
    if args.seed < 0:
        raise InputError("--seed", f"{args.seed}; valid: a non-negative integer")
    out: Path = args.out
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError("--out", f"{str(out)!r} exists and is not an empty directory; "
                                  "valid: a new or empty directory")
    from desk_tamp.dataset import write_dataset

    return write_dataset(args.desks, seed=args.seed, out=out)
