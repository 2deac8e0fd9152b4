"""The paper's Algorithm 1 (push–grasp pose generation) as pure planar and pose geometry.

Input: a ruler's footprint (a straight ruler's 4 corners or a triangle's 3), its yaw and
underside height, and one edge of the supporting surface S (the table top or the book it
lies on). Output: :class:`PushGraspPoses`: the grasp position ``p_g`` (foot of the
perpendicular from the ruler's position to the edge), the push position ``p_p`` (centre
of the MinRect long edge farther from ``p_g``, moved out by 10 % of the ruler's width),
and the TCP poses ``P_push^s``, ``P_push^e``, ``P_grasp`` and the lift, all ``T_base_tcp``
(4×4, base frame, m). Nothing here knows about scenes, plans or robots' joints.

Conventions and the choices the paper leaves open:

- The ruler's *position* is its footprint's area centroid (a perception pipeline's mask
  centroid); for a straight ruler it is its centre, for a triangle it lies nearer the
  right angle, which keeps the grasp line where the pushed triangle actually overhangs.
- ``CreatePose(p, z, θ)`` is a top-down TCP with its x axis along θ, so the fingers close
  across the ruler (``top_down`` takes the closing direction, θ − 90°).
- The soft fingers push *open* (splayed by Hmax = 33 mm): the paper's fingertip offset
  (0, ∓0.0473, +0.0085) m is where the splayed rear fingertip sits relative to the TCP,
  15 mm + 33 mm ≈ 47 mm to the side and ≈ 8.5 mm above the TCP plane; our finger model
  gives (0, ∓0.0480, 0.0068 above) (:func:`splayed_fingertip_tcp_m`), used for the pose.
  That fingertip, not the TCP, is put at the push position, so the TCP (the hand) is over
  the ruler and travels 47 mm ahead of the contact.
- Deviation (measured in physics, C331): the paper puts the fingertip *on* p_p at the
  ruler's underside height. Our fingertip is a 16 mm disc: with its centre on p_p (only
  2.5 mm behind a 25 mm ruler) it landed on the ruler, pressed it (slide -6.9 mm, 2.9 N)
  and dragged the ruler *and the book* 8 mm, so the grasp missed. Now the tip's front rim
  is on p_p (centre one finger radius behind) and its lowest rim ``PUSH_TIP_CLEARANCE_M``
  above S: it meets the ruler's 2 mm side, and neither presses nor drags S.
- Deviation: the grasp TCP is ``GRASP_EDGE_OFFSET_M`` (2 mm) inward of p_g, and the push
  leaves the centroid ``CENTROID_BACKSET_M`` (3 mm) inside the edge (more overhang);
  both measured (see the constants). The lifted ruler hangs from the pinch at its edge
  (rotated ~95-100° about its long axis): the fingers' contacts lie on a line along the
  edge, which resists no rotation about it.
- Deviation (triangles, measured C312): Algorithm 1's push from the MinRect long-edge
  centre meets a triangle off its centroid's line (30 mm beside it), and the pushed
  triangle turned 14° -> 58° until the fingertip slid off. A triangle is pushed by the
  *straight* ("relax") rear fingertip pair, 30 mm apart along the TCP's x, laid along
  the triangle edge that the line through its centroid meets and centred on that line
  (both rims 10 % of the width from that edge), rolled θp like the rulers' push.
  Measured: it now keeps its yaw (14° -> 11-15°), but it still does not reach the
  edge: the pushed triangle (a zero-margin convex mesh) is pressed up to 2.6 mm into
  the table top and the tips ride over it (see the lead's notes; not fixed here).
- The push roll θp lowers the rear (pushing) side so the front fingertip clears the
  ruler; the grasp roll θg lowers the outer side, the other way, so the outer fingers go
  under the overhang, below the surface top, while the inner ones stay on top.
- ``P_push^e`` keeps ``P_push^s``'s orientation and is reached by pushing straight
  towards the edge (along its outward normal) until the ruler overhangs it, rather than
  by moving the TCP literally onto ``P_g``: the ruler ends where the overhang says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.errors import InputError, PrimitiveError
from desk_tamp.geometry import (
    Polygon,
    as_ccw,
    centroid,
    contains_point,
    frozen_array,
    point_segment_distance,
    wrap_angle,
)
from desk_tamp.primitives.base import rotate_about_tcp_axis, top_down, translated
from desk_tamp.robot.gripper import SOFT_GRIPPER
from desk_tamp.symbolic.push_paths import PUSH_OVERHANG_M

FINGERTIP_LATERAL_M = 0.0473
"""The paper's push fingertip offset along the TCP's y axis (0.0473 m)."""
FINGERTIP_RISE_M = 0.0085
"""The paper's push fingertip offset along z: the splayed tip is this far above the TCP."""
PUSH_TIP_CLEARANCE_M = 0.001
"""Ours: the pushing fingertip's lowest rim is this far above S, so it meets the 2 mm
ruler's side instead of landing on it, and does not drag S (a book) along."""
GRASP_EDGE_OFFSET_M = -0.002
"""Ours: the grasp TCP sits this far outward of the foot point p_g along the edge normal
(negative: inward, over S). Measured on C331/C421 (rollouts, seed 0): -4..0 mm lift the
ruler; -2 mm is the middle of that window."""
GRASP_TCP_DROP_M = 0.003
"""The grasp TCP sits this far below the surface top (ours): the outer fingers get under."""
CENTROID_BACKSET_M = 0.003
"""Ours: the pushed ruler's centroid stays this far inside the edge so it cannot tip off.
Was 5 mm: a 25 mm ruler then overhung 7.5 mm, too little for the closing outer fingers
to pinch it (measured: not lifted); at 3 mm it overhangs 9.5 mm and is lifted."""
CORNER_PAD_OVERHANG_M = 0.0025
"""Ours: a triangle pinched near a corner is pushed until the plate overhangs the edge at
most this far anywhere under the pinching pair's pads (their 16 mm span along the edge),
besides at most ``PUSH_OVERHANG_M`` on their centre line. A side slanted to the edge
overhangs most at the corner, under the pad's side, where the round outer fingertip,
closing inward, meets it above the plate and presses it down instead of pinching it.
Measured (rulers study, 30° and 45° triangles, 12 traced grasps): lifted with 2.7-5.2 mm
of overhang under the pads after the push, not lifted with 6.8-8.7 mm nor with 2.1 mm;
the push ends on average 1.8 mm beyond its plan (-2.5 to +3.7 mm), so the plan aims
below the middle of the lifting window. Rulers study, 30° triangle, seeds 0-5: 10/12 in
the holder with 2.5 mm, 7/12 with 3 mm, 1/12 with 2 mm (all lifted, then the hang
predicted from so small an overhang missed the cup)."""
PUSH_TURN_RAD_PER_M = math.radians(0.12) / 0.001
"""Ours: a triangle pushed over an edge turns about its most advanced point, the rest of
the plate lagging, by this much (rad) per metre that point ends beyond the edge: the
part over the edge has lost its support friction, the part still on the surface has
not. Measured (rulers study, 45° triangle on a book, seed 0, traced): the right-angle
corner pushed 22.5 mm over the edge, the plate turned 2.7° (0.120°/mm), and the 45° corner
147 mm behind it along the edge stopped 7.3 mm short of its plan, where the pinch found
no plate; planned with this turn, the corner 28.9 mm over, it turned 3.4° (0.118°/mm).
A corner pinched at the plate's leading point (the 30° triangles) is not moved by it."""
OUTER_FINGER_GAP_M = 0.002
"""Ours: a triangle's leading side stops this far short of the outer fingers' inner faces
under their span, so they come down beyond it (its slanted side otherwise reaches under
them and they land on it)."""
FLOOR_CLEARANCE_M = 0.001
"""Gap kept between the lowest fingertip and the floor below a book edge at the grasp."""
PUSH_DIRECTION_LIMIT_DEG = 45.0
"""PushDirection: edges within this angle of the ruler's long side are pushed against."""


