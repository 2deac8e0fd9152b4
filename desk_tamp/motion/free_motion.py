"""Free (collision-avoiding) joint-space motion: straight line if possible, else RRTConnect.

:func:`plan_free_motion` plans in the UR5e's 6-D joint space (rad) bounded by the joint
position limits, against a plain validity callable (:data:`ValidityFn`, True = valid), so
the FCL collision world plugs in without this module knowing about it.

1. The start and goal are checked (limits and validity).
2. Fast path: if the straight joint-space segment is valid at ``resolution_rad``, it is
   returned as a two-waypoint path and OMPL is not run. With a ``checker``
   (:class:`~desk_tamp.motion.clearance.CertifiedChecker`) the segment is certified by
   conservative advancement instead of checked at every ``resolution_rad`` step: a few
   clearance queries where the arm is clear, dense ``is_valid`` steps only where not.
3. Otherwise OMPL's RRTConnect searches, with the space information's state-validity
   checking resolution set so motions are checked every <= ``resolution_rad`` (Euclidean,
   rad) and RRTConnect's range is ``rrt_range_rad``; the path is then shortened by
   OMPL's ``PathSimplifier`` (vertex reduction), step by step.
4. The returned path is re-verified at ``resolution_rad`` with the same callable (or
   the ``checker``), independently of OMPL's own (always dense) checks; if the
   simplified path fails, the unsimplified one is tried, and SOLVED is only reported for
   a path that passes.

Budgets: the result is decided by counts, never by the clock. The search stops after
``max_search_checks`` validity checks (OMPL's termination condition is polled once per
RRTConnect iteration, so a search ends at the same iteration on any machine, at any
load); simplification runs its fixed sequence of steps, each only while fewer than
``max_simplify_checks`` checks were spent on it. ``time_limit_s`` is a safety net
against a runaway validity check: when it stops the search or the simplification, the
result says so (``cut_by_time_limit``) and is no longer repeatable.

ompl 2.x notes: states come from ``space.allocState()`` / ``si.allocState()`` and are
indexed ``state[i]`` or sliced with explicit bounds (``state[0:6]``; open slices such as
``state[:]`` do not work); the validity checker is a plain Python callable taking a
state; OMPL's all-in-one ``PathSimplifier.simplify`` checks its termination condition
only between phases, so simplification is driven step by step. ``RNG.setSeed`` reseeds
OMPL's process-wide seed generator (it logs an error once any RNG exists, but reseeds
anyway), so a seeded call is repeatable provided no other thread plans at the same
time, ``is_valid`` is deterministic, and the safety net does not fire. With
``seed=None`` the call takes whatever state OMPL's generator is in (not repeatable).
"""

from __future__ import annotations

import contextlib
import enum
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.motion.clearance import CertifiedChecker
from desk_tamp.motion.validity import (
    ValidityFn,
    check_resolution,
    first_invalid_state,
    frozen,
)
from desk_tamp.robot.ur5e import N_JOINTS, JointLimits, as_joint_vector

DEFAULT_MAX_SEARCH_CHECKS = 4000
"""RRTConnect's budget: validity checks before the search gives up. Measured on the
refinement of the 36 paper scenes (seed 0): solvable queries needed 257-3194 checks
(median 436); with 8,600 checks two queries stayed unsolved. An FCL check costs ~0.4 ms
of CPU, so the budget is ~1.6 s of CPU per hopeless query."""
DEFAULT_MAX_SIMPLIFY_CHECKS = 2000
"""Simplification's budget: no further simplification step starts after this many
validity checks were spent on it (measured on the same queries: median 931, max 5039
checks for all five rounds; most paths are short after the first two)."""
DEFAULT_TIME_LIMIT_S = 30.0
"""The wall-clock safety net (s): ~10x the budgets' CPU time, so it fires only on a
runaway validity check or a machine many times slower than this project's 2-core CI."""
# Before vertex reduction the OMPL path is subdivided to states this far apart (rad).
_SIMPLIFY_SPACING_RAD = 0.3
_SIMPLIFY_MAX_ROUNDS = 5
# RRTConnect's extension step (rad). OMPL's default, 0.2 x the space's extent (~5.8 rad
# for the UR5e), makes long, costly-to-check edges and meandering raw paths.
DEFAULT_RRT_RANGE_RAD = 1.0
_MAX_SEED = 2**32 - 2


