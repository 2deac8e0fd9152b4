"""Time parameterization of joint-space paths with TOPP-RA, verified on dense samples.

:func:`time_parameterize` turns a waypoint path (``(N, 6)``, rad, straight joint-space
segments between waypoints, as the planners return it) into a rest-to-rest timed
segment under the UR5e joint limits scaled by a speed fraction ``f``:

1. The polyline is resampled every <= ``max_waypoint_spacing_rad`` and a cubic spline
   (``toppra.SplineInterpolator``, not-a-knot) is fitted through the samples against
   the cumulative joint distance ``s`` (rad). A spline through the sparse waypoints alone
   would swing far (up to ~1 rad) off the collision-checked polyline; through the
   resampled points it stays within ``path_tolerance_rad`` of it, which is measured.
2. TOPP-RA (seidel solver) finds the fastest ``s(t)`` under joint velocity limits
   ``f * velocity_max`` and acceleration limits ``f**2 * acceleration_max`` (so the
   speed fraction time-scales the motion: duration ~ 1/f), each times ``margin`` (< 1),
   on a grid built like ``toppra.interpolator.propose_gridpoints`` (vectorised; every
   interval <= 0.05 of ``s``, so the grid grows with path length, refined where the
   curvature is high, >= 100 points) and merged with the spline's knots.
3. The output follows the geometric path exactly, ``q(t) = path(s(t))``, with ``s``
   at constant path acceleration between grid points (toppra's ``ParametrizeConstAccel``
   interpretation, evaluated vectorised here). Joint velocity is continuous; joint
   acceleration is piecewise continuous (steps at grid points, as in a trapezoidal
   profile). toppra's default ``ParametrizeSpline`` refits a spline in time and was
   measured to exceed the acceleration limit by up to ~8 % between grid points.
4. toppra enforces limits only at grid points, so the result is checked against the
   *true* (speed-scaled, un-margined) limits on samples every ``dt_s / 4`` plus both
   sides of every grid point. On failure it is retried with a smaller margin and a
   finer grid; if that fails too, a typed failure is returned.

The stored samples are at a fixed step ``dt_s`` (the largest step <= the requested one
that divides the duration), first at t = 0 and last at t = duration, with zero velocity
at both ends.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.motion.validity import as_path, densify_path, frozen
from desk_tamp.robot.ur5e import N_JOINTS, JointLimits

_MIN_LENGTH_RAD = 1e-9
_GRID_SEG_S = 0.05  # propose_gridpoints' max segment length, in s (rad), first attempt
_GRID_ERR = 1e-3
_MIN_GRID = 100
_REL_TOL = 1e-9


class TimingStatus(enum.Enum):
    """Outcome of :func:`time_parameterize`."""

    OK = "ok"
    """``segment`` is set and verified against the limits on dense samples."""
    TOPPRA_FAILED = "toppra_failed"
    """TOPP-RA found no parameterization (uncontrollable, or numerical failure)."""
    LIMITS_VIOLATED = "limits_violated"
    """Every attempt exceeded a position, velocity or acceleration limit somewhere."""
    PATH_DEVIATION = "path_deviation"
    """The spline could not be kept within ``path_tolerance_rad`` of the polyline."""


@dataclass(frozen=True, eq=False)
class TimedSegment:
    """A rest-to-rest timed joint trajectory sampled at a fixed step.

    ``t_s`` (N,) s from 0; ``q_rad``, ``qd_rad_s``, ``qdd_rad_s2`` (N, 6) in rad, rad/s,
    rad/s^2; all read-only. ``dt_s`` is the sample step (0 for a single sample),
    ``duration_s`` the last time, ``timing_time_s`` the compute time of the call.
    ``peak_velocity_ratio`` and ``peak_acceleration_ratio`` are the largest
    ``|qd| / (f velocity_max)`` and ``|qdd| / (f**2 acceleration_max)`` found by the
    dense verification; ``max_path_deviation_rad`` is how far (Euclidean, rad) the
    traversed path comes from the input polyline (an upper bound, measured densely).
    """

    t_s: NDArray[np.float64]
    q_rad: NDArray[np.float64]
    qd_rad_s: NDArray[np.float64]
    qdd_rad_s2: NDArray[np.float64]
    dt_s: float
    duration_s: float
    timing_time_s: float
    speed_fraction: float
    peak_velocity_ratio: float
    peak_acceleration_ratio: float
    max_path_deviation_rad: float


@dataclass(frozen=True, eq=False)
class TimeProfile:
    """The continuous result ``q(t) = path(s(t))``: evaluate it at any times.

    ``t_grid_s``, ``s_grid``, ``sd_grid`` (read-only) are the TOPP-RA grid times (s),
    path positions (rad of joint distance) and path speeds (1/s); ``u_grid`` the constant
    path acceleration on each interval (1/s^2). ``path`` is the geometric spline.
    """

    path: object
    t_grid_s: NDArray[np.float64]
    s_grid: NDArray[np.float64]
    sd_grid: NDArray[np.float64]
    u_grid: NDArray[np.float64]

    @property
    def duration_s(self) -> float:
        """The trajectory's duration (s)."""
        return float(self.t_grid_s[-1])

    def evaluate(self, t_s: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """``(q_rad, qd_rad_s, qdd_rad_s2)``, each (M, 6), at times ``t_s`` (M,), clipped."""
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=np.float64)), 0.0, self.duration_s)
        n = len(self.u_grid)
        idx = np.clip(np.searchsorted(self.t_grid_s, t, side="right") - 1, 0, n - 1)
        tau = t - self.t_grid_s[idx]
        u = self.u_grid[idx]
        sd0, sd1 = self.sd_grid[idx], self.sd_grid[idx + 1]
        sd = np.clip(sd0 + u * tau, np.minimum(sd0, sd1), np.maximum(sd0, sd1))
        s = np.clip(self.s_grid[idx] + sd0 * tau + 0.5 * u * tau**2,
                    self.s_grid[idx], self.s_grid[idx + 1])
        return self._joint(s, sd, u)

    def _joint(self, s: NDArray, sd: NDArray, u: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        path = self.path
        dq = path(s, 1)  # type: ignore[operator]
        q = path(s)  # type: ignore[operator]
        qd = dq * sd[:, None]
        qdd = path(s, 2) * (sd**2)[:, None] + dq * u[:, None]  # type: ignore[operator]
        return q, qd, qdd

    def grid_accelerations(self) -> NDArray[np.float64]:
        """Joint accelerations (2N, 6) on both sides of every interior grid point and ends."""
        s, sd = self.s_grid, self.sd_grid
        left_u = np.concatenate([self.u_grid[:1], self.u_grid])
        right_u = np.concatenate([self.u_grid, self.u_grid[-1:]])
        _, _, left = self._joint(s, sd, left_u)
        _, _, right = self._joint(s, sd, right_u)
        return np.concatenate([left, right])


@dataclass(frozen=True, eq=False)
class TimingResult:
    """Result of :func:`time_parameterize`: status, segment and profile when OK, and why."""

    status: TimingStatus
    segment: TimedSegment | None
    profile: TimeProfile | None
    detail: str
    attempts: int

    @property
    def ok(self) -> bool:
        """Whether ``status`` is OK."""
        return self.status is TimingStatus.OK


def _positive(value: float, field: str, *, at_most: float | None = None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v) or v <= 0.0 or (at_most is not None and v > at_most):
        bound = f" and at most {at_most}" if at_most is not None else ""
        raise InputError(field, f"must be a finite number above 0{bound}, got {value!r}")
    return v


def time_parameterize(
    waypoints_rad: ArrayLike,
    *,
    limits: JointLimits,
    speed_fraction: float = 1.0,
    dt_s: float = 0.002,
    margin: float = 0.95,
    max_waypoint_spacing_rad: float = 0.05,
    path_tolerance_rad: float = 0.005,
    max_attempts: int = 3,
) -> TimingResult:
    """Time-parameterize a joint path (``(N, 6)`` waypoints, rad) rest to rest.

    ``limits`` are the true joint limits; velocities are held to ``speed_fraction *
    velocity_max`` and accelerations to ``speed_fraction**2 * acceleration_max``
    (0 < speed_fraction <= 1). ``margin`` (0 < margin <= 1) shrinks what toppra is given;
    ``dt_s`` is the output sample step (s); ``max_waypoint_spacing_rad`` the resampling
    step of the polyline before the spline fit and ``path_tolerance_rad`` how far the
    spline may leave it (both rad). Up to ``max_attempts`` tries, each with a smaller
    margin, a finer grid and (after a deviation failure) finer resampling. A single
    waypoint or a zero-length path gives a zero-duration, single-sample segment.
    Waypoints outside the position limits raise :class:`~desk_tamp.errors.InputError`.
    """
    t0 = time.perf_counter()
    path = as_path(waypoints_rad)
    f = _positive(speed_fraction, "speed_fraction", at_most=1.0)
    dt = _positive(dt_s, "dt_s")
    margin_ = _positive(margin, "margin", at_most=1.0)
    spacing = _positive(max_waypoint_spacing_rad, "max_waypoint_spacing_rad")
    tol = _positive(path_tolerance_rad, "path_tolerance_rad")
    if isinstance(max_attempts, bool) or not isinstance(max_attempts, int) or max_attempts < 1:
        raise InputError("max_attempts", f"must be an integer >= 1, got {max_attempts!r}")
    outside = ~np.all((path >= limits.position_min - 1e-9) & (path <= limits.position_max + 1e-9),
                      axis=1)
    if np.any(outside):
        k = int(np.argmax(outside))
        raise InputError("waypoints_rad", f"waypoint {k} is outside the joint position limits")

    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 0.0])
    path = path[keep]
    if len(path) == 1 or _polyline_length(path) < _MIN_LENGTH_RAD:
        segment = _single_sample(path[0], f=f, t0=t0)
        return TimingResult(TimingStatus.OK, segment, None, "zero-length path", 1)

    vmax, amax = f * limits.velocity_max, f * f * limits.acceleration_max
    details: list[str] = []
    status = TimingStatus.TOPPRA_FAILED
    for attempt in range(max_attempts):
        spline, knots, deviation = _fit_spline(path, spacing=spacing)
        if deviation > tol:
            status = TimingStatus.PATH_DEVIATION
            details.append(f"try {attempt + 1}: spline {deviation:.4f} rad off the polyline")
            spacing /= 2.0
            continue
        scale = margin_ * (1.0 - 0.05 * attempt)
        profile, why = _toppra(spline, knots, vmax=vmax * scale, amax=amax * scale,
                               grid_seg=_GRID_SEG_S / 2**attempt, knot_split=2 ** (attempt + 1))
        if profile is None:
            status = TimingStatus.TOPPRA_FAILED
            details.append(f"try {attempt + 1}: {why}")
            continue
        why, peaks = _verify(profile, limits=limits, vmax=vmax, amax=amax, dt_verify=dt / 4.0)
        if why is not None:
            status = TimingStatus.LIMITS_VIOLATED
            details.append(f"try {attempt + 1} (margin {scale:.3f}): {why}")
            continue
        segment = _sample(profile, dt=dt, f=f, peaks=peaks, deviation=deviation, t0=t0)
        detail = (
            f"{len(path)} waypoints, {knots[-1]:.3f} rad, {len(profile.s_grid)} grid points, "
            f"{segment.duration_s:.3f} s; peaks {segment.peak_velocity_ratio:.3f} v, "
            f"{segment.peak_acceleration_ratio:.3f} a; try {attempt + 1}"
        )
        return TimingResult(TimingStatus.OK, segment, profile, detail, attempt + 1)
    return TimingResult(status, None, None, "; ".join(details), max_attempts)


