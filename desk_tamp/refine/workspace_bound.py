"""Free motions that keep the hand inside the workspace box.

OMPL's free motions are checked against collisions only, and a few wander: on the
built-in desks some swung a fingertip up to 0.7 m outside the table's box. A free motion
whose timed samples leave the workspace box is therefore planned again with the box as
part of validity (shrunk by :data:`PLANNING_MARGIN_M` first, then the box itself): a
configuration is valid when it is collision-free *and* the TCP and every fingertip
(:data:`desk_tamp.safety.workspace.TOOL_POINTS`) are inside. The
conservative-advancement certificate gets one more row, the points' clearance to the
box, with their reach from every joint axis, so certified stretches stay inside too.
Motions that never leave the box are kept as planned.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.robot_geometry import ChainKinematics
from desk_tamp.motion.clearance import CertifiedChecker
from desk_tamp.safety.workspace import TOOL_POINTS, Workspace, tool_points_m

PLANNING_MARGIN_M = 0.01
"""Planning keeps the hand this far inside the box's sides and top (m): TOPP-RA's spline
stays within 0.005 rad of the planned polyline, a few millimetres at the hand; the
pre-flight check verifies the timed result against the full box."""


def leaves_box(q_rad: NDArray[np.float64], workspace: Workspace, *,
               chain: ChainKinematics) -> bool:
    """Whether any of the configurations (N, 6), rad, puts a tool point outside the box
    (the floor without contact)."""
    points = tool_points_m(chain.frames_many(np.atleast_2d(q_rad)))
    return bool(np.any(workspace.clearance_m(points) < 0.0))


def bounded_checker(checker: CertifiedChecker, workspace: Workspace, *,
                    chain: ChainKinematics) -> CertifiedChecker:
    """``checker`` with the workspace box added to validity and to the certificate."""
    reach_max = _reach_max_m(chain)

    def box_clearance(frames: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        points = tool_points_m(frames[None])[0]
        return float(workspace.clearance_m(points).min()), points

    def box_row(q: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        frames = chain.frames(q)
        clearance, points = box_clearance(frames)
        axes_origin, axes_z = frames[1:7, :3, 3], frames[1:7, :3, 2]
        v = points[:, None, :] - axes_origin[None]
        along = np.sum(v * axes_z[None], axis=-1, keepdims=True)
        reach = np.linalg.norm(v - along * axes_z[None], axis=-1).max(axis=0)
        return clearance, reach

    def is_valid(q: NDArray[np.float64]) -> bool:
        return box_clearance(chain.frames(q))[0] > 0.0 and checker.is_valid(q)

    def clearance(q: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        distance, reach, reach_bound = checker.clearance(q)
        box_clearance, box_reach = box_row(q)
        return (np.append(distance, box_clearance), np.vstack([reach, box_reach]),
                np.vstack([reach_bound, reach_max]))

    return CertifiedChecker(is_valid=is_valid, clearance=clearance, error_m=checker.error_m)


def _reach_max_m(chain: ChainKinematics) -> NDArray[np.float64]:
    """(6,): bound (m), any configuration, on a tool point's distance from each joint axis.

    Joint k's axis passes through chain frame k + 1's origin; tool0 is the fixed DH
    translations k .. 5 from it, and a tool point at most its offset from tool0.
    """
    step_m = np.linalg.norm(chain.F_fixed[:, :3, 3], axis=1)
    offset_m = max(float(np.linalg.norm(p)) for _, p in TOOL_POINTS)
    return np.array([float(np.sum(step_m[k:])) + offset_m for k in range(len(step_m))])