class FreeMotionStatus(enum.Enum):
    """Outcome of :func:`plan_free_motion`."""

    SOLVED = "solved"
    """``path_rad`` runs from start to goal and passed the fine re-verification."""
    START_INVALID = "start_invalid"
    """The start violates the joint limits or the validity callable."""
    GOAL_INVALID = "goal_invalid"
    """The goal violates the joint limits or the validity callable."""
    NO_PATH = "no_path"
    """The planner stopped without a verified path (OMPL gave up, or its path failed the
    fine re-verification)."""
    BUDGET_EXHAUSTED = "budget_exhausted"
    """No path was found within ``max_search_checks`` validity checks."""
    TIMEOUT = "timeout"
    """No path was found before the ``time_limit_s`` safety net fired."""


@dataclass(frozen=True, eq=False)
class FreeMotionResult:
    """Result of :func:`plan_free_motion`.

    ``path_rad`` is a read-only ``(N, 6)`` array of joint waypoints (rad), start first and
    goal last, to be executed as straight joint-space segments; shape ``(0, 6)`` unless
    SOLVED. ``planning_time_s`` is the wall time of the whole call. ``straight_line`` is
    True when the direct segment was valid and OMPL was not run. ``search_checks`` and
    ``simplify_checks`` count the validity checks OMPL's search and the simplification
    made. ``cut_by_time_limit`` is True when the ``time_limit_s`` safety net stopped the
    search or the simplification (the result then depends on the machine's speed).
    """

    status: FreeMotionStatus
    path_rad: NDArray[np.float64]
    planning_time_s: float
    detail: str
    straight_line: bool = False
    search_checks: int = 0
    simplify_checks: int = 0
    cut_by_time_limit: bool = False

    @property
    def solved(self) -> bool:
        """Whether ``status`` is SOLVED."""
        return self.status is FreeMotionStatus.SOLVED


@dataclass
class _Budget:
    """The check counts of one call against its budgets, and whether the clock cut it.

    Mutable, local to one :func:`plan_free_motion` call.
    """

    search: int
    simplify: int
    deadline: float
    search_checks: int = 0
    simplify_checks: int = 0
    simplifying: bool = False
    search_cut_by_time: bool = False
    cut_by_time_limit: bool = False

    def count(self) -> None:
        """Count one validity check made by OMPL (search or simplification)."""
        if self.simplifying:
            self.simplify_checks += 1
        else:
            self.search_checks += 1

    def time_up(self) -> bool:
        """Whether the safety net's deadline has passed."""
        return time.perf_counter() >= self.deadline

    def search_done(self) -> bool:
        """OMPL's termination condition: the check budget is spent, or the clock cut it."""
        if self.search_checks >= self.search:
            return True
        if self.time_up():
            self.search_cut_by_time = self.cut_by_time_limit = True
            return True
        return False

    def simplify_open(self) -> bool:
        """Whether another simplification step may start."""
        if self.simplify_checks >= self.simplify:
            return False
        if self.time_up():
            self.cut_by_time_limit = True
            return False
        return True


@contextlib.contextmanager
def _ompl_log_level(level: object) -> Iterator[None]:
    """Set OMPL's (process-wide) log level for the duration of the block, then restore it."""
    from ompl import util as ou

    previous = ou.getLogLevel()
    ou.setLogLevel(level)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def _check_state(
    q: NDArray[np.float64], *, is_valid: ValidityFn, limits: JointLimits
) -> str | None:
    """Why ``q`` is not a valid start/goal, or None when it is."""
    if not limits.contains(q):
        return f"outside the joint position limits: {np.round(q, 4).tolist()}"
    if not is_valid(q.copy()):
        return f"rejected by the validity check: {np.round(q, 4).tolist()}"
    return None


def _validate_count(value: int, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(field, f"must be an integer >= 1, got {value!r}")
    return value


def _validate_args(time_limit_s: float, seed: int | None) -> None:
    if (
        isinstance(time_limit_s, bool)
        or not isinstance(time_limit_s, int | float)
        or not math.isfinite(time_limit_s)
        or time_limit_s <= 0.0
    ):
        raise InputError("time_limit_s", f"must be a positive number of seconds: {time_limit_s!r}")
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= _MAX_SEED
    ):
        raise InputError("seed", f"must be None or an integer in 0..{_MAX_SEED}, got {seed!r}")


