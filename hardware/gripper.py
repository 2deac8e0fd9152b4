"""The Rochu soft gripper's controller over Modbus-RTU: coil writes on a serial port.

The protocol of the original system (``reference/paper-facts.md``): device (slave) 1,
function 0x05 (write single coil), coil 0x0100 = close (positive pressure), coil
0x0101 = open (vacuum), value 0xFF00 = on, 0x0000 = relax (valve off), 9600 baud. The
byte framing is not documented there; 8 data bits, no parity, 1 stop bit (8N1, the
Modbus-RTU default for controllers without parity) is assumed and can be changed.

A command switches the other valve off before it switches its own on, so the two are
never on together: ``close`` = [0x0101 ← 0x0000, 0x0100 ← 0xFF00], ``open`` =
[0x0100 ← 0x0000, 0x0101 ← 0xFF00], ``relax`` = [0x0100 ← 0x0000, 0x0101 ← 0x0000]
(:data:`COIL_WRITES`). At 9600 baud one request and its echo take about 20 ms, ten
servo periods, so :class:`ModbusGripper` writes from its own thread: ``send`` only
queues, and a failed write (no reply, an exception reply) becomes :meth:`fault`.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass

from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.motion.trajectory import GRIPPER_COMMANDS

DEVICE_ID = 1
"""The gripper controller's Modbus device (slave) address."""
COIL_CLOSE = 0x0100
"""Coil that pressurises the fingers closed."""
COIL_OPEN = 0x0101
"""Coil that pulls the fingers open by vacuum."""
BAUD_RATE = 9600
"""The controller's serial rate (bit/s)."""
REPLY_TIMEOUT_S = 0.5
"""How long a write waits for the controller's echo (s): 25x the 20 ms round trip."""
COIL_WRITES: dict[str, tuple[tuple[int, bool], ...]] = {
    "close": ((COIL_OPEN, False), (COIL_CLOSE, True)),
    "open": ((COIL_CLOSE, False), (COIL_OPEN, True)),
    "relax": ((COIL_CLOSE, False), (COIL_OPEN, False)),
}
"""The coil writes of each gripper command, in order (module docstring)."""


class GripperError(DeskTampError):
    """The gripper's serial port cannot be opened or the controller does not answer."""


@dataclass(frozen=True)
class SerialSettings:
    """The serial line: ``port`` (a device path), baud rate, data bits, parity, stop bits."""

    port: str
    baudrate: int = BAUD_RATE
    bytesize: int = 8
    parity: str = "N"
    stopbits: int = 1


class ModbusGripper:
    """:class:`~desk_tamp.execution.robot_link.GripperLink` over pymodbus (module docstring).

    Opens the port on construction (``GripperError`` when it cannot); :meth:`close`
    stops the writer thread and the port. Commands are written in the order sent.
    """

    def __init__(self, settings: SerialSettings, *, timeout_s: float = REPLY_TIMEOUT_S) -> None:
        from pymodbus.client import ModbusSerialClient

        self.settings = settings
        self._client = ModbusSerialClient(
            settings.port, baudrate=settings.baudrate, bytesize=settings.bytesize,
            parity=settings.parity, stopbits=settings.stopbits, timeout=timeout_s, retries=0)
        if not self._client.connect():
            raise GripperError(f"cannot open the gripper's serial port {settings.port!r}")
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._fault = ""
        self._idle = threading.Event()
        self._idle.set()
        self._thread = threading.Thread(target=self._write_loop, name="rochu-modbus",
                                        daemon=True)
        self._thread.start()

    def send(self, command: str) -> None:
        """Queue ``command`` (``open``, ``close`` or ``relax``); returns at once."""
        if command not in COIL_WRITES:
            raise InputError("command", f"{command!r}; valid: {', '.join(GRIPPER_COMMANDS)}")
        self._idle.clear()
        self._queue.put(command)

    def fault(self) -> str:
        """Why a write failed ("" while every write was acknowledged)."""
        return self._fault

    def wait_idle(self, timeout_s: float) -> bool:
        """Wait until every queued command is written (or failed); False on timeout."""
        return self._idle.wait(timeout_s)

    def close(self) -> None:
        """Stop the writer after the queued commands and close the port."""
        self._queue.put(None)
        self._thread.join(timeout=5.0)
        self._client.close()

    def _write_loop(self) -> None:
        from pymodbus.exceptions import ModbusException

        while (command := self._queue.get()) is not None:
            if not self._fault:
                for coil, on in COIL_WRITES[command]:
                    try:
                        reply = self._client.write_coil(coil, on, device_id=DEVICE_ID)
                    except ModbusException as err:
                        self._fault = f"gripper {command}: coil 0x{coil:04X} write failed: {err}"
                        break
                    if reply.isError():
                        self._fault = f"gripper {command}: coil 0x{coil:04X} refused: {reply}"
                        break
            if self._queue.empty():
                self._idle.set()
        self._idle.set()

