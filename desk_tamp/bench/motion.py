"""Motion-planning benchmark figures: OMPL query time and TOPP-RA time per segment.

:func:`motion_benchmark` plans ``n_queries`` random free motions between top-down TCP
poses over the desk, against :class:`TablePlaneCheck` (the arm's kinematic skeleton must
stay above the table plane and out of one box, a stand-in for a pen holder or monitor,
until the FCL world is wired in), then times TOPP-RA on every solved path. It returns a
:class:`MotionBenchmark` of figures; printing and CLI wiring are the caller's business.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.motion.free_motion import FreeMotionStatus, plan_free_motion
from desk_tamp.motion.timing import time_parameterize
from desk_tamp.motion.validity import ValidityFn
from desk_tamp.robot.ik import ik_closest_tcp
from desk_tamp.robot.ur5e import TCP_OFFSET_M, JointLimits, dh_frames

# Elbow up, tool down, over the desk (+x): the IK reference for the random queries.
Q_DESK_HOME_RAD = np.array([math.pi, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
_SEGMENT_FRACTIONS = np.linspace(0.0, 1.0, 6)


@dataclass(frozen=True)
class TablePlaneCheck:
    """Validity of a joint vector (rad): the arm's skeleton clears a plane and a box.

    The skeleton is the chain of straight segments between the origins of DH frames 1..6
    and the TCP, sampled at 6 points each; every point must be at least ``clearance_m``
    above ``table_z_m`` and outside the axis-aligned box ``box_lo_m``..``box_hi_m``
    (base frame, metres) inflated by ``clearance_m``.
    """

    table_z_m: float = 0.0
    clearance_m: float = 0.03
    box_lo_m: tuple[float, float, float] = (0.40, -0.05, 0.0)
    box_hi_m: tuple[float, float, float] = (0.50, 0.05, 0.25)

    def __call__(self, q_rad: NDArray[np.float64]) -> bool:
        """True when ``q_rad`` (6,) keeps the skeleton above the table and out of the box."""
        frames = dh_frames(q_rad)
        origins = np.empty((7, 3))
        origins[:6] = frames[1:, :3, 3]
        origins[6] = frames[6, :3, 3] + TCP_OFFSET_M * frames[6, :3, 2]
        a, b = origins[:-1], origins[1:]
        pts = (a[:, None, :] + _SEGMENT_FRACTIONS[None, :, None] * (b - a)[:, None, :]).reshape(
            -1, 3
        )
        c = self.clearance_m
        if pts[:, 2].min() < self.table_z_m + c:
            return False
        lo = np.asarray(self.box_lo_m) - c
        hi = np.asarray(self.box_hi_m) + c
        return not bool(np.any(np.all((pts >= lo) & (pts <= hi), axis=1)))


@dataclass(frozen=True)
class MotionBenchmark:
    """Figures from :func:`motion_benchmark` (times in ms of wall clock on this machine).

    ``ompl_*`` cover every query (straight-line fast path included); ``rrt_median_ms``
    only the queries that needed RRTConnect (None if none did). ``toppra_*`` are per
    solved path (one rest-to-rest segment each). ``peak_*_ratio`` are the largest dense-
    check ratios to the limits over all segments; ``check_us`` the median cost of one
    validity check and ``checks_median`` the median number of checks per query.
    """

    n_queries: int
    n_solved: int
    straight_line_share: float
    ompl_median_ms: float
    ompl_p90_ms: float
    rrt_median_ms: float | None
    checks_median: float
    check_us: float
    n_segments: int
    toppra_median_ms: float
    toppra_p90_ms: float
    peak_velocity_ratio: float
    peak_acceleration_ratio: float


def _top_down(x_m: float, y_m: float, z_m: float, yaw_rad: float) -> NDArray[np.float64]:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    T[:3, 3] = (x_m, y_m, z_m)
    return T


def _random_desk_config(
    rng: np.random.Generator, check: ValidityFn, limits: JointLimits
) -> NDArray[np.float64]:
    """A valid configuration with the TCP pointing down somewhere over the desk."""
    for _ in range(1000):
        x, y = rng.uniform(0.3, 0.7), rng.uniform(-0.4, 0.4)
        z, yaw = rng.uniform(0.08, 0.35), rng.uniform(-math.pi, math.pi)
        ik = ik_closest_tcp(_top_down(x, y, z, yaw), Q_DESK_HOME_RAD, limits=limits)
        if ik.q is not None and check(np.array(ik.q)):
            return np.array(ik.q)
    raise DeskTampError("no valid desk configuration found in 1000 samples")


def motion_benchmark(
    n_queries: int = 50,
    *,
    seed: int = 0,
    time_limit_s: float = 0.5,
    limits: JointLimits | None = None,
    check: ValidityFn | None = None,
) -> MotionBenchmark:
    """Time ``n_queries`` random desk free-motion queries and TOPP-RA on each solved path.

    Start and goal are IK solutions (nearest :data:`Q_DESK_HOME_RAD`) of random top-down
    TCP poses over the desk, drawn with ``numpy.random.default_rng(seed)``; each query
    is planned with ``plan_free_motion(..., seed=seed + i)``. ``check`` is the validity
    callable (True = valid), by default :class:`TablePlaneCheck()`; pass e.g.
    ``lambda q: not world.in_collision(q, stop_at_first=True).collides`` for an FCL
    :class:`~desk_tamp.collision.CollisionWorld`. ``limits`` default to the UR5e's.
    """
    if isinstance(n_queries, bool) or not isinstance(n_queries, int) or n_queries < 1:
        raise InputError("n_queries", f"must be an integer >= 1, got {n_queries!r}")
    lim = JointLimits.ur5e_default() if limits is None else limits
    world = TablePlaneCheck() if check is None else check
    rng = np.random.default_rng(seed)
    count = [0]

    def is_valid(q: NDArray[np.float64]) -> bool:
        count[0] += 1
        return world(q)

    plan_ms, rrt_ms, checks, toppra_ms = [], [], [], []
    straight = solved = 0
    peak_v = peak_a = 0.0
    for i in range(n_queries):
        q_start = _random_desk_config(rng, world, lim)
        q_goal = _random_desk_config(rng, world, lim)
        count[0] = 0
        result = plan_free_motion(q_start, q_goal, is_valid=is_valid, limits=lim,
                                  time_limit_s=time_limit_s, seed=seed + i)
        plan_ms.append(1e3 * result.planning_time_s)
        checks.append(count[0])
        if result.status is not FreeMotionStatus.SOLVED:
            continue
        solved += 1
        straight += int(result.straight_line)
        if not result.straight_line:
            rrt_ms.append(plan_ms[-1])
        timing = time_parameterize(result.path_rad, limits=lim)
        if timing.segment is not None:
            toppra_ms.append(1e3 * timing.segment.timing_time_s)
            peak_v = max(peak_v, timing.segment.peak_velocity_ratio)
            peak_a = max(peak_a, timing.segment.peak_acceleration_ratio)

    q = Q_DESK_HOME_RAD
    t0 = time.perf_counter()
    for _ in range(200):
        world(q)
    check_us = 1e6 * (time.perf_counter() - t0) / 200
    return MotionBenchmark(
        n_queries=n_queries,
        n_solved=solved,
        straight_line_share=straight / n_queries,
        ompl_median_ms=float(np.median(plan_ms)),
        ompl_p90_ms=float(np.percentile(plan_ms, 90)),
        rrt_median_ms=float(np.median(rrt_ms)) if rrt_ms else None,
        checks_median=float(np.median(checks)),
        check_us=check_us,
        n_segments=len(toppra_ms),
        toppra_median_ms=float(np.median(toppra_ms)) if toppra_ms else math.nan,
        toppra_p90_ms=float(np.percentile(toppra_ms, 90)) if toppra_ms else math.nan,
        peak_velocity_ratio=peak_v,
        peak_acceleration_ratio=peak_a,
    )
