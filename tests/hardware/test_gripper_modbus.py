"""The Rochu gripper client against pymodbus's own Modbus-RTU serial server, over a
pseudo-terminal pair: the exact coil-write frames, in order, on the trajectory clock."""

from __future__ import annotations

import os
import tty
import warnings

import numpy as np
import pytest

pytest.importorskip("pymodbus")

from desk_tamp.execution.executor import ExecutionStatus
from desk_tamp.hardware.gripper import (
    COIL_CLOSE,
    COIL_OPEN,
    GripperError,
    ModbusGripper,
    SerialSettings,
)
from desk_tamp.hardware.servo import ServoExecutor
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.quiet_stdout import QuietStdout
from desk_tamp.refine.plan import HOME_Q_RAD

from .modbus_pty import ModbusPty

with QuietStdout():
    from desk_tamp.sim.config import SimConfig
    from desk_tamp.sim.robot import SimRobot
    from desk_tamp.sim.robot_link import PybulletRobotLink
    from desk_tamp.sim.simulation import Simulation, connect


def crc16_modbus(frame: bytes) -> bytes:
    """The Modbus-RTU CRC (polynomial 0xA001, initial 0xFFFF), low byte first."""
    crc = 0xFFFF
    for byte in frame:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return bytes((crc & 0xFF, crc >> 8))


def write_coil_frame(coil: int, on: bool) -> bytes:
    """Device 1, function 0x05, coil address, 0xFF00 (on) or 0x0000 (relax), CRC."""
    body = bytes((1, 0x05, coil >> 8, coil & 0xFF, 0xFF if on else 0x00, 0x00))
    return body + crc16_modbus(body)


EXPECTED = {
    "close": [write_coil_frame(COIL_OPEN, False), write_coil_frame(COIL_CLOSE, True)],
    "open": [write_coil_frame(COIL_CLOSE, False), write_coil_frame(COIL_OPEN, True)],
    "relax": [write_coil_frame(COIL_CLOSE, False), write_coil_frame(COIL_OPEN, False)],
}


@pytest.fixture
def server():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # pymodbus 3.16's datastore
        pty = ModbusPty.open()
    yield pty
    pty.close()


def test_each_command_is_its_coil_writes_in_order(server):
    gripper = ModbusGripper(SerialSettings(server.client_port))
    try:
        for command in ("close", "open", "relax", "close"):
            gripper.send(command)
        assert gripper.wait_idle(10.0) and gripper.fault() == ""
        frames = [f for _, f in server.frames]
        assert frames == (EXPECTED["close"] + EXPECTED["open"] + EXPECTED["relax"]
                          + EXPECTED["close"])
        assert frames[1].hex() == "01050100ff008dc6"  # close on, as the controller expects
        coils = gripper._client.read_coils(COIL_CLOSE, count=2, device_id=1)
        assert coils.bits[:2] == [True, False]  # the server's coils: closing, not opening
    finally:
        gripper.close()


def test_trajectory_gripper_events_fire_on_the_servo_clock(server):
    """Through the 500 Hz servo loop (paced to the wall clock): each command's frames
    reach the controller after its period starts and before the next command's."""
    trajectory = (Trajectory.empty().then_gripper("close", dwell_s=0.6)
                  .then_gripper("open", dwell_s=0.6).then_gripper("relax", dwell_s=0.4))
    ticks = [round(e.time_s / 0.002) for e in trajectory.gripper_events]
    gripper = ModbusGripper(SerialSettings(server.client_port))
    with QuietStdout():
        sim = Simulation(connect(), SimConfig())
    try:
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
        link = PybulletRobotLink(sim, robot, realtime=True)
        run = ServoExecutor(link, gripper).run(trajectory)
        assert gripper.wait_idle(10.0) and gripper.fault() == ""
    finally:
        gripper.close()
        sim.close()
    assert run.report.status is ExecutionStatus.COMPLETED
    frames = [f for _, f in server.frames]
    assert frames == EXPECTED["close"] + EXPECTED["open"] + EXPECTED["relax"]
    arrived = np.array([t for t, _ in server.frames])
    fired = [run.tick_wall_s(k) for k in ticks]
    for i, start in enumerate(fired):
        pair = arrived[2 * i: 2 * i + 2]
        assert np.all(pair >= start)
        if i + 1 < len(fired):
            assert np.all(pair < fired[i + 1])


def test_a_silent_controller_is_a_gripper_fault_and_the_arm_stops():
    """Nobody answers on the line: the write times out, the servo loop stops."""
    master, slave = os.openpty()
    tty.setraw(slave)
    gripper = ModbusGripper(SerialSettings(os.ttyname(slave)), timeout_s=0.2)
    with QuietStdout():
        sim = Simulation(connect(), SimConfig())
    try:
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
        link = PybulletRobotLink(sim, robot, realtime=True)
        hold = Trajectory.empty().then_gripper("close", dwell_s=3.0)
        report = ServoExecutor(link, gripper).execute(hold)
    finally:
        gripper.close()
        sim.close()
        os.close(master)
        os.close(slave)
    assert report.status is ExecutionStatus.GRIPPER_FAULT and report.status.is_fault
    assert "coil 0x0101" in report.detail
    assert report.duration_s < 3.0


def test_a_port_that_does_not_exist_is_a_clear_error():
    with pytest.raises(GripperError, match="/dev/does-not-exist"):
        ModbusGripper(SerialSettings("/dev/does-not-exist"))
