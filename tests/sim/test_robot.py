"""The simulated UR5e with compliant soft fingers: kinematics, gripper strokes, compliance."""

from __future__ import annotations

import numpy as np
import pytest

from desk_tamp.errors import InputError
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.robot.gripper import (
    SOFT_GRIPPER,
    gripper_link_frames,
)
from desk_tamp.robot.ur5e import JointLimits, fk, fk_tcp
from desk_tamp.robot.urdf import ur5e_urdf
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.sim.executor import PybulletExecutor
from desk_tamp.sim.robot import FINGER_NAMES, SimRobot

from .helpers_robot import (
    PEN_FRICTION,
    add_pen_along_x,
    add_table,
    chain,
    ik,
    joint_move,
    new_sim,
    top_down_T,
)

FK_TOL_M = 1e-4


def _fingertip_in_tool0(robot: SimRobot, index: int) -> np.ndarray:
    """Centre of a finger's flat end (m) in tool0's frame."""
    T_link = robot.link_pose(robot.finger_link_indices[index])
    tip_world = T_link[:3, 3] + T_link[:3, 2] * (SOFT_GRIPPER.finger_length_m / 2)
    T_tool0 = fk(robot.arm_q_rad())
    return np.linalg.solve(T_tool0, np.append(tip_world, 1.0))[:3]


def test_default_urdf_is_unchanged_by_the_new_option() -> None:
    assert ur5e_urdf(compliant_fingers=False) == ur5e_urdf()
    assert ur5e_urdf(compliant_fingers=True) != ur5e_urdf()


def test_tcp_and_finger_roots_match_the_dh_model_with_fingers_relaxed() -> None:
    limits = JointLimits.ur5e_default()
    rng = np.random.default_rng(7)
    for q in [np.asarray(HOME_Q_RAD), *rng.uniform(limits.position_min, limits.position_max,
                                                   (5, 6))]:
        sim = new_sim()
        try:
            robot = SimRobot.load(sim, q_rad=q)
            sim.step(1)
            q_now = robot.arm_q_rad()
            assert np.max(np.abs(robot.T_world_tcp() - fk_tcp(q_now))) < FK_TOL_M
            rigid = gripper_link_frames(fk(q_now))
            links = {sim.bc.getJointInfo(robot.body_id, j)[12].decode(): j
                     for j in range(sim.bc.getNumJoints(robot.body_id))}
            for name in FINGER_NAMES:
                base = robot.link_pose(links[f"{name}_base"])
                # Relaxed fingers are elastic: gravity sags them by a milliradian or so.
                assert np.max(np.abs(base - rigid[name])) < 5e-3
        finally:
            sim.close()


def test_open_and_close_move_the_tips_by_the_datasheet_strokes() -> None:
    sim = new_sim()
    try:
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
        sim.settle(0.2)
        relaxed = [_fingertip_in_tool0(robot, i) for i in range(4)]
        # Open: the free tips move out by the datasheet stroke. Close: the 39 mm stroke is
        # that of a free finger; here the opposing tips meet first (they collide) after
        # about the 14 mm gap between the straight fingers' surfaces (the tilted tips touch
        # ~2 mm early). Where a pair meets is not fixed: the silicone tips' friction
        # (1.4 x 1.4) holds it wherever it stops, so each tip's share is only bounded.
        gap_m = SOFT_GRIPPER.finger_spacing_m - 2 * SOFT_GRIPPER.finger_radius_m
        robot.grip("open")
        sim.settle(0.5)
        for i in range(4):
            dy = _fingertip_in_tool0(robot, i)[1] - relaxed[i][1]
            side = 1.0 if relaxed[i][1] > 0 else -1.0  # fingers 1, 2 at +y
            assert dy == pytest.approx(side * SOFT_GRIPPER.open_deformation_m, abs=1.5e-3), i
        robot.grip("close")
        sim.settle(0.5)
        inward = [-(_fingertip_in_tool0(robot, i)[1] - relaxed[i][1])
                  * (1.0 if relaxed[i][1] > 0 else -1.0) for i in range(4)]
        for a, b in ((0, 2), (1, 3)):  # opposing tips: finger 1 faces 3, finger 2 faces 4
            assert 0.75 * gap_m < inward[a] + inward[b] < 1.05 * gap_m, (a, b)
            assert min(inward[a], inward[b]) > 0.25 * gap_m, (a, b)
        robot.grip("relax")
        sim.settle(0.5)
        assert np.max(np.abs(robot.finger_bend_rad())) < 1e-3
    finally:
        sim.close()