@dataclass(frozen=True)
class PushGraspParams:
    """Algorithm 1's parameters (rad, m, fraction), defaults the paper's code's.

    ``push_roll_rad`` θp, roll of the push pose (7.5°); ``grasp_roll_rad`` θg, roll of the
    grasp pose the other way (10°); ``push_extension_fraction``: the push position lies
    this fraction of the ruler's width outside its far long edge (10 %); ``lift_m``: lift
    after the grasp (0.25 m); ``carry_speed_fraction``: speed scaling while the pinched
    ruler is carried (the original's MoveIt velocity scaling, 0.5; accelerations then
    scale by 0.25): a ruler pinched at its edge pivots in the fingers, and at full speed
    a pinched triangle swung out of them (measured; held at 0.5).
    """

    push_roll_rad: float = math.radians(7.5)
    grasp_roll_rad: float = math.radians(10.0)
    push_extension_fraction: float = 0.10
    lift_m: float = 0.25
    carry_speed_fraction: float = 0.5

    def __post_init__(self) -> None:
        for name in ("push_roll_rad", "grasp_roll_rad"):
            value = getattr(self, name)
            if not 0.0 <= value < math.pi / 4:
                raise InputError(f"PushGraspParams.{name}", f"{value}; valid: 0 to pi/4 rad")
        if not 0.0 <= self.push_extension_fraction <= 1.0:
            raise InputError("PushGraspParams.push_extension_fraction",
                             f"{self.push_extension_fraction}; valid: 0 to 1")
        if not self.lift_m > 0.0:
            raise InputError("PushGraspParams.lift_m", f"{self.lift_m}; valid: > 0")
        if not 0.0 < self.carry_speed_fraction <= 1.0:
            raise InputError("PushGraspParams.carry_speed_fraction",
                             f"{self.carry_speed_fraction}; valid: 0 < f <= 1")


