"""Closed-form inverse kinematics of the UR5e: all eight analytic branches.

The solution is the standard one for UR arms with standard DH parameters (K. P. Hawkins,
"Analytic Inverse Kinematics for the Universal Robots UR-5/UR-10 Arms", 2013): q1 from the
wrist-2 centre, q5 and q6 from the orientation, then the planar two-link problem for q2
and q3 (joints 2-4 are parallel) and q4 from what is left. Each of q1, q5 and q3 has two
roots, giving 2 x 2 x 2 = 8 branches; see :class:`IkBranch`. One change from the paper:
q5 is ``atan2(|s5|, c5)`` with both terms read off the orientation instead of
``acos`` of a position expression, which keeps full precision near the wrist singularity.

Inputs are ``T_base_tool0`` (or ``T_base_tcp`` for the ``*_tcp`` variants) as 4x4
homogeneous transforms in metres in the DH base frame of :mod:`desk_tamp.robot.ur5e`;
outputs are joint vectors in radians. Every returned solution is re-checked with the
forward kinematics to 1e-9 (metres for the position, unitless for rotation entries);
an input rotation that is orthonormal only to 1e-6 is first projected onto SO(3).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError
from desk_tamp.robot.ur5e import (
    DH_A_M,
    DH_ALPHA_RAD,
    DH_D_M,
    N_JOINTS,
    JointLimits,
    as_joint_vector,
    dh_transform,
    fk,
    tool0_to_tcp,
)

# |sin q5| below this is reported as a wrist singularity (status SINGULAR): q4 and q6 are
# then (nearly) not unique and Cartesian motion is ill-conditioned.
WRIST_SINGULAR_SIN_Q5 = 1e-6
# |sin q5| below this leaves q6 undetermined in floating point: it is held at its
# reference value (q_current's, or 0 for ik_all). Holding it costs at most ~2e-12 in FK.
_HOLD_Q6_SIN_Q5 = 1e-12
# acos/asin arguments this far beyond +-1 are rounding, not an unreachable target.
_ACOS_SLACK = 1e-9
# Tolerance of the forward-kinematics check of every solution.
_CHECK_TOL = 1e-9
_LIMIT_TOL_RAD = 1e-9
_TWO_PI = 2.0 * math.pi


class IkStatus(enum.Enum):
    """Outcome of an IK query."""

    SOLVED = "solved"
    """``q`` reaches the pose, within the joint limits, away from singularities."""
    SINGULAR = "singular"
    """``q`` reaches the pose but the wrist is (nearly) singular, |sin q5| < 1e-6: q4 and
    q6 are (nearly) not unique and Cartesian motion there is ill-conditioned. At the
    exact singularity q6 is held at the reference value. ``q`` is set."""
    OUT_OF_REACH = "out_of_reach"
    """No branch reaches the pose geometrically (too far, or too close to joint 1's axis)."""
    OUT_OF_LIMITS = "out_of_limits"
    """Some branch reaches the pose, but none within the joint limits."""
    NO_SOLUTION = "no_solution"
    """The analytic roots exist but none passes the forward-kinematics check."""


@dataclass(frozen=True)
class IkBranch:
    """Which root of each ``acos`` a solution took (+1 or -1 each).

    ``shoulder``: q1 = psi + shoulder * acos(d4 / r) + pi/2 (shoulder left/right);
    ``wrist``: the sign of q5 before wrapping (wrist up/down);
    ``elbow``: the sign of q3 (elbow up/down, relative to the shoulder branch).
    """

    shoulder: int
    wrist: int
    elbow: int

    @property
    def label(self) -> str:
        """A short name such as ``"shoulder+ wrist- elbow+"``."""
        sign = {1: "+", -1: "-"}
        return f"shoulder{sign[self.shoulder]} wrist{sign[self.wrist]} elbow{sign[self.elbow]}"


@dataclass(frozen=True, eq=False)
class IkResult:
    """Result of :func:`ik_closest`: a status, the joint vector (rad) if any, and why.

    ``q`` is a read-only length-6 array when ``status`` is SOLVED or SINGULAR and
    ``None`` otherwise; ``branch`` is the analytic branch ``q`` came from.
    """

    status: IkStatus
    q: NDArray[np.float64] | None
    detail: str
    branch: IkBranch | None = None

    @property
    def reached(self) -> bool:
        """Whether ``q`` reaches the target (SOLVED or SINGULAR)."""
        return self.q is not None


@dataclass(frozen=True, eq=False)
class _Analytic:
    """One analytic root: raw angles in (-pi, pi], its branch, and whether singular."""

    q_raw: NDArray[np.float64]
    branch: IkBranch
    singular: bool


def _as_transform(T: ArrayLike, *, field: str) -> NDArray[np.float64]:
    """Validate a 4x4 rigid transform (rotation orthonormal to 1e-6); return a clean copy."""
    M = np.asarray(T, dtype=np.float64)
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise InputError(field, f"expected a finite 4x4 homogeneous transform, got {M.shape}")
    R = M[:3, :3]
    if (
        not np.allclose(M[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9)
        or not np.allclose(R.T @ R, np.eye(3), atol=1e-6)
        or np.linalg.det(R) <= 0.0
    ):
        raise InputError(field, "rotation part must be orthonormal with det +1, last row 0 0 0 1")
    # Project the rotation onto SO(3) so rounding in the input cannot fail the FK check.
    U, _, Vt = np.linalg.svd(R)
    out = np.eye(4)
    out[:3, :3] = U @ Vt
    out[:3, 3] = M[:3, 3]
    return out


def _inv(T: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of a rigid 4x4 transform."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _dh(i: int, theta_rad: float) -> NDArray[np.float64]:
    return dh_transform(
        theta_rad=theta_rad, d_m=DH_D_M[i], a_m=DH_A_M[i], alpha_rad=DH_ALPHA_RAD[i]
    )


def _wrap_pi(angle_rad: float) -> float:
    """Wrap to (-pi, pi]."""
    return math.pi - (math.pi - angle_rad) % _TWO_PI


def _analytic(T06: NDArray[np.float64], *, q6_ref_rad: float) -> tuple[list[_Analytic], list[str]]:
    """All analytic roots for ``T_base_tool0`` and the reasons branches failed."""
    d4, d6 = DH_D_M[3], DH_D_M[5]
    a2, a3 = DH_A_M[1], DH_A_M[2]
    reasons: list[str] = []
    p06 = T06[:3, 3]
    p05 = p06 - d6 * T06[:3, 2]
    r = math.hypot(p05[0], p05[1])
    if r < d4 * (1.0 - _ACOS_SLACK):
        reasons.append(
            f"wrist-2 centre is {r:.4f} m from joint 1's axis, inside the {d4:.4f} m "
            "shoulder offset"
        )
        return [], reasons
    phi = math.acos(min(1.0, d4 / r))
    psi = math.atan2(p05[1], p05[0])
    x6, y6, z6 = T06[:3, 0], T06[:3, 1], T06[:3, 2]
    solutions: list[_Analytic] = []
    for shoulder in (1, -1):
        q1 = psi + shoulder * phi + math.pi / 2.0
        # u = (s1, -c1, 0) is joint 5's axis; in frame 6 it reads (-s5 c6, s5 s6, c5) up to
        # signs. Taking q5 = atan2(|s5|, c5) from all three components stays accurate
        # near the wrist singularity, where acos(c5) alone loses half the digits.
        u = np.array([math.sin(q1), -math.cos(q1), 0.0])
        a, b, c5 = float(u @ x6), float(u @ y6), float(u @ z6)
        s5_abs = math.hypot(a, b)
        for wrist in (1, -1):
            q5 = wrist * math.atan2(s5_abs, c5)
            singular = s5_abs < WRIST_SINGULAR_SIN_Q5
            q6 = q6_ref_rad if s5_abs < _HOLD_Q6_SIN_Q5 else math.atan2(-wrist * b, wrist * a)
            T14 = _inv(_dh(0, q1)) @ T06 @ _inv(_dh(4, q5) @ _dh(5, q6))
            # Joints 2-4 are parallel to z1: a planar two-link arm in frame 1's xy plane.
            p14x, p14y = T14[0, 3], T14[1, 3]
            p14xy = math.hypot(p14x, p14y)
            c3 = (p14xy**2 - a2**2 - a3**2) / (2.0 * a2 * a3)
            if abs(c3) > 1.0 + _ACOS_SLACK:
                reasons.append(
                    f"shoulder{'+' if shoulder > 0 else '-'} wrist{'+' if wrist > 0 else '-'}: "
                    f"wrist-1 centre {p14xy:.4f} m from the shoulder in the arm plane, the "
                    f"arm spans {abs(abs(a2) - abs(a3)):.4f}..{abs(a2) + abs(a3):.4f} m"
                )
                continue
            for elbow in (1, -1):
                q3 = elbow * math.acos(max(-1.0, min(1.0, c3)))
                q2 = math.atan2(p14y, p14x) - math.atan2(a3 * math.sin(q3), a2 + a3 * math.cos(q3))
                T34 = _inv(_dh(1, q2) @ _dh(2, q3)) @ T14
                q4 = math.atan2(T34[1, 0], T34[0, 0])
                q = np.array([_wrap_pi(v) for v in (q1, q2, q3, q4, q5, q6)])
                solutions.append(_Analytic(q, IkBranch(shoulder, wrist, elbow), singular))
    return solutions, reasons


def _fk_matches(q: NDArray[np.float64], T: NDArray[np.float64]) -> bool:
    """Whether ``fk(q)`` equals ``T`` entry by entry within ``_CHECK_TOL``."""
    return bool(np.max(np.abs(fk(q) - T)) <= _CHECK_TOL)


def _shift_into_limits(
    q_raw: NDArray[np.float64], *, q_ref: NDArray[np.float64], limits: JointLimits
) -> NDArray[np.float64] | None:
    """Per joint, the ``q_raw + 2 pi k`` nearest ``q_ref`` within limits; None if none fits."""
    lo = limits.position_min - _LIMIT_TOL_RAD
    hi = limits.position_max + _LIMIT_TOL_RAD
    k_min = np.ceil((lo - q_raw) / _TWO_PI)
    k_max = np.floor((hi - q_raw) / _TWO_PI)
    if np.any(k_min > k_max):
        return None
    k = np.clip(np.round((q_ref - q_raw) / _TWO_PI), k_min, k_max)
    q = np.clip(q_raw + _TWO_PI * k, limits.position_min, limits.position_max)
    q.setflags(write=False)
    return q


def _solve(
    T_base_tool0: ArrayLike, *, q_ref: NDArray[np.float64], limits: JointLimits | None
) -> tuple[list[tuple[NDArray[np.float64], _Analytic]], IkResult | None]:
    """Shifted, checked solutions, or a failure result explaining why there are none."""
    T = _as_transform(T_base_tool0, field="T_base_tool0")
    lim = JointLimits.ur5e_default() if limits is None else limits
    roots, reasons = _analytic(T, q6_ref_rad=float(q_ref[5]))
    if not roots:
        return [], IkResult(IkStatus.OUT_OF_REACH, None, "; ".join(reasons) or "unreachable")
    checked = [root for root in roots if _fk_matches(root.q_raw, T)]
    if not checked:
        detail = f"{len(roots)} analytic roots, none passes the forward-kinematics check"
        return [], IkResult(IkStatus.NO_SOLUTION, None, detail)
    shifted = []
    for root in checked:
        q = _shift_into_limits(root.q_raw, q_ref=q_ref, limits=lim)
        if q is not None:
            shifted.append((q, root))
    if not shifted:
        detail = f"{len(checked)} branches reach the pose, none within the joint limits"
        return [], IkResult(IkStatus.OUT_OF_LIMITS, None, detail)
    return shifted, None


def ik_all(
    T_base_tool0: ArrayLike, *, limits: JointLimits | None = None
) -> list[NDArray[np.float64]]:
    """Every IK solution (rad) of ``T_base_tool0`` (4x4, m) within ``limits``.

    Each angle is the representative ``angle + 2 pi k`` nearest zero inside the limits
    (defaults: :meth:`JointLimits.ur5e_default`). Up to 8 read-only arrays, in branch
    order shoulder+/-, wrist+/-, elbow+/-; empty when the pose is unreachable. Exactly at a
    wrist singularity q6 is set to 0. Use :func:`ik_closest` to learn *why* a list is empty.
    """
    solutions, _ = _solve(T_base_tool0, q_ref=np.zeros(N_JOINTS), limits=limits)
    return [q for q, _ in solutions]


def ik_closest(
    T_base_tool0: ArrayLike,
    q_current_rad: ArrayLike,
    *,
    limits: JointLimits | None = None,
    weights: ArrayLike | None = None,
) -> IkResult:
    """The IK solution of ``T_base_tool0`` (4x4, m) nearest ``q_current_rad`` (rad).

    Every branch's angles are shifted by multiples of 2 pi to the representative nearest
    ``q_current_rad`` within ``limits``; the branch minimising the weighted joint-space
    distance ``sqrt(sum(w_i * dq_i^2))`` wins (``weights`` default to ones). Near a wrist
    singularity the status is SINGULAR; exactly at it q6 is held at ``q_current_rad[5]``.
    """
    q_cur = as_joint_vector(q_current_rad, field="q_current_rad")
    w = np.ones(N_JOINTS) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (N_JOINTS,) or not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise InputError("weights", f"expected {N_JOINTS} finite non-negative numbers")
    solutions, failure = _solve(T_base_tool0, q_ref=q_cur, limits=limits)
    if failure is not None:
        return failure
    dists = [float(np.sqrt(np.sum(w * (q - q_cur) ** 2))) for q, _ in solutions]
    best = int(np.argmin(dists))
    q, root = solutions[best]
    detail = (
        f"{root.branch.label}: nearest of {len(solutions)} solutions within limits, "
        f"distance {dists[best]:.6f} rad"
    )
    if root.singular:
        detail = (
            f"wrist singular (|sin q5| = {abs(math.sin(q[4])):.1e}): q4 and q6 are not "
            "unique; " + detail
        )
        return IkResult(IkStatus.SINGULAR, q, detail, root.branch)
    return IkResult(IkStatus.SOLVED, q, detail, root.branch)


def _tcp_to_tool0(T_base_tcp: ArrayLike) -> NDArray[np.float64]:
    T = _as_transform(T_base_tcp, field="T_base_tcp")
    return T @ _inv(tool0_to_tcp())


def ik_all_tcp(
    T_base_tcp: ArrayLike, *, limits: JointLimits | None = None
) -> list[NDArray[np.float64]]:
    """:func:`ik_all` for a TCP target ``T_base_tcp`` (4x4, m)."""
    return ik_all(_tcp_to_tool0(T_base_tcp), limits=limits)


def ik_closest_tcp(
    T_base_tcp: ArrayLike,
    q_current_rad: ArrayLike,
    *,
    limits: JointLimits | None = None,
    weights: ArrayLike | None = None,
) -> IkResult:
    """:func:`ik_closest` for a TCP target ``T_base_tcp`` (4x4, m)."""
    return ik_closest(_tcp_to_tool0(T_base_tcp), q_current_rad, limits=limits, weights=weights)
