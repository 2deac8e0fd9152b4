"""Motion and timing: free motions (OMPL RRTConnect), Cartesian segments, TOPP-RA, trajectories.

Everything works in the UR5e's joint space (rad) against a plain validity callable
``is_valid(q_rad) -> bool`` (True = valid; :data:`ValidityFn`), so the FCL collision
world plugs in without these modules knowing about it. OMPL and toppra are imported
only when a planner or the timing runs, so importing this package is cheap.

* :func:`plan_free_motion` — straight line if valid, else RRTConnect + simplification,
  re-verified at fine resolution (:mod:`desk_tamp.motion.free_motion`).
* :class:`CertifiedChecker` — conservative advancement: certifies straight joint-space
  segments from clearance queries, for :func:`plan_free_motion`'s ``checker``
  (:mod:`desk_tamp.motion.clearance`).
* :func:`plan_cartesian` — straight TCP line by IK with branch-flip and collision checks
  (:mod:`desk_tamp.motion.cartesian`).
* :func:`time_parameterize` — TOPP-RA under scaled joint limits, verified on dense
  samples (:mod:`desk_tamp.motion.timing`).
* :class:`Trajectory` — timed segments + gripper events, JSON file format
  (:mod:`desk_tamp.motion.trajectory`).
"""

from desk_tamp.motion.cartesian import (
    CartesianResult,
    CartesianStatus,
    interpolate_poses,
    plan_cartesian,
)
from desk_tamp.motion.clearance import CertifiedChecker, ClearanceFn, certified_length_rad
from desk_tamp.motion.free_motion import FreeMotionResult, FreeMotionStatus, plan_free_motion
from desk_tamp.motion.timing import (
    TimedSegment,
    TimeProfile,
    TimingResult,
    TimingStatus,
    time_parameterize,
)
from desk_tamp.motion.trajectory import (
    GripperEvent,
    Trajectory,
    TrajectoryFileError,
    TrajectorySegment,
    load,
)
from desk_tamp.motion.validity import (
    ValidityFn,
    densify_path,
    first_invalid_state,
    path_is_valid,
)

__all__ = [
    "CartesianResult",
    "CartesianStatus",
    "CertifiedChecker",
    "ClearanceFn",
    "FreeMotionResult",
    "FreeMotionStatus",
    "GripperEvent",
    "TimeProfile",
    "TimedSegment",
    "TimingResult",
    "TimingStatus",
    "Trajectory",
    "TrajectoryFileError",
    "TrajectorySegment",
    "ValidityFn",
    "certified_length_rad",
    "densify_path",
    "first_invalid_state",
    "interpolate_poses",
    "load",
    "path_is_valid",
    "plan_cartesian",
    "plan_free_motion",
    "time_parameterize",
]
