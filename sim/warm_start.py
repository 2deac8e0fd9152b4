"""Articulated warm starting: the one solver setting pybullet's Python API leaves out.

Why it matters. Every body of the desk is a Featherstone multibody, and Bullet solves
multibody contacts by projected Gauss-Seidel starting every step from zero impulse
unless ``SOLVER_USE_ARTICULATED_WARMSTARTING`` is set (it is not by default). A sheet
strip of 0.3 g pressed between a fingertip link of ~10 g and the static table is the
worst case of that: each Gauss-Seidel sweep passes on only about m_strip / m_tip of the
press, so at 50 iterations a fingertip sinks through the sheet onto the table (the old
remedy was 600 iterations while the hand touched paper, 4-8x the wall time). Warm
started, each step begins from the previous step's impulses (scaled by the change of the
constraint's right-hand side, as Bullet does), so a sustained press is carried at the
default iteration count. A warm start changes only the solver's initial guess, not the
contact model: a converged solution is the same with or without it.

How. pybullet 3.2.7 implements the setting in its C API
(``b3PhysicsParamSetArticulatedWarmStartingFactor``, which also sets the solver-mode
bit) but not in ``setPhysicsEngineParameter``. The C API needs the client's
``b3PhysicsClientHandle``, which the Python module keeps in its static array
``sPhysicsClients1`` indexed by the client id. :func:`enable_articulated_warm_starting`
finds that array through the ELF symbol table of pybullet's own shared library (the
PyPI wheels ship it unstripped), reads the handle, and submits the command through the
library's exported C functions with ``ctypes``. Nothing else of pybullet's state is
touched. Anything unexpected (no symbol table, a handle that is not connected, a
command that does not complete) raises :class:`WarmStartError` rather than simulating
silently without it.
"""

from __future__ import annotations

import ctypes
import functools
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet

from desk_tamp.errors import DeskTampError

CLIENT_ARRAY_SYMBOL = "sPhysicsClients1"
"""pybullet's static array of client handles (pybullet.c), indexed by client id."""
ANCHOR_SYMBOL = "b3InitPhysicsParamCommand"
"""An exported function whose run-time address locates the library's load base."""
_ELF_MAGIC = b"\x7fELF"
_SHT_SYMTAB = 2
_POINTER_BYTES = 8
_ELF64_SYM = np.dtype([("name", "<u4"), ("info", "u1"), ("other", "u1"), ("shndx", "<u2"),
                       ("value", "<u8"), ("size", "<u8")])
_STATUS_CLIENT_COMMAND_COMPLETED = 2
"""``CMD_CLIENT_COMMAND_COMPLETED`` of pybullet's SharedMemoryPublic.h (3.2.x)."""


class WarmStartError(DeskTampError):
    """Articulated warm starting could not be enabled on a pybullet client."""


@dataclass(frozen=True)
class _Symbols:
    """Link-time addresses (bytes, relative to the load base) and sizes of two symbols."""

    clients_offset: int
    clients_size: int
    anchor_offset: int


