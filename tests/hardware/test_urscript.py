"""The dry run's URScript program, parsed back: its waypoints are the servo targets."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.hardware.urscript import ScriptMotion, parse_urscript, write_urscript
from desk_tamp.motion.sampling import sample_trajectory, servo_stream
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.refine.tamp import plan_and_refine
from desk_tamp.scene.builtin import builtin_scene

SETTLE_S = 0.3


@pytest.fixture(scope="module")
def plan():
    tamp = plan_and_refine(builtin_scene("C211"), seed=0, speed_fraction=0.25)
    assert tamp.status.value == "solved"
    return tamp


def test_waypoints_match_the_trajectory_to_a_microradian(plan):
    motions = [ScriptMotion(f"action {a.index + 1}", a.trajectory) for a in plan.actions]
    text = write_urscript(motions, q_start_rad=HOME_Q_RAD, speed_fraction=0.25,
                          lookahead_s=0.1, gain=300.0, settle_s=SETTLE_S)
    program = parse_urscript(text)
    assert program.period_s == 0.002 and program.lookahead_s == 0.1 and program.gain == 300.0
    np.testing.assert_allclose(program.start_q_rad, HOME_Q_RAD, atol=1e-6)
    expected, gripper, q_end = [], [], np.asarray(HOME_Q_RAD)
    hold = round(SETTLE_S / 0.002)
    for a in plan.actions:
        stream = servo_stream(a.trajectory, q_hold_rad=q_end)
        # The trajectory itself, sampled on the 2 ms clock (not only the stream's copy).
        q_ref, _ = sample_trajectory(a.trajectory, stream.times_s, q_hold_rad=q_end)
        offset = len(expected)
        expected += list(q_ref[1:]) + [q_ref[-1]] * hold
        gripper += [(offset + k, c) for k, c in stream.gripper_ticks]
        q_end = q_ref[-1]
    assert program.targets_rad.shape == (len(expected), 6)
    assert np.max(np.abs(program.targets_rad - np.array(expected))) < 1e-6
    assert program.gripper == tuple(gripper)
    commands = [c for _, c in program.gripper]
    assert commands == [e.command for a in plan.actions for e in a.trajectory.gripper_events]
    assert text.count("servoj(") == len(expected) and text.rstrip().endswith("desk_tamp_dry_run()")
    # A segment's own samples are reproduced where the 2 ms clock meets them.
    first = plan.actions[0].trajectory.segments[0]
    on_grid = np.isclose(first.t_s / 0.002, np.round(first.t_s / 0.002), atol=1e-9)
    k = np.round(first.t_s[on_grid] / 0.002).astype(int)
    assert len(k) >= 2
    targets = np.vstack([program.start_q_rad, program.targets_rad])
    assert np.max(np.abs(targets[k] - first.q_rad[on_grid])) < 1e-6


def test_movej_to_the_start_uses_the_speed_scaling(plan):
    text = write_urscript([ScriptMotion("a", plan.actions[0].trajectory)],
                          q_start_rad=HOME_Q_RAD, speed_fraction=0.25, lookahead_s=0.1,
                          gain=300.0, settle_s=0.0)
    movej = next(line for line in text.splitlines() if "movej(" in line)
    assert movej.endswith(f"a={0.25**2 * 5.0!r}, v={0.25 * np.pi!r})")


def test_text_that_is_not_a_dry_run_program_is_refused():
    with pytest.raises(InputError, match="not a desk-tamp dry-run program"):
        parse_urscript("def prog():\n  movej([0,0,0,0,0,0], a=1, v=1)\nend\n")
    with pytest.raises(InputError, match="expected 6 joint values"):
        parse_urscript("  movej([0,0,0,0,0,0], a=1, v=1)\n  servoj([0, 0], 0, 0, 0.002, 0.1, 300)")