def plan_free_motion(
    q_start: ArrayLike,
    q_goal: ArrayLike,
    *,
    is_valid: ValidityFn,
    limits: JointLimits,
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    seed: int | None = None,
    resolution_rad: float = 0.01,
    rrt_range_rad: float = DEFAULT_RRT_RANGE_RAD,
    checker: CertifiedChecker | None = None,
    max_search_checks: int = DEFAULT_MAX_SEARCH_CHECKS,
    max_simplify_checks: int = DEFAULT_MAX_SIMPLIFY_CHECKS,
) -> FreeMotionResult:
    """Plan a valid joint-space path from ``q_start`` to ``q_goal`` (both (6,), rad).

    ``is_valid(q_rad)`` is called on single joint vectors (fresh arrays, rad) and must
    return True for valid states; exceptions it raises propagate. ``limits`` bound the
    search space. ``max_search_checks`` and ``max_simplify_checks`` are the search's and
    the simplification's budgets in validity checks (they decide the result);
    ``time_limit_s`` (s) is the safety net over the whole call (the re-verification may
    overrun it by the cost of one fine pass over the path). ``seed`` (0..2**32-2) makes
    OMPL's sampling repeatable;
    ``resolution_rad`` is the largest joint-space step (Euclidean, rad) between checked
    states, both in OMPL and in the final re-verification; ``rrt_range_rad`` is
    RRTConnect's extension step (rad). ``checker`` (its ``is_valid`` the same criterion
    as ``is_valid``) replaces the dense checks of the straight line and of the
    re-verification by conservative advancement, at least as strict at ``resolution_rad``
    and much cheaper in free space; OMPL's own checks stay dense. See the module docstring.
    """
    t0 = time.perf_counter()
    qs = as_joint_vector(q_start, field="q_start")
    qg = as_joint_vector(q_goal, field="q_goal")
    resolution = check_resolution(resolution_rad)
    rrt_range = check_resolution(rrt_range_rad, field="rrt_range_rad")
    _validate_args(time_limit_s, seed)
    budget = _Budget(search=_validate_count(max_search_checks, "max_search_checks"),
                     simplify=_validate_count(max_simplify_checks, "max_simplify_checks"),
                     deadline=t0 + float(time_limit_s))

    def result(
        status: FreeMotionStatus,
        detail: str,
        path: ArrayLike | None = None,
        *,
        straight: bool = False,
    ) -> FreeMotionResult:
        array = frozen(np.empty((0, N_JOINTS)) if path is None else path, shape_tail=(N_JOINTS,))
        return FreeMotionResult(status, array, time.perf_counter() - t0, detail, straight,
                                search_checks=budget.search_checks,
                                simplify_checks=budget.simplify_checks,
                                cut_by_time_limit=budget.cut_by_time_limit)

    for q, status, name in (
        (qs, FreeMotionStatus.START_INVALID, "start"),
        (qg, FreeMotionStatus.GOAL_INVALID, "goal"),
    ):
        why = _check_state(q, is_valid=is_valid, limits=limits)
        if why is not None:
            return result(status, f"{name} {why}")

    def first_invalid(path: NDArray[np.float64]) -> NDArray[np.float64] | None:
        if checker is not None:
            return checker.first_invalid_state(path, resolution_rad=resolution)
        return first_invalid_state(path, is_valid=is_valid, resolution_rad=resolution)

    straight = np.stack([qs, qg])
    if first_invalid(straight) is None:
        length = float(np.linalg.norm(qg - qs))
        return result(
            FreeMotionStatus.SOLVED,
            f"straight joint-space segment valid ({length:.4f} rad)",
            straight,
            straight=True,
        )
    if budget.time_up():
        return result(FreeMotionStatus.TIMEOUT,
                      "time limit (safety net) spent on the straight-line check")

    raw, simplified, detail = _rrt_connect(
        qs, qg, is_valid=is_valid, limits=limits, budget=budget, seed=seed,
        resolution_rad=resolution, range_rad=rrt_range,
    )
    if raw is None:
        if budget.search_cut_by_time:
            status = FreeMotionStatus.TIMEOUT
        elif budget.search_checks >= budget.search:
            status = FreeMotionStatus.BUDGET_EXHAUSTED
        else:
            status = FreeMotionStatus.NO_PATH
        return result(status, detail)
    for candidate, what in ((simplified, "simplified"), (raw, "unsimplified")):
        if candidate is None:
            continue
        bad = first_invalid(candidate)
        if bad is None:
            return result(
                FreeMotionStatus.SOLVED,
                f"RRTConnect, {what} path of {len(candidate)} waypoints; {detail}",
                candidate,
            )
        detail += f"; {what} path fails re-verification at {np.round(bad, 4).tolist()}"
    return result(FreeMotionStatus.NO_PATH, detail)


