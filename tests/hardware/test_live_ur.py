"""Against a live UR5e or URSim (``DESK_TAMP_UR_HOST=<address>``; skipped otherwise).

Run: ``DESK_TAMP_UR_HOST=192.168.56.101 .venv/bin/python -m pytest -m hardware tests/hardware``
with the arm in remote control, clear of everything around it: the motion test turns
wrist 3 by 0.2 rad and back at speed 0.1.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

pytestmark = [
    pytest.mark.hardware,
    pytest.mark.skipif(not os.environ.get("DESK_TAMP_UR_HOST"),
                       reason="set DESK_TAMP_UR_HOST to a UR controller or URSim"),
]


@pytest.fixture
def link():
    pytest.importorskip("rtde_control")
    from desk_tamp.hardware.rtde_link import RtdeRobotLink

    link = RtdeRobotLink(os.environ["DESK_TAMP_UR_HOST"])
    yield link
    link.close()


def test_the_link_reads_the_arm(link):
    state = link.read()
    assert state.connected and state.fault() == ""
    assert state.q_rad.shape == (6,) and np.all(np.isfinite(state.q_rad))


def test_a_small_wrist_turn_is_streamed_and_followed(link):
    from desk_tamp.execution.robot_link import LinkState
    from desk_tamp.hardware.servo import ServoExecutor
    from desk_tamp.motion.timing import time_parameterize
    from desk_tamp.motion.trajectory import Trajectory
    from desk_tamp.robot import JointLimits

    class NoGripper:
        def send(self, command: str) -> None:
            raise AssertionError("this trajectory has no gripper event")

        def fault(self) -> str:
            return ""

    q0 = link.read().q_rad
    q1 = np.array(q0)
    q1[5] += 0.2
    timed = time_parameterize(np.stack([q0, q1, q0]), limits=JointLimits.ur5e_default(),
                              speed_fraction=0.1)
    trajectory = Trajectory.empty().then_segment(timed.segment, kind="free")
    report = ServoExecutor(link, NoGripper()).execute(trajectory)
    assert report.status.value == "completed", report.detail
    assert report.max_tracking_error_rad < 0.05
    assert isinstance(link.read(), LinkState)