@dataclass(frozen=True)
class MinRect:
    """A minimum-area rectangle of a point set (base frame, m, rad).

    ``long_yaw_rad`` is the direction of its long side; ``length_m`` ≥ ``width_m``.
    """

    centre_xy_m: NDArray[np.float64]
    long_yaw_rad: float
    length_m: float
    width_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_xy_m", frozen_array(self.centre_xy_m))

    @property
    def long_axis(self) -> NDArray[np.float64]:
        """Unit vector along the long side."""
        return np.array([math.cos(self.long_yaw_rad), math.sin(self.long_yaw_rad)])

    @property
    def long_edge_centres_m(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """EdgeCenters: the midpoints of the two long sides (m)."""
        normal = np.array([-math.sin(self.long_yaw_rad), math.cos(self.long_yaw_rad)])
        half = 0.5 * self.width_m * normal
        return self.centre_xy_m - half, self.centre_xy_m + half


@dataclass(frozen=True)
class PushGraspPoses:
    """Algorithm 1's output for one edge of the surface (base frame, m, rad).

    ``p_g_xy_m`` is on the edge ``edge_index`` of the surface polygon; ``p_p_xy_m`` is
    where the pushing fingertip starts; ``push_dir_xy`` is the edge's outward normal (the
    push direction); ``rotation_sign`` is r = ±1, the side of the push-pose TCP y axis the
    push goes to; ``push_on_centroid_line`` is set where Algorithm 1's push position would
    miss the ruler and the push starts behind its centroid instead. ``push_start``,
    ``push_end``, ``grasp`` and ``lift`` are ``T_base_tcp``;
    ``contact_gap_m`` is the fingertip travel before it meets the ruler, ``ruler_shift_m``
    how far the ruler is then pushed; ``push_closing_yaw_rad`` and ``grasp_closing_yaw_rad``
    are the fingers' closing directions (``top_down``'s yaw) before rolling;
    ``push_grip`` is the gripper state the push is made with ("open": the splayed rear
    fingertip; "relax": a triangle's straight rear fingertip pair).
    """

    edge_index: int
    p_g_xy_m: NDArray[np.float64]
    p_p_xy_m: NDArray[np.float64]
    push_dir_xy: NDArray[np.float64]
    rotation_sign: int
    push_on_centroid_line: bool
    push_start: NDArray[np.float64]
    push_end: NDArray[np.float64]
    grasp: NDArray[np.float64]
    lift: NDArray[np.float64]
    contact_gap_m: float
    ruler_shift_m: float
    push_closing_yaw_rad: float
    grasp_closing_yaw_rad: float
    push_grip: str = "open"

    def __post_init__(self) -> None:
        for name in ("p_g_xy_m", "p_p_xy_m", "push_dir_xy", "push_start", "push_end", "grasp",
                     "lift"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))

    @property
    def push_travel_m(self) -> float:
        """How far the fingertip (and TCP) moves from ``push_start`` to ``push_end`` (m)."""
        return self.contact_gap_m + self.ruler_shift_m


class NoPosesCause(StrEnum):
    """Why Algorithm 1 cannot use an edge of the supporting surface."""

    OFF_AXIS = "off axis"
    """The edge lies more than 45° off the ruler's long side (the push goes sideways only)."""
    FOOT_OFF_EDGE = "foot off the edge"
    """The foot of the perpendicular from the ruler's centre (moved by the grasp shift)
    falls beside the edge."""
    DEGENERATE = "degenerate footprint"
    """The ruler's footprint has no extent across the edge."""


@dataclass(frozen=True)
class NoPoses:
    """Algorithm 1's answer for an edge it cannot use: which edge, and why."""

    edge_index: int
    cause: NoPosesCause

    @property
    def reason(self) -> str:
        """The cause in words."""
        k = self.edge_index
        if self.cause is NoPosesCause.OFF_AXIS:
            return (f"edge {k} lies more than {PUSH_DIRECTION_LIMIT_DEG:.0f}° off the "
                    "ruler's long side")
        if self.cause is NoPosesCause.FOOT_OFF_EDGE:
            return f"the foot of the perpendicular from the ruler's centre falls beside edge {k}"
        return f"the ruler's footprint is degenerate across edge {k}"


def push_direction_deg(obj_yaw_rad: float, surface_yaw_rad: float) -> float:
    """PushDirection d: the yaw difference of ruler and surface, wrapped to [0, 180) degrees."""
    return math.degrees(wrap_angle(obj_yaw_rad - surface_yaw_rad)) % 180.0


