"""A triangle ruler pinched near one corner, hanging from the pinch, lowered corner first.

Ours (the paper only says "place it in the pen holder", and reports placement as the
triangles' main failure). Measured on the rulers study (``/work/tools/trace``, 12 traced
trials): after the push-grasp's lift a triangle is held by *one* finger pair (8 of the
10 lifted) and hangs from it like a pendulum, its centroid straight below the pinch;
with the grasp at the foot of the centroid (Algorithm 1) one of its long sides then
lies nearly horizontal at the bottom (150-180 mm, wider than the 84 mm cup), and pitching the hand
90° for the ruler placement swings it about the pinch (110° measured) onto the rim.

So for a triangle:

- **The pinch is put near a corner** of the side that overhangs the edge
  (:func:`pinch_shifts_m`): the pinching pair's centre ``PINCH_CORNER_GAP_M`` inside the
  corner along the edge, the other pair beyond the corner, off the triangle, so exactly
  one pair pinches, at a point the geometry gives. Of the two corners, the one whose
  hanging pose goes deepest into the cup comes first.
- **The hanging pose is predicted** from that point (:func:`predict_hang`): the plate,
  folded down about the pinched side as the lift turns it, pivots in the plane of the
  pinch pads until its centroid is straight below the pinch.
- **No pitch**: the hand keeps the lift's orientation (turned only about the vertical,
  which leaves the pendulum in balance) and lowers the hanging triangle corner first
  until the part below the rim is centred over the cup and fits it with
  ``RIM_SECTION_GAP_M`` to spare (:func:`hang_release_tcp`); then it opens.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.geometry import as_ccw, centroid, frozen_array
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, SketchStep
from desk_tamp.primitives.holder_place import (
    ENTRY_CLEARANCE_M,
    IN_CUP_CONTACTS,
    RIM_CLEARANCE_M,
    entry_floor_z_m,
    rim_z_m,
    withdraw_tcp_z_m,
)
from desk_tamp.primitives.push_grasp_poses import lowest_fingertip_z_m
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.scene.model import CUP_FLOOR_M, CUP_WALL_M, Scene, SceneObject

PINCH_CORNER_GAP_M = SOFT_GRIPPER.finger_radius_m
"""Along the edge, the pinching pair's centre lies this far inside the triangle's corner:
its 8 mm pad just on the plate, where a side slanted to the edge overhangs most; the
other pair, a pair pitch (30 mm) away, is then 22 mm beyond the corner, clear of it by
more than its radius. (12 mm: the slanted side of a 45° triangle overhung 0.7 mm at the
pad's centre and was not lifted, 0/5.)"""
MIN_PINCH_OVERHANG_M = 0.002
"""Somewhere under the pinching pair's pads (their 16 mm span along the edge) the plate
must reach at least this far beyond the edge; under the other pair's pads, not at all.
Measured (rulers study, traced grasps): a 30° triangle with 2.7 mm of overhang at the
corner under the pad, -0.9 mm on the pair's centre line, was pinched and lifted."""
RIM_SECTION_GAP_M = 0.010
"""At release the triangle's section at the rim and its corners below it stay this far
inside the cup wall: the predicted hang is uncertain by a few degrees (the pendulum
still swings by ±3-5° after the carry, measured) and by the pinch point (±4 mm)."""
FLOOR_GAP_M = 0.005
"""At release the lowest corner is at least this far above the cup floor."""
MIN_DEPTH_M = 0.020
"""Released with its lowest corner less than this below the rim, a hang is not used (the
read-back counts an object in the holder with its lowest point 10 mm below the rim)."""
DEPTH_STEP_M = 0.002
"""Release depths are searched down from the deepest in steps of this (m)."""
HAND_RIM_GAP_M = RIM_CLEARANCE_M
"""At release the lowest fingertip is at least this far above the rim (the shared holder
placement's gap)."""
ENTRY_M = ENTRY_CLEARANCE_M
"""The free motion over the holder ends with the lowest corner this far above the rim
(or above what already stands in the holder), as the shared holder placement's."""
DEEP_HANG_M = 0.030
"""Hangs released with their lowest corner at least this far below the rim are tried
before shallower ones, on any edge offered (then the edges in their order, deepest
first). Measured (rulers study, 30° triangle, table and book): released 36-38 mm deep it
stayed in the cup in every trial of seeds 0-8 that lifted it (13 of 13, with the
push of ``push_grasp_poses.CORNER_PAD_OVERHANG_M``); 22-24 mm deep it fell
out over the rim in 4 of 4."""
WITHDRAW_UP_M = 0.05
"""After the release the hand rises at least this far, straight up."""
MAX_FOLD_TWIST_RAD = math.radians(45.0)
"""A pinch whose fold axis (:attr:`Hang.fold_twist_rad`) lies further than this from the
pad line is used only after the others. Lifted at one corner, the plate turns about the
line through its two other corners, which stay on the surface until it hangs; of that
turn, the part about the pad line (cos) folds the plate into the plane of the pads, as
the hang assumes, the part about the closing direction (sin) turns it edge-on to the
pinching pads, which hold no torque about that axis (one round pad on each face). Beyond
45° the second is the larger. Measured (rulers study, traced lifts, seeds 0-2 and 6-8):
fold axes 8-21° from the pad line folded into the pads and hung (30° triangles, every
lift); 78° (45° triangle on a book, the far corner's pinch) turned edge-on, the pads'
contacts left it at ~70° roll 0.15 m up, 6 of 6."""


@dataclass(frozen=True)
class Hang:
    """A triangle hanging from one pinch, in the TCP frame (m).

    ``corners_tcp_m``: its three corners (3 x 3); ``pinch_tcp_m``: the pinch point;
    ``fold_twist_rad``: the angle (0 to pi/2) between the pad line (the TCP's x axis, along
    the edge) and the plate's fold axis as the lift raises the pinch, the line through the
    two corners farther from the pinch, which stay on the surface (see
    ``MAX_FOLD_TWIST_RAD``).
    """

    corners_tcp_m: NDArray[np.float64]
    pinch_tcp_m: NDArray[np.float64]
    fold_twist_rad: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "corners_tcp_m", frozen_array(self.corners_tcp_m))
        object.__setattr__(self, "pinch_tcp_m", frozen_array(self.pinch_tcp_m))


