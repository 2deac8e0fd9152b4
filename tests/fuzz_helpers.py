"""Shared checks of the fuzzed front door: one call, one line, exit 2, nothing written.

Used by ``tests/desk_tamp/test_fuzz_front_door.py`` and
``tests/perception/test_fuzz_snapshot.py``.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

MAX_CASE_S = 5.0
"""The issue's bound on one rejected input (s of wall time)."""
MAX_PEAK_RSS_MB = 1024.0
"""A rejected input may not take the process past this (MB; gigabytes are the bug)."""


@dataclass(frozen=True)
class Rejection:
    """What one CLI call did: exit code, stdout, stderr, wall time (s)."""

    code: int | None
    out: str
    err: str
    wall_s: float


def listing(folder: Path) -> list[str]:
    """Every path under ``folder`` (relative, sorted): what a call may not add to."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@contextlib.contextmanager
def _fd_captured(fd: int, sink: io.BytesIO) -> Iterator[None]:
    """What C code writes to file descriptor ``fd`` during the block goes into ``sink``."""
    import ctypes

    with tempfile.TemporaryFile() as spool:
        saved = os.dup(fd)
        os.dup2(spool.fileno(), fd)
        try:
            yield
        finally:
            ctypes.CDLL(None).fflush(None)
            os.dup2(saved, fd)
            os.close(saved)
            spool.seek(0)
            sink.write(spool.read())


def call_cli(argv: list[str]) -> Rejection:
    """Run ``desk_tamp.cli.main(argv)`` in this process, capturing stdout and stderr, both
    Python's and what C libraries (pybullet, libpng) write to file descriptors 1 and 2."""
    from desk_tamp.cli import main

    out, err = io.StringIO(), io.StringIO()
    c_out, c_err = io.BytesIO(), io.BytesIO()
    start = time.perf_counter()
    code: int | None
    with (_fd_captured(1, c_out), _fd_captured(2, c_err), contextlib.redirect_stdout(out),
          contextlib.redirect_stderr(err)):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse exits
            code = exc.code if isinstance(exc.code, int) else None
    return Rejection(code, c_out.getvalue().decode("utf-8", "replace") + out.getvalue(),
                     c_err.getvalue().decode("utf-8", "replace") + err.getvalue(),
                     time.perf_counter() - start)


COLD_START_S = 3 * MAX_CASE_S
"""A fresh process also starts Python and imports numpy, OpenCV, Open3D (s, loaded CI)."""


def assert_rejected(result: Rejection, *, what: str = "", max_s: float = MAX_CASE_S) -> None:
    """Exit 2, one line on stderr, no traceback, nothing on stdout, within ``max_s``."""
    context = f"{what}: {result!r}"
    assert result.code == 2, context
    lines = result.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("desk-tamp"), context
    assert "Traceback" not in result.err, context
    assert result.out == "", context
    assert len(lines[0]) < 600, context
    assert result.wall_s <= max_s, context


CLI_CODE = "import sys; from desk_tamp.cli import main; sys.exit(main(sys.argv[1:]))"
"""Python code that runs ``desk-tamp`` with the arguments after it."""
_PEAK_REPORT = (
    "import atexit, os\n"
    "def _peak():\n"
    "    with open('/proc/self/status') as f, open(os.environ['PEAK_FILE'], 'w') as out:\n"
    "        out.write(next(line for line in f if line.startswith('VmHWM')).split()[1])\n"
    "atexit.register(_peak)\n")
"""Prepended to the child's code: at exit it writes its peak RSS (kB, ``VmHWM``, which
starts afresh at ``exec``, unlike ``ru_maxrss``, which counts the forking parent)."""


def run_child(argv: list[str], *, cwd: Path, code: str = CLI_CODE) -> tuple[Rejection, float]:
    """Run ``python -c code argv`` (by default ``desk-tamp argv``) in a fresh process: its
    result and its peak RSS (MB)."""
    with (tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err,
          tempfile.TemporaryDirectory() as spool):
        peak_file = Path(spool) / "peak"
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", _PEAK_REPORT + code, *argv], cwd=cwd,
                              stdout=out, stderr=err, timeout=300,
                              env={**os.environ, "PEAK_FILE": str(peak_file)}, check=False)
        wall = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        result = Rejection(proc.returncode, out.read().decode("utf-8", "replace"),
                           err.read().decode("utf-8", "replace"), wall)
        peak_mb = int(peak_file.read_text()) / 1024.0
    return result, peak_mb