def is_parallel_enough(obj_yaw_rad: float, edge_yaw_rad: float) -> bool:
    """True when an edge is within 45° of the ruler's long side (d < 45 or d > 135)."""
    d = push_direction_deg(obj_yaw_rad, edge_yaw_rad)
    return d < PUSH_DIRECTION_LIMIT_DEG or d > 180.0 - PUSH_DIRECTION_LIMIT_DEG


def min_area_rect(points_xy_m: ArrayLike, *, prefer_yaw_rad: float) -> MinRect:
    """MinRect: the minimum-area rectangle of 2-D points (rotating calipers over hull edges).

    Ties (a right triangle has three equal ones) go to the rectangle whose long side is
    nearest ``prefer_yaw_rad``, and the long side's sense is the one nearest it too.
    """
    pts = np.asarray(points_xy_m, dtype=np.float64)
    best: tuple[float, float, MinRect] | None = None
    for start, end in zip(pts, np.roll(pts, -1, axis=0), strict=True):
        d = end - start
        if float(np.hypot(*d)) < 1e-12:
            continue
        yaw = math.atan2(float(d[1]), float(d[0]))
        u = np.array([math.cos(yaw), math.sin(yaw)])
        v = np.array([-u[1], u[0]])
        pu, pv = pts @ u, pts @ v
        du, dv = float(pu.max() - pu.min()), float(pv.max() - pv.min())
        mid = 0.5 * (pu.max() + pu.min()) * u + 0.5 * (pv.max() + pv.min()) * v
        long_yaw = yaw if du >= dv else yaw + 0.5 * math.pi
        if du < dv:
            du, dv = dv, du
        # Long-side sense nearest the preferred yaw.
        if abs(wrap_angle(long_yaw - prefer_yaw_rad)) > 0.5 * math.pi:
            long_yaw += math.pi
        long_yaw = wrap_angle(long_yaw)
        area, mismatch = du * dv, abs(wrap_angle(long_yaw - prefer_yaw_rad))
        rect = MinRect(mid, long_yaw, du, dv)
        if best is None or area < best[0] * (1 - 1e-9) or (
                area <= best[0] * (1 + 1e-9) and mismatch < best[1] - 1e-9):
            best = (area, mismatch, rect)
    if best is None:
        raise PrimitiveError("min_area_rect needs at least two distinct points")
    return best[2]


def ray_polygon_interval(origin_xy: ArrayLike, direction_xy: ArrayLike,
                         polygon: ArrayLike) -> tuple[float, float] | None:
    """Where the ray ``origin + s·direction`` (s ≥ 0) is inside a convex polygon: (s_in, s_out).

    Cyrus–Beck clipping; ``direction_xy`` must be a unit vector for s in metres. None if the
    ray misses the polygon.
    """
    p = as_ccw(polygon)
    o = np.asarray(origin_xy, dtype=np.float64)
    u = np.asarray(direction_xy, dtype=np.float64)
    s_in, s_out = 0.0, math.inf
    for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
        e = b - a
        normal = np.array([e[1], -e[0]])  # outward for CCW
        num = float(normal @ (a - o))  # inside: normal·(o + s u - a) <= 0
        den = float(normal @ u)
        if abs(den) < 1e-15:
            if num < 0.0:
                return None
            continue
        s = num / den
        if den < 0.0:
            s_in = max(s_in, s)
        else:
            s_out = min(s_out, s)
        if s_in > s_out:
            return None
    return s_in, s_out


def edge_foot(point_xy: ArrayLike, start_xy: ArrayLike,
              end_xy: ArrayLike) -> tuple[NDArray[np.float64], float]:
    """Foot: the foot of the perpendicular from a point to an edge's line, and its parameter t.

    t in [0, 1] means the foot lies on the edge itself.
    """
    p, a, b = (np.asarray(v, dtype=np.float64) for v in (point_xy, start_xy, end_xy))
    ab = b - a
    t = float((p - a) @ ab) / float(ab @ ab)
    return a + t * ab, t


def outer_finger_reach_m(T_base_tcp: ArrayLike, edge_point_xy_m: ArrayLike,
                         normal_xy: ArrayLike) -> float:
    """How far beyond an edge (m, along its outward ``normal_xy`` from ``edge_point_xy_m``)
    the inner faces of the straight fingers on the far side of it are, at a TCP pose."""
    T = np.asarray(T_base_tcp, dtype=np.float64)
    n = np.asarray(normal_xy, dtype=np.float64)
    p = np.asarray(edge_point_xy_m, dtype=np.float64)
    g = SOFT_GRIPPER
    reach = [float((T[:2, 3] + T[:2, 0] * sx * g.finger_pair_pitch_m / 2
                    + T[:2, 1] * sy * g.finger_spacing_m / 2 - p) @ n)
             for sx in (-1, 1) for sy in (-1, 1)]
    outer = [r for r in reach if r > 0.0]
    return (min(outer) if outer else max(reach)) - g.finger_radius_m