def _polyline_length(path: NDArray[np.float64]) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def _single_sample(q: NDArray[np.float64], *, f: float, t0: float) -> TimedSegment:
    zeros = np.zeros((1, N_JOINTS))
    return TimedSegment(
        frozen([0.0]), frozen(q[None, :]), frozen(zeros), frozen(zeros), 0.0, 0.0,
        time.perf_counter() - t0, f, 0.0, 0.0, 0.0,
    )


def _fit_spline(
    path: NDArray[np.float64], *, spacing: float
) -> tuple[object, NDArray[np.float64], float]:
    """Spline through the resampled polyline: (spline, knot s values, max deviation rad)."""
    import toppra as ta

    dense = densify_path(path, max_step_rad=spacing)
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    spline = ta.SplineInterpolator(knots, dense)
    # Consecutive resampled points lie on one polyline segment, so the distance to the
    # chord between them bounds the distance to the polyline from above.
    fractions = np.linspace(0.0, 1.0, 17)[1:-1]
    a, b = dense[:-1], dense[1:]
    s = knots[:-1, None] + fractions[None, :] * np.diff(knots)[:, None]
    q = spline(s.ravel()).reshape(len(a), len(fractions), N_JOINTS)
    ab = b - a
    w = np.clip(np.einsum("kfj,kj->kf", q - a[:, None], ab) / np.sum(ab * ab, axis=1)[:, None],
                0.0, 1.0)
    nearest = a[:, None] + w[..., None] * ab[:, None]
    deviation = float(np.max(np.linalg.norm(q - nearest, axis=2)))
    return spline, knots, deviation


