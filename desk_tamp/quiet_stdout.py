"""Muting file descriptors while C libraries print (banners on 1, libpng's errors on 2)."""

from __future__ import annotations

import os
import sys


class QuietStdout:
    """Silence fd 1 while pybullet's C code prints (keeps --json clean)."""

    def __enter__(self) -> None:
        sys.stdout.flush()
        self._saved = os.dup(1)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)

    def __exit__(self, *exc: object) -> None:
        sys.stdout.flush()
        import ctypes

        ctypes.CDLL(None).fflush(None)  # C stdio's buffer too, while fd 1 is still muted
        os.dup2(self._saved, 1)
        os.close(self._saved)


class QuietStderr:
    """Silence fd 2 while C code prints what the caller reports itself (libpng's errors
    on a corrupt PNG, which the snapshot loader turns into one line)."""

    def __enter__(self) -> None:
        sys.stderr.flush()
        self._saved = os.dup(2)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)

    def __exit__(self, *exc: object) -> None:
        import ctypes

        ctypes.CDLL(None).fflush(None)
        os.dup2(self._saved, 2)
        os.close(self._saved)
