"""A pseudo-terminal pair with pymodbus's own Modbus-RTU serial server on one end.

Two ptys; a thread copies bytes between their master sides, so each slave side is a
real serial device (``/dev/pts/N``) and what one end writes the other reads, as over a
null-modem cable. The server (``pymodbus.server.ModbusSerialServer``, device 1, 512
coils) runs its own asyncio loop in a thread and records every request frame it
receives, with the monotonic time it arrived.
"""

from __future__ import annotations

import asyncio
import os
import select
import threading
import time
import tty
from dataclasses import dataclass, field


def _relay(a: int, b: int, stop: threading.Event) -> None:
    while not stop.is_set():
        ready, _, _ = select.select([a, b], [], [], 0.05)
        for fd in ready:
            try:
                data = os.read(fd, 1024)
            except OSError:
                return
            os.write(b if fd == a else a, data)


@dataclass
class ModbusPty:
    """The client's port and the server's recorded request frames ``(time_s, bytes)``."""

    client_port: str
    frames: list[tuple[float, bytes]] = field(default_factory=list)
    _stop: threading.Event = field(default_factory=threading.Event)
    _threads: list[threading.Thread] = field(default_factory=list)
    _fds: list[int] = field(default_factory=list)
    _loop: asyncio.AbstractEventLoop | None = None
    _server: object = None

    @classmethod
    def open(cls) -> ModbusPty:
        from pymodbus.datastore import (
            ModbusDeviceContext,
            ModbusSequentialDataBlock,
            ModbusServerContext,
        )
        from pymodbus.server import ModbusSerialServer

        m1, s1 = os.openpty()
        m2, s2 = os.openpty()
        for fd in (s1, s2):
            tty.setraw(fd)
        pty = cls(client_port=os.ttyname(s1))
        pty._fds = [m1, s1, m2, s2]
        relay = threading.Thread(target=_relay, args=(m1, m2, pty._stop), daemon=True)
        relay.start()
        pty._threads.append(relay)
        coils = ModbusSequentialDataBlock(1, [False] * 0x200)
        context = ModbusServerContext(devices={1: ModbusDeviceContext(co=coils)}, single=False)

        def trace(sending: bool, data: bytes) -> bytes:
            if not sending:
                pty.frames.append((time.perf_counter(), bytes(data)))
            return data

        ready = threading.Event()

        def serve() -> None:
            async def main() -> None:
                server = ModbusSerialServer(context, port=os.ttyname(s2), baudrate=9600,
                                            trace_packet=trace)
                pty._server = server
                pty._loop = asyncio.get_running_loop()
                await server.listen()
                ready.set()
                await asyncio.get_running_loop().create_future()  # until shut down

            asyncio.run(main())

        thread = threading.Thread(target=serve, daemon=True)
        thread.start()
        pty._threads.append(thread)
        if not ready.wait(5.0):
            raise RuntimeError("the Modbus server did not start")
        return pty

    def close(self) -> None:
        if self._loop is not None:
            asyncio.run_coroutine_threadsafe(self._server.shutdown(), self._loop)
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=5.0)
        for fd in self._fds:
            os.close(fd)