def _gridpoints(
    spline: object, knots: NDArray[np.float64], *, grid_seg: float, knot_split: int
) -> NDArray[np.float64]:
    """TOPP-RA grid on ``s``: the spline's knots, refined like toppra's propose_gridpoints.

    Every knot interval is split into ``knot_split`` equal parts (the spline's curvature
    has kinks at the knots, and a kink inside a grid interval is where limits slip between
    grid points); then, as in ``toppra.interpolator.propose_gridpoints`` but vectorised,
    intervals longer than ``grid_seg`` or with ``0.5 |q''| ds^2 > 1e-3`` are halved
    until none is, and the grid is doubled until it has >= 100 points. Unlike toppra,
    ``|q''|`` is the largest of its values at both ends and the middle: a sharp corner's
    curvature changes sign across an interval and looks small at the midpoint.
    """
    parts = np.arange(knot_split, dtype=np.float64) / knot_split
    grid = np.append((knots[:-1, None] + parts[None, :] * np.diff(knots)[:, None]).ravel(),
                     knots[-1])
    for _ in range(30):
        ds = np.diff(grid)
        mid = grid[:-1] + 0.5 * ds
        curv_mid = np.max(np.abs(spline(mid, 2)), axis=1)  # type: ignore[operator]
        curv_ends = np.max(np.abs(spline(grid, 2)), axis=1)  # type: ignore[operator]
        curv = np.maximum(curv_mid, np.maximum(curv_ends[:-1], curv_ends[1:]))
        split = (ds > grid_seg) | (0.5 * curv * ds**2 > _GRID_ERR)
        if not np.any(split):
            break
        grid = np.sort(np.concatenate([grid, mid[split]]))
    while len(grid) < _MIN_GRID:
        grid = np.sort(np.concatenate([grid, grid[:-1] + 0.5 * np.diff(grid)]))
    return grid