def lowest_fingertip_z_m(T_base_tcp: ArrayLike) -> float:
    """Height (m) of the lowest point of the straight fingers' tips at a TCP pose.

    Uses the collision model's four finger cylinders (their end discs are tilted with the
    TCP's z axis).
    """
    T = np.asarray(T_base_tcp, dtype=np.float64)
    tilt_sin = math.sqrt(max(0.0, 1.0 - float(T[2, 2]) ** 2))
    tips = [(sx * SOFT_GRIPPER.finger_pair_pitch_m / 2, sy * SOFT_GRIPPER.finger_spacing_m / 2)
            for sx in (-1, 1) for sy in (-1, 1)]
    lowest_centre = min(float(T[2, 3] + T[2, 0] * x + T[2, 1] * y) for x, y in tips)
    return lowest_centre - SOFT_GRIPPER.finger_radius_m * tilt_sin


def splayed_fingertip_tcp_m(rotation_sign: int) -> NDArray[np.float64]:
    """Centre of the open (splayed) rear fingertip in the TCP frame (m; TCP z points down).

    The rear fingertip is on the TCP's ``-rotation_sign`` y side. From our finger model
    (15 mm + 83 mm · sin 23.4° lateral, 83 mm · (1 - cos 23.4°) rise): (0, ∓0.0480,
    -0.0068) m, the paper's (0, ∓0.0473, +0.0085) m within 2 mm.
    """
    r = rotation_sign
    beta = -SOFT_GRIPPER.open_bend_rad
    lateral = 0.5 * SOFT_GRIPPER.finger_spacing_m + SOFT_GRIPPER.finger_length_m * math.sin(beta)
    rise = SOFT_GRIPPER.finger_length_m * (1.0 - math.cos(beta))
    return np.array([0.0, -r * lateral, -rise])


def lead_under_fingers_m(footprint_xy_m: Polygon, origin_xy_m: ArrayLike,
                         normal_xy: ArrayLike, *, half_span_m: float | None = None) -> float:
    """How far (m) the footprint reaches from ``origin_xy_m`` along ``normal_xy`` within
    ``half_span_m`` of it across (default: the grasping fingers' span, ± half the pair
    pitch + a finger radius).

    A straight ruler square to the edge reaches as far everywhere; a triangle's leading
    side is slanted, and the outer fingers must come down beyond all of it.
    """
    n = np.asarray(normal_xy, dtype=np.float64)
    u = np.array([-n[1], n[0]])
    o = np.asarray(origin_xy_m, dtype=np.float64)
    half = (0.5 * SOFT_GRIPPER.finger_pair_pitch_m + SOFT_GRIPPER.finger_radius_m
            if half_span_m is None else half_span_m)
    poly = np.asarray(footprint_xy_m, dtype=np.float64) - o
    reach = []
    for k in range(len(poly)):
        a, b = poly[k], poly[(k + 1) % len(poly)]
        ta, tb = float(a @ u), float(b @ u)
        if abs(ta) <= half:
            reach.append(float(a @ n))
        for edge_t in (-half, half):
            if (ta - edge_t) * (tb - edge_t) < 0.0:
                w = (edge_t - ta) / (tb - ta)
                reach.append(float((a + w * (b - a)) @ n))
    return max(reach) if reach else float(np.max(poly @ n))


def _edge_direction_at(polygon: Polygon, point_xy: ArrayLike) -> NDArray[np.float64]:
    """Unit direction of the polygon edge nearest a point on its boundary."""
    p = np.asarray(point_xy, dtype=np.float64)
    best = min(zip(polygon, np.roll(polygon, -1, axis=0), strict=True),
               key=lambda ab: point_segment_distance(p, ab[0], ab[1]))
    d = best[1] - best[0]
    return d / float(np.hypot(*d))


def _tcp_x_yaw(axis_yaw_rad: float, flip: bool) -> float:
    return axis_yaw_rad + (math.pi if flip else 0.0)