def _elf_symbols(path: Path, names: tuple[str, ...]) -> dict[str, tuple[int, int]]:
    """``{name: (st_value, st_size)}`` of ``names`` in the ELF64 symbol table of ``path``."""
    with path.open("rb") as f:
        header = f.read(64)
        if header[:4] != _ELF_MAGIC or header[4] != 2 or header[5] != 1:
            raise WarmStartError(f"{path} is not a little-endian ELF64 library")
        shoff, = struct.unpack_from("<Q", header, 0x28)
        shentsize, shnum = struct.unpack_from("<HH", header, 0x3A)
        f.seek(shoff)
        sections = f.read(shentsize * shnum)

        def read(offset: int, size: int) -> bytes:
            f.seek(offset)
            return f.read(size)

        found: dict[str, tuple[int, int]] = {}
        for k in range(shnum):
            sh_type, = struct.unpack_from("<I", sections, k * shentsize + 4)
            if sh_type != _SHT_SYMTAB:
                continue
            offset, size, link, _, _, entsize = struct.unpack_from("<QQIIQQ", sections,
                                                                   k * shentsize + 0x18)
            strings = read(*struct.unpack_from("<QQ", sections, link * shentsize + 0x18))
            table = np.frombuffer(read(offset, size), dtype=_ELF64_SYM, count=size // entsize)
            for name in names:
                # Every place the name stands alone in the string table may be its st_name.
                needle, start = b"\0" + name.encode() + b"\0", 0
                while name not in found and (at := strings.find(needle, start)) >= 0:
                    hits = np.flatnonzero(table["name"] == at + 1)
                    if hits.size:
                        entry = table[hits[0]]
                        found[name] = (int(entry["value"]), int(entry["size"]))
                    start = at + 1
    missing = [n for n in names if n not in found]
    if missing:
        raise WarmStartError(f"{path} has no symbol table entry for {', '.join(missing)} "
                             "(a stripped pybullet build); install the PyPI wheel")
    return found


@functools.cache
def _symbols(path: Path) -> _Symbols:
    """The two symbols of pybullet's library at ``path`` (read once per process: the
    library file does not change while it is loaded)."""
    table = _elf_symbols(path, (CLIENT_ARRAY_SYMBOL, ANCHOR_SYMBOL))
    clients_offset, clients_size = table[CLIENT_ARRAY_SYMBOL]
    return _Symbols(clients_offset=clients_offset, clients_size=clients_size,
                    anchor_offset=table[ANCHOR_SYMBOL][0])


def enable_articulated_warm_starting(client_id: int, *, factor: float) -> None:
    """Warm start multibody constraints of pybullet client ``client_id`` by ``factor``.

    ``factor`` in (0, 1] scales the previous step's impulse (Bullet's
    ``m_articulatedWarmstartingFactor``; 1 = the full impulse). Raises
    :class:`WarmStartError` when the setting cannot be applied.
    """
    if not 0.0 < factor <= 1.0:
        raise WarmStartError(f"warm starting factor {factor}; valid: 0 < factor <= 1")
    path = Path(pybullet.__file__).resolve()
    symbols = _symbols(path)
    if not 0 <= client_id < symbols.clients_size // _POINTER_BYTES:
        raise WarmStartError(f"pybullet client id {client_id} is outside {CLIENT_ARRAY_SYMBOL}")
    lib = ctypes.CDLL(str(path))
    anchor = ctypes.cast(getattr(lib, ANCHOR_SYMBOL), ctypes.c_void_p).value
    if anchor is None:
        raise WarmStartError(f"{ANCHOR_SYMBOL} has no address in {path}")
    base = anchor - symbols.anchor_offset
    handle = ctypes.c_void_p.from_address(
        base + symbols.clients_offset + _POINTER_BYTES * client_id).value
    lib.b3CanSubmitCommand.restype = ctypes.c_int
    lib.b3CanSubmitCommand.argtypes = [ctypes.c_void_p]
    if not handle or not lib.b3CanSubmitCommand(handle):
        raise WarmStartError(f"pybullet client {client_id} is not connected")
    lib.b3InitPhysicsParamCommand.restype = ctypes.c_void_p
    lib.b3InitPhysicsParamCommand.argtypes = [ctypes.c_void_p]
    lib.b3PhysicsParamSetArticulatedWarmStartingFactor.restype = ctypes.c_int
    lib.b3PhysicsParamSetArticulatedWarmStartingFactor.argtypes = [ctypes.c_void_p,
                                                                   ctypes.c_double]
    lib.b3SubmitClientCommandAndWaitStatus.restype = ctypes.c_void_p
    lib.b3SubmitClientCommandAndWaitStatus.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.b3GetStatusType.restype = ctypes.c_int
    lib.b3GetStatusType.argtypes = [ctypes.c_void_p]
    command = lib.b3InitPhysicsParamCommand(handle)
    lib.b3PhysicsParamSetArticulatedWarmStartingFactor(command, float(factor))
    status = lib.b3SubmitClientCommandAndWaitStatus(handle, command)
    if not status or lib.b3GetStatusType(status) != _STATUS_CLIENT_COMMAND_COMPLETED:
        raise WarmStartError(f"pybullet client {client_id} did not accept the warm-start "
                             "setting")
