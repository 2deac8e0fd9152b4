"""Reading files a user hands in: bounded, regular files only, strict JSON.

Every front door (scene files, trajectory files, a snapshot's camera JSON) reads through
here, so each gets the same guarantees: a directory, FIFO or device given as a file is
rejected before it is opened (a FIFO would block, ``/dev/zero`` never ends); at most
``max_bytes`` are read, so a huge file is rejected without being loaded; JSON is
parsed with duplicate keys rejected (Python would silently keep the last) and nesting
bounded (deeper than any valid file, well before Python's recursion limit). Every
failure is an :class:`~desk_tamp.errors.InputError` (or the subclass given) whose
message is one short line; :func:`short` clips a value quoted in a message.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from desk_tamp.errors import InputError

MAX_JSON_DEPTH = 32
"""Deepest nesting of arrays and objects accepted (a scene file nests 5 levels)."""
SHORT_CHARS = 60
"""A value quoted in an error message is clipped to this many characters."""
PATH_CHARS = 300
"""A file path quoted in an error message is clipped to this many characters."""


def short(value: Any, *, limit: int = SHORT_CHARS) -> str:
    """``repr(value)`` clipped to ``limit`` characters, for one-line messages."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return text[: limit - 5] + f"... ({len(text)} chars)"


def path_text(path: str | os.PathLike[str]) -> str:
    """A path for a message: as given, clipped to :data:`PATH_CHARS` characters."""
    text = str(path)
    return text if len(text) <= PATH_CHARS else text[: PATH_CHARS - 5] + "..."


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_bytes(
    path: str | os.PathLike[str], *, field: str, max_bytes: int,
    error: type[InputError] = InputError,
) -> bytes:
    """The content of the regular file ``path``, at most ``max_bytes`` long.

    Raises ``error(field, ...)`` when the path is missing, not a regular file (checked
    before opening, without following into a FIFO), unreadable or longer than
    ``max_bytes``. Only ``max_bytes + 1`` bytes are ever read.
    """
    p = Path(path)
    where = repr(path_text(p))
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        raise error(field, f"no such file {where}") from None
    except OSError as exc:
        raise error(field, f"cannot read {where}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(field, f"{where} is {_kind(mode)}; valid: a regular file") from None
    try:
        with open(p, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise error(field, f"cannot read {where}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(field, f"{where} is larger than {max_bytes} bytes; valid: a file of at "
                           f"most {max_bytes} bytes")
    return data


def decode_text(data: bytes, *, field: str, error: type[InputError] = InputError) -> str:
    """UTF-8 text of ``data`` (a leading byte-order mark is dropped)."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(field, f"not UTF-8 text (byte {exc.start}); valid: a UTF-8 JSON "
                           "file") from None


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(key)
        out[key] = value
    return out


class _DuplicateKeyError(ValueError):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _too_deep(data: Any, limit: int) -> bool:
    """Whether ``data`` nests arrays/objects deeper than ``limit`` (iterative; only
    containers are pushed, so a long flat array costs one cheap pass)."""
    containers = (dict, list)
    stack = [(data, 1)] if type(data) in containers else []
    while stack:
        value, depth = stack.pop()
        if depth > limit:
            return True
        for child in (value.values() if type(value) is dict else value):
            if type(child) in containers:
                stack.append((child, depth + 1))
    return False


def parse_json(
    text: str, *, field: str, error: type[InputError] = InputError,
    max_depth: int = MAX_JSON_DEPTH,
) -> Any:
    """Parse ``text`` as JSON, rejecting duplicate keys and nesting deeper than
    ``max_depth``; every failure is ``error(field, one line)``."""
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys)
    except _DuplicateKeyError as exc:
        raise error(field, f"the key {short(exc.key)} appears twice in one object; valid: "
                           "each key once") from None
    except json.JSONDecodeError as exc:
        raise error(field, f"not valid JSON: {exc.msg} at line {exc.lineno} column "
                           f"{exc.colno}") from None
    except RecursionError:
        raise error(field, f"nested deeper than {max_depth} levels; valid: a JSON file "
                           "in the documented format") from None
    if _too_deep(data, max_depth):
        raise error(field, f"nested deeper than {max_depth} levels; valid: a JSON file in "
                           "the documented format")
    return data


def load_json(
    path: str | os.PathLike[str], *, field: str, max_bytes: int,
    error: type[InputError] = InputError,
) -> Any:
    """:func:`read_bytes`, :func:`decode_text` and :func:`parse_json` in one call."""
    data = read_bytes(path, field=field, max_bytes=max_bytes, error=error)
    return parse_json(decode_text(data, field=field, error=error), field=field, error=error)