def _toppra(
    spline: object, knots: NDArray[np.float64], *, vmax: NDArray, amax: NDArray,
    grid_seg: float, knot_split: int,
) -> tuple[TimeProfile | None, str]:
    """Run TOPP-RA on ``spline`` over :func:`_gridpoints`; return the profile or None, why."""
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    grid = _gridpoints(spline, knots, grid_seg=grid_seg, knot_split=knot_split)
    instance = algo.TOPPRA(
        [constraint.JointVelocityConstraint(vmax), constraint.JointAccelerationConstraint(amax)],
        spline, gridpoints=grid, solver_wrapper="seidel", parametrizer="ParametrizeConstAccel",
    )
    instance.compute_parameterization(0.0, 0.0)
    data = instance.problem_data
    if data.return_code != algo.ParameterizationReturnCode.Ok or data.sd_vec is None:
        return None, f"TOPP-RA: {data.return_code.value}"
    s = np.asarray(data.gridpoints, dtype=np.float64)
    sd = np.maximum(np.asarray(data.sd_vec, dtype=np.float64), 0.0)
    sd[0] = sd[-1] = 0.0
    ds = np.diff(s)
    speed_sum = sd[:-1] + sd[1:]
    if np.any(speed_sum <= 1e-12):
        return None, "TOPP-RA: path speed vanishes inside the path"
    t_grid = np.concatenate([[0.0], np.cumsum(2.0 * ds / speed_sum)])
    u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    profile = TimeProfile(spline, frozen(t_grid), frozen(s), frozen(sd), frozen(u))
    return profile, f"{len(s)} grid points over {knots[-1]:.3f} rad"


def _verify(
    profile: TimeProfile, *, limits: JointLimits, vmax: NDArray, amax: NDArray, dt_verify: float
) -> tuple[str | None, tuple[float, float]]:
    """Check the limits every ``dt_verify`` s and at grid points: (why or None, peaks).

    ``peaks`` are the largest velocity and acceleration ratios to ``vmax`` and ``amax``.
    """
    n = max(2, math.ceil(profile.duration_s / dt_verify) + 1)
    t = np.union1d(np.linspace(0.0, profile.duration_s, n), profile.t_grid_s)
    q, qd, qdd = profile.evaluate(t)
    qdd = np.concatenate([qdd, profile.grid_accelerations()])
    v_ratio = float(np.max(np.abs(qd) / vmax))
    a_ratio = float(np.max(np.abs(qdd) / amax))
    lo, hi = limits.position_min - 1e-9, limits.position_max + 1e-9
    why = None
    if np.any(q < lo) or np.any(q > hi):
        why = "position limit exceeded"
    elif v_ratio > 1.0 + _REL_TOL:
        why = f"velocity at {v_ratio:.4f} of the limit"
    elif a_ratio > 1.0 + _REL_TOL:
        why = f"acceleration at {a_ratio:.4f} of the limit"
    return why, (v_ratio, a_ratio)


def _sample(
    profile: TimeProfile, *, dt: float, f: float, peaks: tuple[float, float],
    deviation: float, t0: float,
) -> TimedSegment:
    """Sample ``profile`` at a fixed step <= ``dt`` and package it as a TimedSegment."""
    duration = profile.duration_s
    n = max(1, math.ceil(duration / dt - 1e-9))
    t = np.linspace(0.0, duration, n + 1)
    q, qd, qdd = profile.evaluate(t)
    qd[0] = qd[-1] = 0.0
    return TimedSegment(
        frozen(t), frozen(q), frozen(qd), frozen(qdd), duration / n, duration,
        time.perf_counter() - t0, f, peaks[0], peaks[1], deviation,
    )