def push_grasp_poses(*, footprint_xy_m: Polygon, obj_yaw_rad: float, obj_z_m: float,
                     surface_m: Polygon, edge_index: int, floor_z_m: float = -math.inf,
                     flip: bool = False, grasp_shift_m: float = 0.0,
                     pinch_at_m: float | None = None,
                     params: PushGraspParams = PushGraspParams()) -> PushGraspPoses | NoPoses:
    """Algorithm 1 for one ruler and one edge of its supporting surface S.

    ``footprint_xy_m``: the ruler's corners (4, or 3 for a triangle); ``obj_yaw_rad``: its
    long side; ``obj_z_m``: its underside, the top of S; ``surface_m``: S's outline (convex);
    ``edge_index``: edge k runs from vertex k to k + 1 of the CCW outline; ``floor_z_m``:
    the lowest the fingertips may go beyond the edge (the table below a book), or -inf;
    ``flip``: turn both hand poses 180° about the vertical (the gripper is symmetric, the
    wrist is not); ``params``: θp, θg, the push extension and the lift. Returns
    :class:`NoPoses` saying why when the edge cannot be used: it is not within 45° of the
    ruler's long side (Algorithm 1 pushes sideways only), or the foot of the perpendicular
    falls outside the edge (or the footprint is degenerate). ``grasp_shift_m`` (ours, for a
    triangle pinched near a corner: :mod:`triangle_hang`) moves the grasp that far along
    the edge (towards its end) from the foot; the push and the overhang are then judged
    under the fingers there, or, with ``pinch_at_m`` (the along-edge offset from the foot
    of the one pair meant to pinch), under that pair's pad only (the other pair lies
    beyond the triangle's corner).
    """
    footprint = as_ccw(footprint_xy_m)
    surface = as_ccw(surface_m)
    a, b = surface[edge_index], surface[(edge_index + 1) % len(surface)]
    edge = b - a
    edge_yaw = math.atan2(float(edge[1]), float(edge[0]))
    if not is_parallel_enough(obj_yaw_rad, edge_yaw):
        return NoPoses(edge_index, NoPosesCause.OFF_AXIS)
    normal = np.array([edge[1], -edge[0]]) / float(np.hypot(*edge))  # outward for CCW
    # 1-2: the grasp position, the foot from the ruler's position to the edge.
    position = centroid(footprint)
    p_g, t = edge_foot(position, a, b)
    edge_len = float(np.hypot(*edge))
    p_g = p_g + grasp_shift_m * edge / edge_len
    t += grasp_shift_m / edge_len
    if not 0.0 <= t <= 1.0:
        return NoPoses(edge_index, NoPosesCause.FOOT_OFF_EDGE)
    # 3: the push position, the MinRect long-edge centre farther from p_g, moved out.
    rect = min_area_rect(footprint, prefer_yaw_rad=obj_yaw_rad)
    p_far = max(rect.long_edge_centres_m, key=lambda p: float(np.hypot(*(p - p_g))))
    outward = p_far - rect.centre_xy_m
    outward /= float(np.hypot(*outward))
    p_p = p_far + params.push_extension_fraction * rect.width_m * outward
    hit = ray_polygon_interval(p_p, normal, footprint)
    through = ray_polygon_interval(position, normal, footprint)
    behind = ray_polygon_interval(position, -normal, footprint)
    if through is None or behind is None:
        return NoPoses(edge_index, NoPosesCause.DEGENERATE)
    pair_yaw: float | None = None
    cos_a = 1.0
    if len(footprint) == 3:
        # Ours (a triangle): the fingertip pair straddles the line through the centroid,
        # along the triangle edge it meets, so the push neither turns it nor slips off.
        q = position - behind[1] * normal
        e_dir = _edge_direction_at(footprint, q)
        pair_yaw = math.atan2(float(e_dir[1]), float(e_dir[0]))
        n_e = np.array([e_dir[1], -e_dir[0]])
        if float(n_e @ normal) > 0.0:
            n_e = -n_e  # towards the pusher
        cos_a = max(float(-n_e @ normal), 0.2)
        contact_gap = (params.push_extension_fraction * rect.width_m) / cos_a
        p_p = q - contact_gap * normal
    elif hit is None:
        # The push from p_p would pass beside the ruler (a triangle turned far from the
        # edge): push through the centroid instead, from just behind its rear boundary.
        p_p = position - (behind[1] + params.push_extension_fraction * rect.width_m) * normal
        contact_gap = params.push_extension_fraction * rect.width_m
    else:
        contact_gap = hit[0]
    # Grasp: TCP x along the edge, the ruler yaw turned by at most 45° onto it.
    axis_yaw = edge_yaw if abs(wrap_angle(edge_yaw - obj_yaw_rad)) <= 0.5 * math.pi \
        else edge_yaw + math.pi
    grasp_yaw = _tcp_x_yaw(wrap_angle(axis_yaw), flip) - 0.5 * math.pi
    y_grasp = np.array([math.cos(grasp_yaw), math.sin(grasp_yaw)])
    r_g = 1 if float(y_grasp @ normal) >= 0.0 else -1
    T_grasp = rotate_about_tcp_axis(
        top_down(x_m=float(p_g[0] + GRASP_EDGE_OFFSET_M * normal[0]),
                 y_m=float(p_g[1] + GRASP_EDGE_OFFSET_M * normal[1]),
                 z_m=obj_z_m - GRASP_TCP_DROP_M,
                 yaw_rad=grasp_yaw), "x", r_g * params.grasp_roll_rad)
    low = lowest_fingertip_z_m(T_grasp)
    if low < floor_z_m + FLOOR_CLEARANCE_M:
        T_grasp[2, 3] += floor_z_m + FLOOR_CLEARANCE_M - low
    # The push: until the grasp line overhangs by PUSH_OVERHANG_M, centroid kept on S. A
    # triangle's leading side is slanted: it overhangs at most to OUTER_FINGER_GAP_M short
    # of the outer fingers anywhere across their span, so they come down beyond it.
    to_edge = float((p_g - position) @ normal)
    if pair_yaw is None:
        backset = max(through[1] - PUSH_OVERHANG_M, CENTROID_BACKSET_M)
    else:
        overhang = min(PUSH_OVERHANG_M,
                       outer_finger_reach_m(T_grasp, p_g, normal) - OUTER_FINGER_GAP_M)
        lead = lead_under_fingers_m(footprint, position + grasp_shift_m * edge / edge_len,
                                    normal)
        backset = max(lead - overhang, CENTROID_BACKSET_M)
    shift = max(0.0, to_edge - backset)
    if pinch_at_m is not None:
        shift = _corner_pinch_shift_m(footprint, T_grasp, normal=normal, to_edge_m=to_edge,
                                      pinch_xy_m=p_g + (pinch_at_m - grasp_shift_m)
                                      * edge / edge_len)
    # 4-5: poses. Push: TCP x along the ruler (obj.θ); r = side of TCP y the push goes to.
    x_yaw = rect.long_yaw_rad
    if pair_yaw is not None:  # the pair's line along the met edge, sense nearest the ruler
        x_yaw = pair_yaw if abs(wrap_angle(pair_yaw - x_yaw)) <= 0.5 * math.pi \
            else pair_yaw + math.pi
    push_yaw = _tcp_x_yaw(x_yaw, flip) - 0.5 * math.pi
    y_push = np.array([math.cos(push_yaw), math.sin(push_yaw)])
    r = 1 if float(y_push @ normal) >= 0.0 else -1
    T_push = rotate_about_tcp_axis(
        top_down(x_m=0.0, y_m=0.0, z_m=0.0, yaw_rad=push_yaw), "x", -r * params.push_roll_rad)
    # The splayed rear finger's axis (tip to root) in the TCP frame, and how far its tip
    # disc's rim reaches below the tip centre once rolled.
    # The pushing finger's axis (tip to root) in the TCP frame: splayed, or straight for a
    # triangle; and how far its tip disc's rim reaches below the tip centre once rolled.
    beta = 0.0 if pair_yaw is not None else -SOFT_GRIPPER.open_bend_rad
    axis_base = T_push[:3, :3] @ np.array([0.0, r * math.sin(beta), -math.cos(beta)])
    rim_drop = SOFT_GRIPPER.finger_radius_m * math.sqrt(max(0.0, 1.0 - float(axis_base[2]) ** 2))
    tip_tcp = splayed_fingertip_tcp_m(r) if pair_yaw is None else np.array(
        [0.0, -r * 0.5 * SOFT_GRIPPER.finger_spacing_m, 0.0])
    # The tip's front rim on p_p, not its centre (a triangle: the pair's centre on the
    # centroid line, both rims the same gap from the met edge).
    tip_xy = p_p - SOFT_GRIPPER.finger_radius_m / (1.0 if pair_yaw is None else cos_a) * normal
    tip = np.array([tip_xy[0], tip_xy[1], obj_z_m + PUSH_TIP_CLEARANCE_M + rim_drop])
    T_push[:3, 3] = tip - T_push[:3, :3] @ tip_tcp
    travel = contact_gap + shift
    T_push_end = translated(T_push, [travel * normal[0], travel * normal[1], 0.0])
    return PushGraspPoses(
        edge_index=edge_index, p_g_xy_m=p_g, p_p_xy_m=p_p, push_dir_xy=normal,
        rotation_sign=r, push_on_centroid_line=hit is None or pair_yaw is not None,
        push_start=T_push,
        push_end=T_push_end, grasp=T_grasp,
        lift=translated(T_grasp, [0.0, 0.0, params.lift_m]), contact_gap_m=contact_gap,
        ruler_shift_m=shift, push_closing_yaw_rad=wrap_angle(push_yaw),
        grasp_closing_yaw_rad=wrap_angle(grasp_yaw),
        push_grip="open" if pair_yaw is None else "relax")