class NoHangCause(StrEnum):
    """Why a corner pinch gives no hang to lower into the holder."""

    NO_PAIR_PINCHES = "no pair pinches"
    """Neither finger pair finds ``MIN_PINCH_OVERHANG_M`` of plate beyond the edge."""
    BOTH_PAIRS_OVER = "both pairs over the plate"
    """Both pairs find the plate beyond the edge under their pads (the pinch is not
    one pair's)."""
    DOES_NOT_FIT = "does not fit the cup"
    """No release at least ``MIN_DEPTH_M`` deep fits the cup with the fingers above
    the rim."""


@dataclass(frozen=True)
class NoHang:
    """The answer of :func:`predict_hang` or :func:`hang_release_tcp` when there is no
    usable hang: why."""

    cause: NoHangCause

    @property
    def reason(self) -> str:
        """The cause in words."""
        if self.cause is NoHangCause.NO_PAIR_PINCHES:
            return (f"neither finger pair finds {MIN_PINCH_OVERHANG_M * 1000:.0f} mm of the "
                    "triangle beyond the edge to pinch")
        if self.cause is NoHangCause.BOTH_PAIRS_OVER:
            return "both finger pairs find the triangle beyond the edge (no one-pair pinch)"
        return (f"no release at least {MIN_DEPTH_M * 1000:.0f} mm deep fits the hanging "
                "triangle in the cup")


def pinch_shifts_m(footprint_xy_m: ArrayLike, *, edge_start_xy_m: ArrayLike,
                   edge_end_xy_m: ArrayLike, normal_xy: ArrayLike
                   ) -> list[tuple[float, float]]:
    """(grasp TCP shift, pinching pair's offset) along the edge (m, towards its end, from
    the foot of the footprint's centroid) that pinch the triangle near a corner with one
    pair, the other pair beyond the corner.

    The corners are the two ends of the triangle's side that faces the edge (its outward
    normal nearest ``normal_xy``); whether the other pair then really misses the overhang
    is checked once the push is known (:func:`predict_hang`).
    """
    tri = as_ccw(np.asarray(footprint_xy_m, dtype=np.float64))
    a, b = (np.asarray(v, dtype=np.float64) for v in (edge_start_xy_m, edge_end_xy_m))
    e = (b - a) / float(np.hypot(*(b - a)))
    n = np.asarray(normal_xy, dtype=np.float64)
    sides = [(k, (k + 1) % 3) for k in range(3)]

    def outward(side: tuple[int, int]) -> NDArray[np.float64]:
        d = tri[side[1]] - tri[side[0]]
        return np.array([d[1], -d[0]]) / float(np.hypot(*d))

    i, j = max(sides, key=lambda s: float(outward(s) @ n))
    along = tri @ e
    foot = float(centroid(tri) @ e)
    half_pitch = 0.5 * SOFT_GRIPPER.finger_pair_pitch_m
    shifts = []
    for k, other in ((i, j), (j, i)):
        sense = 1.0 if along[k] > along[other] else -1.0  # the corner's side along e
        pair = float(along[k]) - sense * PINCH_CORNER_GAP_M - foot
        shifts.append((pair + sense * half_pitch, pair))
    return shifts