def test_fingertips_pressed_into_the_table_give_way_without_jamming_the_arm() -> None:
    sim = new_sim()
    try:
        table = builtin_scene("C211").table
        table_id = add_table(sim, table)
        q_above = ik(top_down_T(0.5, 0.2, 0.05), HOME_Q_RAD)
        q_pressed = ik(top_down_T(0.5, 0.2, table.top_z_m - 0.008), q_above)
        robot = SimRobot.load(sim, q_rad=q_above)
        table_before = sim.bc.getBasePositionAndOrientation(table_id)
        report = PybulletExecutor(sim, robot).execute(
            chain(joint_move(q_above, q_pressed, start_s=0.0, duration_s=1.0), ("relax", 0.5)))
        # The arm reached its target (fingers gave way): same bound as free motion.
        assert report.max_tracking_error_rad < 0.005, report.detail
        assert robot.T_world_tcp()[2, 3] == pytest.approx(-0.008, abs=1e-3)
        slides = robot.finger_slide_m()
        # Tips pushed in by the 8 mm (+ ~1 mm contact margin), within the slide's travel.
        assert np.all((slides < -0.007) & (slides > -SOFT_GRIPPER.slide_travel_m)), slides
        for link in robot.finger_link_indices:  # tips rest on the surface, not inside it
            T = robot.link_pose(link)
            tip_z = T[2, 3] + T[2, 2] * SOFT_GRIPPER.finger_length_m / 2
            assert tip_z > table.top_z_m - 0.002
        assert sim.bc.getBasePositionAndOrientation(table_id) == table_before
        # Lifting off restores the straight fingers.
        PybulletExecutor(sim, robot).execute(
            chain(joint_move(q_pressed, q_above, start_s=0.0, duration_s=1.0)))
        assert np.all(np.abs(robot.finger_slide_m()) < 1e-4)
    finally:
        sim.close()


def test_grip_rejects_an_unknown_command() -> None:
    sim = new_sim()
    try:
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
        with pytest.raises(InputError, match="squeeze"):
            robot.grip("squeeze")
    finally:
        sim.close()