def _rrt_connect(
    qs: NDArray[np.float64],
    qg: NDArray[np.float64],
    *,
    is_valid: ValidityFn,
    limits: JointLimits,
    budget: _Budget,
    seed: int | None,
    resolution_rad: float,
    range_rad: float,
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None, str]:
    """Run OMPL RRTConnect + simplification: (raw path, simplified path, detail).

    The raw path is None when no exact solution was found; errors raised by ``is_valid``
    stop the planner and are re-raised. ``budget`` counts the checks (and records a cut
    by the safety net).
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    errors: list[BaseException] = []

    def check(state: object) -> bool:
        budget.count()
        if errors:
            return False
        try:
            q = np.array(state[0:N_JOINTS], dtype=np.float64)  # type: ignore[index]
            return bool(is_valid(q))
        except Exception as exc:  # re-raised after OMPL returns
            errors.append(exc)
            return False

    with _ompl_log_level(ou.LOG_WARN):
        if seed is not None:
            # setSeed complains (harmlessly) once any RNG exists; it still reseeds.
            with _ompl_log_level(ou.LOG_NONE):
                ou.RNG.setSeed(seed + 1)  # OMPL rejects a zero seed
        space = ob.RealVectorStateSpace(N_JOINTS)
        bounds = ob.RealVectorBounds(N_JOINTS)
        for i in range(N_JOINTS):
            bounds.setLow(i, float(limits.position_min[i]))
            bounds.setHigh(i, float(limits.position_max[i]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(check)
        si.setStateValidityCheckingResolution(resolution_rad / space.getMaximumExtent())
        si.setup()
        start, goal = si.allocState(), si.allocState()
        for i in range(N_JOINTS):
            start[i] = float(qs[i])
            goal[i] = float(qg[i])
        setup = og.SimpleSetup(si)
        setup.setStartAndGoalStates(start, goal)
        planner = og.RRTConnect(si)
        planner.setRange(range_rad)
        setup.setPlanner(planner)
        planner_status = setup.solve(
            ob.PlannerTerminationCondition(lambda: bool(errors) or budget.search_done())
        )
        if errors:
            raise errors[0]
        if planner_status.getStatus() != ob.PlannerStatus.PlannerStatusType.EXACT_SOLUTION:
            why = (" (stopped by the time-limit safety net)" if budget.search_cut_by_time
                   else f" (budget: {budget.search} checks)"
                   if budget.search_checks >= budget.search else "")
            return None, None, (f"RRTConnect: {planner_status.asString()} after "
                                f"{budget.search_checks} state checks{why}")
        path = setup.getSolutionPath()
        raw = _path_array(path)
        budget.simplifying = True
        rounds = _simplify(og.PathSimplifier(si), path, budget=budget)
        if errors:
            raise errors[0]
        simplified = _path_array(path) if rounds else None
    detail = (f"RRTConnect {budget.search_checks} state checks, {len(raw)} waypoints "
              f"({_length(raw):.3f} rad)")
    if simplified is None:
        detail += ", not simplified"
    else:
        detail += (
            f", simplified in {rounds} steps ({budget.simplify_checks} checks) to "
            f"{len(simplified)} waypoints ({_length(simplified):.3f} rad)"
        )
    if budget.cut_by_time_limit:
        detail += "; simplification stopped by the time-limit safety net"
    return raw, simplified, detail


def _simplify(simplifier: object, path: object, *, budget: _Budget) -> int:
    """Shorten an OMPL path in place, in bounded steps; return the number of steps run.

    OMPL's all-in-one ``simplify`` checks its time limit only between phases (and its
    B-spline phase can be long), so it is driven here step by step: the path is first
    subdivided into states <= ``_SIMPLIFY_SPACING_RAD`` apart (more vertices give vertex
    reduction more shortcuts to try), then ``reduceVertices`` runs until it stops helping
    (at most ``_SIMPLIFY_MAX_ROUNDS`` rounds), then ``collapseCloseVertices``; each step
    starts only while the simplification budget lasts (``budget.simplify_open()``).
    """
    steps = 0
    if not budget.simplify_open():
        return steps
    length = path.length()  # type: ignore[attr-defined]
    path.interpolate(max(2, math.ceil(length / _SIMPLIFY_SPACING_RAD)))  # type: ignore[attr-defined]
    for _ in range(_SIMPLIFY_MAX_ROUNDS):
        if not budget.simplify_open():
            break
        steps += 1
        if not simplifier.reduceVertices(path):  # type: ignore[attr-defined]
            break
    if budget.simplify_open():
        steps += 1
        simplifier.collapseCloseVertices(path)  # type: ignore[attr-defined]
    return steps


def _path_array(path: object) -> NDArray[np.float64]:
    """The states of an OMPL ``PathGeometric`` as an (N, 6) array (rad)."""
    count = path.getStateCount()  # type: ignore[attr-defined]
    return np.array([path.getState(k)[0:N_JOINTS] for k in range(count)], dtype=np.float64)  # type: ignore[attr-defined]


def _length(path: NDArray[np.float64]) -> float:
    """Joint-space length of a waypoint path (rad, Euclidean)."""
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