def predict_hang(*, footprint_xy_m: ArrayLike, top_z_m: float, T_grasp: ArrayLike,
                 edge_xy_m: ArrayLike, normal_xy: ArrayLike) -> Hang | NoHang:
    """How the triangle (``footprint_xy_m`` as pinched, its top at ``top_z_m``) hangs after
    the lift from the finger pair of ``T_grasp`` that lies over it, or a :class:`NoHang`
    when neither or both pairs lie over it.

    A pair pinches when the plate reaches ``MIN_PINCH_OVERHANG_M`` beyond the edge line
    through ``edge_xy_m`` under its pads, the other must find none under its pads; the
    pinch point is the middle of the overhang on the pinching pair's centre line (the
    edge line where none).
    The plate turns down about the pinched side into the plane of the pads (the TCP's
    x-z plane), then pivots there until its centroid is below the pinch.
    """
    T = np.asarray(T_grasp, dtype=np.float64)
    tri = np.asarray(footprint_xy_m, dtype=np.float64)
    n = np.asarray(normal_xy, dtype=np.float64)
    x_axis = T[:2, 0] / float(np.hypot(*T[:2, 0]))
    half_pitch = 0.5 * SOFT_GRIPPER.finger_pair_pitch_m
    overhang = {}
    pad = SOFT_GRIPPER.finger_radius_m
    for sx in (-1.0, 1.0):
        pair_xy = T[:2, 3] + sx * half_pitch * x_axis
        edge_n = float((np.asarray(edge_xy_m, dtype=np.float64) - pair_xy) @ n)
        leads = [_leading_boundary_m(tri, pair_xy + d * x_axis, n)
                 for d in np.linspace(-pad, pad, 9)]
        reach = max((v for v in leads if v is not None), default=-math.inf)
        centre = _leading_boundary_m(tri, pair_xy, n)
        overhang[sx] = (reach - edge_n, pair_xy, edge_n,
                        -math.inf if centre is None else centre - edge_n)
    pinching = [sx for sx, o in overhang.items() if o[0] >= MIN_PINCH_OVERHANG_M]
    if not pinching:
        return NoHang(NoHangCause.NO_PAIR_PINCHES)
    if len(pinching) != 1 or overhang[-pinching[0]][0] > 0.0:
        return NoHang(NoHangCause.BOTH_PAIRS_OVER)
    _, pair_xy, edge_n, centre_overhang = overhang[pinching[0]]
    pinch_xy = pair_xy + (edge_n + 0.5 * max(centre_overhang, 0.0)) * n
    pinch = np.array([pinch_xy[0], pinch_xy[1], top_z_m])
    # Folded: along the TCP's x as on the table, inward (-n) to the TCP's z (down).
    rel = np.column_stack([(tri - pinch_xy) @ x_axis, (tri - pinch_xy) @ -n])
    g = centroid(tri) - pinch_xy
    g2 = np.array([float(g @ x_axis), float(g @ -n)])
    down_tcp = T[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    down2 = np.array([down_tcp[0], down_tcp[2]])
    beta = math.atan2(down2[1], down2[0]) - math.atan2(g2[1], g2[0])
    c, s = math.cos(beta), math.sin(beta)
    turned = rel @ np.array([[c, s], [-s, c]])
    pinch_tcp = T[:3, :3].T @ (pinch - T[:3, 3])
    corners = np.array([pinch_tcp + np.array([u, 0.0, w]) for u, w in turned])
    return Hang(corners_tcp_m=corners, pinch_tcp_m=pinch_tcp,
                fold_twist_rad=fold_twist_rad(tri, pinch_xy_m=pinch_xy, pad_line_xy=x_axis))


def fold_twist_rad(footprint_xy_m: ArrayLike, *, pinch_xy_m: ArrayLike,
                   pad_line_xy: ArrayLike) -> float:
    """Angle (rad, 0 to pi/2) between ``pad_line_xy`` and the line through the two corners of
    the triangle ``footprint_xy_m`` farther from ``pinch_xy_m`` (base frame, m): the axis the
    plate turns about while the pinch lifts it and those corners still rest on the surface."""
    tri = np.asarray(footprint_xy_m, dtype=np.float64)
    d = np.hypot(*(tri - np.asarray(pinch_xy_m, dtype=np.float64)).T)
    far = tri[np.argsort(d)[1:]]
    side = far[1] - far[0]
    e = np.asarray(pad_line_xy, dtype=np.float64)
    cos = abs(float(side @ e)) / (float(np.hypot(*side)) * float(np.hypot(*e)))
    return math.acos(min(1.0, cos))


def _leading_boundary_m(tri: NDArray[np.float64], point_xy: NDArray[np.float64],
                        n: NDArray[np.float64]) -> float | None:
    """Farthest reach (m, along ``n`` from ``point_xy``) of the triangle on the line
    through ``point_xy`` along ``n``; None if the line misses it."""
    u = np.array([-n[1], n[0]])
    rel = tri - point_xy
    hits = []
    for k in range(len(rel)):
        p, q = rel[k], rel[(k + 1) % len(rel)]
        tp, tq = float(p @ u), float(q @ u)
        if (tp <= 0.0 <= tq or tq <= 0.0 <= tp) and tp != tq:
            w = tp / (tp - tq)
            hits.append(float((p + w * (q - p)) @ n))
    return max(hits) if hits else None


def rotation_about_z(angle_rad: float) -> NDArray[np.float64]:
    """3 x 3 rotation about the base's vertical axis."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def hang_release_tcp(scene: Scene, hang: Hang, *, R_base_tcp: ArrayLike
                     ) -> tuple[NDArray[np.float64], float] | NoHang:
    """The release TCP pose (4 x 4) with orientation ``R_base_tcp`` for a hanging triangle,
    and how deep (m) its lowest corner is below the rim, or a :class:`NoHang`
    (``DOES_NOT_FIT``) if no depth of at least ``MIN_DEPTH_M`` fits.

    The deepest release (lowest corner ``FLOOR_GAP_M`` above the floor at most) with the
    part below the rim centred on the cup: its section at the rim and its corners below
    the rim within the inner wall less ``RIM_SECTION_GAP_M``; the lowest fingertip at
    least ``HAND_RIM_GAP_M`` above the rim.
    """
    R = np.asarray(R_base_tcp, dtype=np.float64)
    h = scene.holder
    centre = np.array([h.x_m, h.y_m])
    rim = rim_z_m(scene)
    floor = scene.table.top_z_m + CUP_FLOOR_M
    limit = h.radius_m - CUP_WALL_M - RIM_SECTION_GAP_M
    rel = hang.corners_tcp_m @ R.T
    depth = rim - floor - FLOOR_GAP_M
    while depth >= MIN_DEPTH_M:
        z_tcp = rim - depth - float(rel[:, 2].min())
        pts = rel + np.array([0.0, 0.0, z_tcp])
        below = [p[:2] for p in pts if p[2] < rim]
        section = []
        for k in range(3):
            p, q = pts[k], pts[(k + 1) % 3]
            if (p[2] - rim) * (q[2] - rim) < 0.0:
                w = (rim - p[2]) / (q[2] - p[2])
                section.append((p + w * (q - p))[:2])
        if len(section) == 2:
            offset = centre - 0.5 * (section[0] + section[1])
            fits = all(float(np.hypot(*(p + offset - centre))) <= limit for p in section + below)
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = (offset[0], offset[1], z_tcp)
            if fits and lowest_fingertip_z_m(T) >= rim + HAND_RIM_GAP_M:
                return T, depth
        depth -= DEPTH_STEP_M
    return NoHang(NoHangCause.DOES_NOT_FIT)


def hang_holder_steps(scene: Scene, obj: SceneObject, hang: Hang, *, R_base_tcp: ArrayLike
                      ) -> tuple[SketchStep, ...] | NoHang:
    """Steps that lower the hanging triangle ``obj`` into the holder and let it go, or the
    :class:`NoHang` of :func:`hang_release_tcp` when it does not fit.

    Free motion to the release pose raised until the lowest corner is ``ENTRY_M`` above
    the rim or the holder's contents; straight down; open; straight up by at least
    ``WITHDRAW_UP_M`` and until the fingers clear what the holder may then hold.
    """
    found = hang_release_tcp(scene, hang, R_base_tcp=R_base_tcp)
    if isinstance(found, NoHang):
        return found
    T_release, _ = found
    lowest = T_release[2, 3] + float((hang.corners_tcp_m @ T_release[:3, :3].T)[:, 2].min())
    T_above = T_release.copy()
    T_above[2, 3] += max(0.0, entry_floor_z_m(scene, obj) + ENTRY_M - lowest)
    T_up = T_release.copy()
    T_up[2, 3] = max(T_above[2, 3], T_release[2, 3] + WITHDRAW_UP_M,
                     withdraw_tcp_z_m(scene, obj, finger_drop_m=SOFT_GRIPPER.finger_radius_m))
    return (
        MoveTo(T_above, label="over the holder, the triangle hanging corner down"),
        MoveLinear(T_release, label="lower the hanging triangle into the cup",
                   allowed=IN_CUP_CONTACTS),
        Grip("open", label="release: the triangle drops into the cup"),
        MoveLinear(T_up, label="withdraw straight up", allowed=IN_CUP_CONTACTS),
    )