def _grasp_and_lift_pen(friction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Top-down grasp of a pen lying along x, lift 0.15 m; (pen xyz, tcp xyz, bends)."""
    sim = new_sim()
    try:
        table = builtin_scene("C211").table
        add_table(sim, table)
        x, y, z = 0.5, 0.0, table.top_z_m
        pen = add_pen_along_x(sim, x_m=x, y_m=y, friction=friction)
        q_above = ik(top_down_T(x, y, z + 0.10), HOME_Q_RAD)
        q_grasp = ik(top_down_T(x, y, z), q_above)
        q_lifted = ik(top_down_T(x, y, z + 0.15), q_grasp)
        robot = SimRobot.load(sim, q_rad=q_above)
        sim.settle(0.2)
        trajectory = chain(
            ("open", 0.3),
            joint_move(q_above, q_grasp, start_s=0.0, duration_s=1.0),
            ("close", 0.5),
            joint_move(q_grasp, q_lifted, start_s=0.0, duration_s=1.5),
        )
        report = PybulletExecutor(sim, robot).execute(trajectory)
        assert report.gripper_events_done == 2
        pen_xyz = np.array(sim.bc.getBasePositionAndOrientation(pen)[0])
        return pen_xyz, robot.T_world_tcp()[:3, 3], robot.finger_bend_rad()
    finally:
        sim.close()


def test_a_pen_is_lifted_by_fingertip_friction() -> None:
    pen_xyz, tcp_xyz, bends = _grasp_and_lift_pen(PEN_FRICTION)
    assert pen_xyz[2] > 0.1, pen_xyz
    assert np.linalg.norm(pen_xyz[:2] - tcp_xyz[:2]) < 0.02  # still between the fingers
    assert np.all(bends < 0.1), bends  # the pen stops the fingers short of their stroke


def test_a_frictionless_pen_is_not_lifted() -> None:
    pen_xyz, tcp_xyz, bends = _grasp_and_lift_pen(0.0)
    # Squeezed by converging fingers with no friction, the pen slips out (it is pushed up
    # and out along its axis); it is not carried.
    assert pen_xyz[2] < 0.05 or np.linalg.norm(pen_xyz - tcp_xyz) > 0.1, pen_xyz
    # The fingers closed on nothing: the opposing tips meet (they collide with each other).
    assert np.all(bends > 0.04), bends


def test_a_curled_pad_never_reaches_into_its_own_finger() -> None:
    """A pad and its finger do not collide (parent and child links), so any overlap is a
    pocket in which a block can be held against the finger by the lip's hinge (traced at
    the release into the pen holder, issue 12): closed (pads curled square), opened and
    relaxed, every corner of each pad's plate lies beyond its finger's end face."""
    from desk_tamp.robot.gripper import PADDED_GRIPPER

    g = PADDED_GRIPPER
    sim = new_sim()
    robot = SimRobot.load(sim, q_rad=HOME_Q_RAD, gripper=g)
    bc = sim.bc
    links = {bc.getJointInfo(robot.body_id, j)[12].decode(): j
             for j in range(bc.getNumJoints(robot.body_id))}
    hw, ht = g.pad_width_m / 2, g.pad_thickness_m / 2
    corners = np.array([[x, y, z, 1.0] for x in (-hw, hw) for y in (-ht, ht)
                        for z in (0.0, g.pad_length_m)])
    for command, curled in (("close", True), ("open", False), ("relax", False)):
        robot.grip(command)
        sim.settle(0.6)
        assert np.all(robot.pad_curl_rad() > 1.2) == curled
        for finger in FINGER_NAMES:
            T_finger = robot.link_pose(links[finger])
            T_pad = robot.link_pose(links[f"{finger}_pad"])
            in_finger = np.linalg.solve(T_finger, (T_pad @ corners.T))[:3]
            assert in_finger[2].min() >= g.finger_length_m / 2 - 1e-4, (command, finger)


def _pad_curl_while_closing_rad(substeps: int) -> list[float]:
    """Finger 1's pad curl (rad) 3, 6 and 11 steps after "close", every step run as
    ``substeps`` sub-steps (the arm at home, nothing touched)."""
    from desk_tamp.robot.gripper import PADDED_GRIPPER

    sim = new_sim()
    sim.set_precision(substeps=substeps, solver_iterations=50)
    robot = SimRobot.load(sim, q_rad=HOME_Q_RAD, gripper=PADDED_GRIPPER)
    robot.grip("close")
    curls = []
    for k in range(11):
        sim.step()
        if k in (2, 5, 10):
            curls.append(float(robot.pad_curl_rad()[0]))
    sim.close()
    return curls


def test_the_pads_curl_at_the_same_rate_at_any_sub_steps() -> None:
    """The pad motors' gain is per step (rescaled per sub-step): at 4 sub-steps a closing
    pad follows the plain step's curl (at the raw gain it ran 0.25 rad ahead after 3
    steps and overshot its rest curl)."""
    plain = _pad_curl_while_closing_rad(1)
    fine = _pad_curl_while_closing_rad(4)
    assert plain[-1] > 1.2  # curled toward its rest within 11 steps
    assert fine == pytest.approx(plain, abs=0.03)