def pushed_footprint_m(footprint_xy_m: Polygon, *, shift_m: float, normal_xy: ArrayLike,
                       edge_xy_m: ArrayLike) -> NDArray[np.float64]:
    """A triangle's corners (m, base frame) after a push of ``shift_m`` (m) along
    ``normal_xy`` towards the edge line through ``edge_xy_m``: translated, then turned
    about its most advanced corner so that its centroid lags, by ``PUSH_TURN_RAD_PER_M``
    times how far that corner ends beyond the edge (ours)."""
    n = np.asarray(normal_xy, dtype=np.float64)
    moved = np.asarray(footprint_xy_m, dtype=np.float64) + shift_m * n
    k = int(np.argmax(moved @ n))
    pivot = moved[k]
    over = float((pivot - np.asarray(edge_xy_m, dtype=np.float64)) @ n)
    if over <= 0.0:
        return moved
    c = centroid(moved) - pivot
    # A turn by +θ (CCW) moves c by θ·(-c_y, c_x); its sign is chosen to move c back.
    angle = -math.copysign(PUSH_TURN_RAD_PER_M * over, float(-c[1] * n[0] + c[0] * n[1]))
    ca, sa = math.cos(angle), math.sin(angle)
    return pivot + (moved - pivot) @ np.array([[ca, sa], [-sa, ca]])


def _corner_pinch_shift_m(footprint: Polygon, T_grasp: NDArray[np.float64], *,
                          normal: NDArray[np.float64], to_edge_m: float,
                          pinch_xy_m: NDArray[np.float64]) -> float:
    """How far (m) to push a triangle for a pinch near its corner (ours).

    As far as keeps the pushed plate ``OUTER_FINGER_GAP_M`` clear of the outer fingers'
    round cross-sections (beyond the edge) and its centroid ``CENTROID_BACKSET_M`` inside
    the edge, with its overhang on the pinching pair's centre line (through
    ``pinch_xy_m``) at most ``PUSH_OVERHANG_M``. Near the corner a side slanted to the
    edge may reach past a finger's centre line by more than under its middle: the
    cross-section is round. The pushed plate is the turned one of :func:`pushed_footprint_m`.
    """
    g = SOFT_GRIPPER
    edge_xy = centroid(footprint) + to_edge_m * normal  # a point of the edge line
    outer = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            c = (T_grasp[:2, 3] + T_grasp[:2, 0] * sx * g.finger_pair_pitch_m / 2
                 + T_grasp[:2, 1] * sy * g.finger_spacing_m / 2)
            if float((c - pinch_xy_m) @ normal) > 0.0:
                outer.append(c)
    along = np.array([-normal[1], normal[0]])

    def lead_at(plate: NDArray[np.float64], offset_m: float) -> float:
        hit = ray_polygon_interval(pinch_xy_m + offset_m * along - 1.0 * normal, normal,
                                   plate)
        return (hit[1] - 1.0) if hit is not None else -math.inf

    def ok(shift: float) -> bool:
        moved = pushed_footprint_m(footprint, shift_m=shift, normal_xy=normal,
                                   edge_xy_m=edge_xy)
        lead = lead_at(moved, 0.0)
        lead_pad = max(lead_at(moved, d)
                       for d in np.linspace(-g.finger_radius_m, g.finger_radius_m, 9))
        if (lead > PUSH_OVERHANG_M or lead_pad > CORNER_PAD_OVERHANG_M
                or to_edge_m - shift < CENTROID_BACKSET_M):
            return False
        return all(_polygon_point_distance_m(moved, c) >= g.finger_radius_m
                   + OUTER_FINGER_GAP_M for c in outer)

    lo, hi = 0.0, max(0.0, to_edge_m)
    if not ok(lo):
        return 0.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _polygon_point_distance_m(polygon: NDArray[np.float64], point: NDArray[np.float64]) -> float:
    """Distance (m) from a point to a convex polygon (0 inside)."""
    if contains_point(polygon, point):
        return 0.0
    return min(point_segment_distance(point, polygon[k], polygon[(k + 1) % len(polygon)])
               for k in range(len(polygon)))


def book_edge_indices(*, book_m: Polygon, book_yaw_rad: float, obj_yaw_rad: float,
                      position_xy_m: ArrayLike) -> list[int]:
    """The book edges Algorithm 1 may push against, nearest first.

    PushDirection against the book's yaw: its long edges when d < 45° or d > 135°, else
    its short edges; an edge is long when it runs along the book's yaw. Only edges whose
    foot of the perpendicular from ``position_xy_m`` lies on the edge are kept.
    """
    d = push_direction_deg(obj_yaw_rad, book_yaw_rad)
    want_long = d < PUSH_DIRECTION_LIMIT_DEG or d > 180.0 - PUSH_DIRECTION_LIMIT_DEG
    outline = as_ccw(book_m)
    found: list[tuple[float, int]] = []
    for k in range(len(outline)):
        a, b = outline[k], outline[(k + 1) % len(outline)]
        e = b - a
        yaw = math.atan2(float(e[1]), float(e[0]))
        is_long = abs(math.sin(yaw - book_yaw_rad)) < math.sin(math.radians(1.0))
        if is_long != want_long:
            continue
        foot, t = edge_foot(position_xy_m, a, b)
        if 0.0 <= t <= 1.0:
            found.append((float(np.hypot(*(foot - np.asarray(position_xy_m)))), k))
    return [k for _, k in sorted(found)]
