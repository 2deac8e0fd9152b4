"""Paper grasp by bending the sheet against its support; place it on the stack or set it aside.

The paper's contact grasp applied to a sheet (Section III-B, Fig. "paper grasping"): the
open gripper comes down at a long-edge midpoint, the fingers closing across the sheet's
short direction, until the open fingertips press on the sheet; it closes with the tips
kept on the support, the sheet between them buckles up into a fold, and the fold is
held between the fingers. To place it, the sheet hanging from the fold is laid down
on its new support and the gripper opens just above it over the grasp point.

Reading of the grasp position x (``PaperGraspParams.grasp_position_m``): the distance
from the sheet's edge to where the inner fingertip of the open gripper touches down,
i.e. the grasping length, the stretch of sheet the inner fingertip drives toward the
edge. The paper finds the critical GSM growing with x to its peak at x = 90 mm, "close
to the gripper opening limit", where "the grasping length reaches its maximum" and the
outer finger meets the sheet's edge. Here the open tips touch down 81 mm apart (their
tilted end discs dip lowest 40.7 mm either side of the TCP), so below x = 81 mm the
outer fingertip comes down beyond the edge, on the support, and catches the edge as it
closes. The TCP is ``x - 40.7 mm`` in from the edge (29 mm at the chosen 70 mm).

Where the sheet goes (a modelling choice, stated here and kept by ``result_scene``):

- ``place-paper``: *centred* on the target sheet with the target's yaw. The original
  placed the sheet "near the book's far edge, aligned with the book's yaw"; centring
  keeps the whole sheet's weight over the book (a letter sheet is larger than the
  books) and is what the stack's neatness asks for.
- ``set-paper-aside``: back on the table, square with the desk, at the nearest free
  spot that lies on the table, clear of every other object and the pen holder, and in
  the arm's reach.

How the sheet is laid down: held by the fold, the part beyond the inner fingertip (``W -
x`` long) hangs below the fingers. The hand carries it to beyond where that part's far
edge belongs, ``W - x`` plus a clearance above the supports, and comes down one 45° line
toward the grasp point of the placed sheet, so the hanging part's bottom touches the
support while the hand moves away from it, trails behind and is laid like a rug
unrolled; that line runs at ``lay_speed_fraction`` (a quarter) of the carry's speed, so
the hanging strips meet the support gently. The gripper opens ``lay_end_height_m`` (20
mm) above the support: the inner fingertip sweeps the fold's inner leg and the laid part
back out, as closing drew them in, and the legs fall flat, so the release point is
``release_offset_m`` nearer the grasped edge, the lay-out measured at that height
(median 2.1 mm at 20 mm; 1.5 mm at 4 mm, 3.4 mm at 6 mm, 4.3 mm at 10 mm;
``docs/paper-model.md``). Opened 20 mm up, the fold's legs hang free below the opened
fingertips instead of standing on the support between them, where a leg that slipped in
the lay is pinched by the two outer fingers.

Frames: every pose is ``T_base_tcp`` (UR5e base frame, metres); see
:mod:`desk_tamp.primitives.base`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.errors import InputError, PrimitiveError
from desk_tamp.geometry import (
    Pose2D,
    contains_point,
    contains_polygon,
    edges,
    point_segment_distance,
    polygon_distance,
    rectangle,
    wrap_angle,
)
from desk_tamp.primitives.base import (
    PAPER_APPROACH_HEIGHT_M,
    Grip,
    MoveLinear,
    MoveTo,
    Rejection,
    Sketch,
    SketchStep,
    moved_object,
    object_named,
    top_down,
    wrist_turn_rad,
)
from desk_tamp.primitives.contact_grasp import THIN_SUPPORT_M
from desk_tamp.robot.gripper import SOFT_GRIPPER, SoftGripper
from desk_tamp.scene.model import (
    BASE_KEEPOUT_M,
    HOLDER,
    TABLE,
    UR5E_REACH_M,
    Kind,
    Scene,
    SceneObject,
)
from desk_tamp.symbolic.grounding import Grounding
from desk_tamp.symbolic.planner import PlanStep

ASIDE_GRID_STEP_M = 0.05
"""Spacing of the candidate centres searched for a set-aside spot."""
ASIDE_CLEARANCE_M = 0.02
"""Least gap between a set-aside sheet and any other object or the pen holder."""
ASIDE_EDGE_MARGIN_M = 0.01
"""Least distance of a set-aside sheet from the table's edge."""
ASIDE_SPOTS = 4
"""How many set-aside spots are offered (nearest the sheet's current place first)."""


@dataclass(frozen=True)
class PaperGraspParams:
    """Parameters of the paper grasp and place (m).

    ``grasp_position_m``: grasp position x, from the long edge's midpoint inward to where
    the inner open fingertip touches down (the grasping length; the paper's 70 mm,
    chosen for 60–80 GSM paper; the critical thickness peaks at 120 GSM at 90 mm);
    ``press_depth_m``: how far below the sheet's top the open fingertips' lowest points
    are sent, so that every tip presses on the sheet (or beside it on the support) from
    the start of the close and the axial slides keep them pressing as the fingers
    straighten; ``carry_clearance_m``: how far the hanging sheet's lowest point clears
    its old and new supports while it is carried; ``lay_end_height_m``: the closed
    fingertips' height above the new support where the 45° lay-down ends and the
    gripper opens (20 mm: opened 4-10 mm up, a fold that slipped in the lay stands on
    the support, skewed, pinched between the two outer fingers, and the withdraw lifts
    it; ``docs/paper-model.md``); ``release_offset_m``: how much nearer the grasped edge
    than the placed grasp point the gripper opens, the sheet's measured lay-out when
    opened ``lay_end_height_m`` up (paper study's scene, 80 GSM, 70 mm, unperturbed and
    seeds 0-4: 1.2-4.1 mm, median 2.1 mm at 20 mm; re-measure when
    ``lay_end_height_m`` changes); ``lay_speed_fraction``: the lay-down's speed, as a
    fraction of the carry's (0.25: at full speed the hanging sheet met the book at
    0.47 m/s, its straight hanging strips a rigid column between the book and the pinched
    fold, and the impact threw the chain at 7 m/s out of the fingers;
    ``docs/paper-model.md``, sixth pass); ``approach_height_m``: approach and withdraw
    distance above the grasp and release poses (the original's 0.10 m); ``gripper``:
    the gripper whose open fingertips land on the sheet.
    """

    grasp_position_m: float = 0.070
    press_depth_m: float = 0.002
    carry_clearance_m: float = 0.05
    lay_end_height_m: float = 0.02
    release_offset_m: float = 0.002
    lay_speed_fraction: float = 0.25
    approach_height_m: float = PAPER_APPROACH_HEIGHT_M
    gripper: SoftGripper = SOFT_GRIPPER

    def __post_init__(self) -> None:
        for name in ("grasp_position_m", "carry_clearance_m", "approach_height_m"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"PaperGraspParams.{name}", f"{getattr(self, name)}; valid: > 0")
        for name in ("press_depth_m", "lay_end_height_m", "release_offset_m"):
            if not getattr(self, name) >= 0.0:
                raise InputError(f"PaperGraspParams.{name}", f"{getattr(self, name)}; valid: >= 0")
        if not 0.0 < self.lay_speed_fraction <= 1.0:
            raise InputError("PaperGraspParams.lay_speed_fraction",
                             f"{self.lay_speed_fraction}; valid: 0 < f <= 1")


@dataclass(frozen=True)
class OpenTip:
    """Where an open (splayed) fingertip is, relative to the TCP (m).

    ``centre_m``: its end's centre across the closing axis (half the tips' spacing);
    ``lowest_m``: its lowest point across the closing axis (the rim on the TCP's side:
    the tilted end disc dips there); ``lift_m``: that point's height above the TCP plane.
    """

    centre_m: float
    lowest_m: float
    lift_m: float


def open_tip(gripper: SoftGripper = SOFT_GRIPPER) -> OpenTip:
    """The open fingertip of ``gripper``'s rigid-finger model: bent out by the open bend
    beta, its centre is at W0/2 + L sin(beta) across and L (1 - cos beta) up; its end disc
    (radius r) dips r sin(beta) lower at r cos(beta) nearer the TCP. 48.0 mm, 40.7 mm and
    3.6 mm for the paper's gripper."""
    beta = -gripper.open_bend_rad
    centre = 0.5 * gripper.open_tip_span_m
    return OpenTip(centre_m=centre,
                   lowest_m=centre - gripper.finger_radius_m * math.cos(beta),
                   lift_m=(gripper.finger_length_m * (1.0 - math.cos(beta))
                           - gripper.finger_radius_m * math.sin(beta)))


def hanging_length_m(paper: SceneObject, params: PaperGraspParams) -> float:
    """Length of the sheet beyond the inner fingertip's touch-down point (m), ``W - x``:
    the part that hangs from the fold once the sheet is lifted."""
    return paper.size.width_m - params.grasp_position_m


DEFAULT_PAPER_GRASP_PARAMS = PaperGraspParams()


class PaperGraspError(PrimitiveError):
    """A paper action names a missing object or objects of the wrong kind."""


@dataclass(frozen=True)
class PaperGrasp:
    """One grasp of a sheet: the TCP point (base frame, m) and closing yaw (rad)."""

    point_xy_m: NDArray[np.float64]
    yaw_rad: float
    edge_normal_xy: NDArray[np.float64]


def paper_grasps(paper: SceneObject, *,
                 params: PaperGraspParams = DEFAULT_PAPER_GRASP_PARAMS) -> list[PaperGrasp]:
    """The sheet's grasps, best first: long edge nearer the robot base, then wrist turn.

    The TCP is ``grasp_position_m`` less the open fingertip's reach to its lowest point
    in from the edge (the inner open fingertip touches down ``grasp_position_m`` in).
    Each long edge gives two grasps (closing yaw along the edge normal, and turned 180°).
    """
    c, s = math.cos(paper.pose.yaw_rad), math.sin(paper.pose.yaw_rad)
    inset_m = params.grasp_position_m - open_tip(params.gripper).lowest_m
    grasps: list[tuple[float, float, PaperGrasp]] = []
    for normal in (np.array([-s, c]), np.array([s, -c])):
        edge = paper.pose.xy + 0.5 * paper.size.width_m * normal
        point = edge - inset_m * normal
        yaw = math.atan2(normal[1], normal[0])
        for wrist_yaw in (yaw, wrap_angle(yaw + math.pi)):
            grasps.append((float(np.linalg.norm(edge)), wrist_turn_rad(point, wrist_yaw),
                           PaperGrasp(point, wrist_yaw, normal)))
    grasps.sort(key=lambda g: (round(g[0], 9), g[1]))
    return [g for _, _, g in grasps]


def place_paper(step: PlanStep, scene: Scene, grounding: Grounding, *,
                params: PaperGraspParams = DEFAULT_PAPER_GRASP_PARAMS) -> Iterator[Sketch]:
    """Sketches for ``place-paper ?p ?from ?to ?n ?m``: sheet ?p onto the stack top ?to.

    The sheet lands centred on ?to with ?to's yaw (turned by the smaller of the two
    rotations that achieve it). Alternatives: both long edges, each with both wrists.
    """
    del grounding
    paper = object_named(scene, step.args[0])
    target = object_named(scene, step.args[2])
    if paper.kind is not Kind.PAPER or target.kind not in (Kind.PAPER, Kind.BOOK):
        raise PaperGraspError(f"place-paper moves a paper onto a paper or book; got "
                              f"{paper.kind} {paper.id!r} onto {target.kind} {target.id!r}")
    place = Pose2D(target.pose.x_m, target.pose.y_m, target.pose.yaw_rad)
    result = moved_object(scene, paper.id, pose=place, support=target.id, z_m=target.top_z_m)
    for grasp in paper_grasps(paper, params=params):
        yield Sketch(action=step,
                     variant=f"{_grasp_name(paper, grasp, params)}, centred on {target.id}",
                     steps=paper_steps(scene, paper, grasp, place=place, support_id=target.id,
                                       params=params),
                     result_scene=result, carried=paper.id)


def set_paper_aside(step: PlanStep, scene: Scene, grounding: Grounding, *,
                    params: PaperGraspParams = DEFAULT_PAPER_GRASP_PARAMS,
                    ) -> Iterator[Sketch | Rejection]:
    """Sketches for ``set-paper-aside ?p ?from ?n ?m``: sheet ?p back onto the table.

    Spots from :func:`aside_spots` (nearest first); the long edge nearer the base with
    both wrists at every spot, then the other edge. Without a free spot (also on a grid
    half as coarse) it yields a Rejection saying so.
    """
    del grounding
    paper = object_named(scene, step.args[0])
    if paper.kind is not Kind.PAPER:
        raise PaperGraspError(f"set-paper-aside moves a paper; {paper.id!r} is a {paper.kind}")
    spots = aside_spots(scene, paper, params=params)
    if not spots:
        # Wider: the same search on a grid half as coarse (finds gaps the grid straddled).
        spots = aside_spots(scene, paper, params=params, grid_step_m=ASIDE_GRID_STEP_M / 2)
    if not spots:
        yield Rejection(action=step, reason=no_free_spot_reason(paper))
        return
    grasps = paper_grasps(paper, params=params)
    # The best edge's two wrists at every spot first, then the other edge: the refiner
    # tries only the first few alternatives, and the spot matters more than the edge.
    for grasp_group in (grasps[:2], grasps[2:]):
        for spot in spots:
            result = moved_object(scene, paper.id, pose=spot, support=TABLE,
                                  z_m=scene.table.top_z_m)
            for grasp in grasp_group:
                yield Sketch(action=step,
                             variant=(f"{_grasp_name(paper, grasp, params)}, aside at "
                                      f"({spot.x_m:.3f}, {spot.y_m:.3f})"),
                             steps=paper_steps(scene, paper, grasp, place=spot,
                                               support_id=TABLE, params=params),
                             result_scene=result, carried=paper.id)


def aside_spots(scene: Scene, paper: SceneObject, *,
                params: PaperGraspParams = DEFAULT_PAPER_GRASP_PARAMS,
                grid_step_m: float = ASIDE_GRID_STEP_M,
                grasp_from_edge_m: float | None = None) -> list[Pose2D]:
    """Up to ``ASIDE_SPOTS`` free table spots for ``paper``, nearest its current centre first.

    ``grasp_from_edge_m``: where the hand takes the object, from its long edge inward (m);
    default ``params.grasp_position_m`` (a book pried aside is taken at its edge: 0).

    A spot's footprint (yaw square with the desk, the choice nearer the sheet's yaw
    first) lies on the table at least ``ASIDE_EDGE_MARGIN_M`` in from its edge, at least
    ``ASIDE_CLEARANCE_M`` from every other object not in the holder and from the pen
    holder, and outside the base keep-out; the grasp points of the laid-down sheet, and
    where its lay-down starts, are within the arm's reach (``UR5E_REACH_M`` from the
    base axis).
    """
    table = scene.table
    axis = table.axis_yaw_rad
    quarter = round((paper.pose.yaw_rad - axis) / (math.pi / 2))
    yaws = (wrap_angle(axis + quarter * math.pi / 2),
            wrap_angle(axis + (quarter + 1) * math.pi / 2))
    others = [o.footprint for o in scene.objects
              if o.id != paper.id and o.support != HOLDER]
    others.append(scene.holder.footprint)
    lo, hi = table.outline_m.min(axis=0), table.outline_m.max(axis=0)
    xs = np.arange(lo[0], hi[0] + 1e-9, grid_step_m)
    ys = np.arange(lo[1], hi[1] + 1e-9, grid_step_m)
    candidates: list[tuple[float, int, Pose2D]] = []
    local = rectangle(paper.size.length_m, paper.size.width_m)
    # Every grasp point of the laid-down sheet, and where the lay-down to it starts, must
    # be in reach, not just the centre.
    grasp_m = params.grasp_position_m if grasp_from_edge_m is None else grasp_from_edge_m
    grasp_from_centre_m = 0.5 * paper.size.width_m - grasp_m + open_tip(params.gripper).lowest_m
    start_from_centre_m = grasp_from_centre_m - (paper.size.width_m - grasp_m)
    reach = UR5E_REACH_M - max(abs(grasp_from_centre_m), abs(start_from_centre_m))
    for x in xs:
        for y in ys:
            for rank, yaw in enumerate(yaws):
                # Rounded off the grid's float noise (+ 0.0 turns -0.0 into 0.0).
                pose = Pose2D(round(float(x), 9) + 0.0, round(float(y), 9) + 0.0, yaw)
                footprint = pose.to_world(local)
                if math.hypot(x, y) > reach or not _spot_ok(footprint, table.outline_m, others):
                    continue
                distance = math.hypot(x - paper.pose.x_m, y - paper.pose.y_m)
                candidates.append((distance, rank, pose))
    candidates.sort(key=lambda c: (round(c[0], 9), c[1]))
    return [pose for _, _, pose in candidates[:ASIDE_SPOTS]]


def no_free_spot_reason(obj: SceneObject) -> str:
    """Why :func:`aside_spots` found nothing for ``obj``: its size and the spot's rules."""
    return (f"no free table spot for {obj.id} ({obj.size.length_m * 1000:.0f} x "
            f"{obj.size.width_m * 1000:.0f} mm, square with the desk, "
            f"{ASIDE_CLEARANCE_M * 1000:.0f} mm clear of everything, in reach)")


def _spot_ok(footprint: NDArray[np.float64], outline: NDArray[np.float64],
             others: list[NDArray[np.float64]]) -> bool:
    if not contains_polygon(outline, footprint, tol_m=-ASIDE_EDGE_MARGIN_M):
        return False
    base = np.zeros(2)
    if contains_point(footprint, base) or min(
            point_segment_distance(base, a, b) for a, b in edges(footprint)) < BASE_KEEPOUT_M:
        return False
    return all(polygon_distance(footprint, other) >= ASIDE_CLEARANCE_M for other in others)


def supports_below(scene: Scene, support_id: str) -> tuple[str, ...]:
    """``support_id`` and everything under it down to the table (ids; the table last)."""
    chain: list[str] = []
    current = support_id
    while current not in (TABLE, HOLDER) and current not in chain:
        chain.append(current)
        current = scene.get(current).support
    return (*chain, TABLE)


def paper_steps(scene: Scene, paper: SceneObject, grasp: PaperGrasp, *, place: Pose2D,
                support_id: str,
                params: PaperGraspParams = DEFAULT_PAPER_GRASP_PARAMS) -> tuple[SketchStep, ...]:
    """Grasp ``paper`` with ``grasp``, carry it, lay it down at ``place`` on ``support_id``.

    The sheet turns with the wrist by the smaller rotation taking its yaw to
    ``place.yaw_rad`` (mod 180°); the TCP goes where the grasp point lands when the
    sheet's centre is at ``place``, after the lay-down (module docstring) from where the
    far edge belongs. Every contact of the fingertips with the sheet's old and new
    supports and with whatever lies under them is declared.
    """
    p = params
    tip = open_tip(p.gripper)
    support_top_z_m = (scene.table.top_z_m if support_id == TABLE
                       else scene.get(support_id).top_z_m)
    turn = wrap_angle(2.0 * (place.yaw_rad - paper.pose.yaw_rad)) / 2.0
    c, s = math.cos(turn), math.sin(turn)
    offset = grasp.point_xy_m - paper.pose.xy
    place_xy = place.xy + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
    place_yaw = grasp.yaw_rad + turn
    far = -np.array([c * grasp.edge_normal_xy[0] - s * grasp.edge_normal_xy[1],
                     s * grasp.edge_normal_xy[0] + c * grasp.edge_normal_xy[1]])
    hang_m = hanging_length_m(paper, p)
    # Released over the grasp point: opening, the inner fingertip sweeps the fold's inner
    # leg and the laid part with it back out toward the far side, as closing drew them
    # in, and the leg falls flat that way too: the release point is moved the measured
    # lay-out (release_offset_m) toward the grasped edge.
    release_xy = place_xy - p.release_offset_m * far
    # The lay-down is one 45° line from the carry height to the release point, so the
    # hanging sheet's bottom touches the support while the hand moves away from the far
    # side and trails behind it (bending toward the far side), about the hanging length
    # from the release point, where the far part belongs.
    release_z_m = support_top_z_m + paper.size.height_m + p.lay_end_height_m
    carry_z_m = max(paper.z_m, support_top_z_m) + hang_m + p.carry_clearance_m
    start_xy = release_xy + (carry_z_m - release_z_m) * far
    gx, gy = (float(v) for v in grasp.point_xy_m)
    rx, ry = (float(v) for v in release_xy)
    sx, sy = (float(v) for v in start_xy)
    # The open fingertips' lowest points (lift_m above the TCP plane, where the straight
    # tips are) press_depth_m below the sheet's top.
    press_z_m = paper.top_z_m - tip.lift_m - p.press_depth_m
    T_above = top_down(x_m=gx, y_m=gy, z_m=press_z_m + p.approach_height_m,
                       yaw_rad=grasp.yaw_rad)
    T_press = top_down(x_m=gx, y_m=gy, z_m=press_z_m, yaw_rad=grasp.yaw_rad)
    T_lift = top_down(x_m=gx, y_m=gy, z_m=carry_z_m, yaw_rad=grasp.yaw_rad)
    T_over = top_down(x_m=sx, y_m=sy, z_m=carry_z_m, yaw_rad=place_yaw)
    T_laid = top_down(x_m=rx, y_m=ry, z_m=release_z_m, yaw_rad=place_yaw)
    T_away = top_down(x_m=rx, y_m=ry, z_m=release_z_m + p.approach_height_m,
                      yaw_rad=place_yaw)
    fingers = "finger_*"
    at_grasp = AllowedContacts.of((fingers, paper.id),
                                  *((fingers, below) for below in supports_below(scene,
                                                                                 paper.support)))
    holding = AllowedContacts.of((fingers, paper.id))
    at_place = AllowedContacts.of((fingers, paper.id),
                                  *((fingers, below) for below in supports_below(scene,
                                                                                 support_id)))
    return (
        Grip("open", label="open over the sheet"),
        MoveTo(T_above, label="above the paper grasp point"),
        MoveLinear(T_press, label="press the open fingertips on the sheet", allowed=at_grasp),
        Grip("close", label="close: the sheet buckles up between the fingertips"),
        MoveLinear(T_lift, label="lift the sheet clear of its support", allowed=at_grasp),
        MoveTo(T_over, label="carry the sheet over beyond where its far edge belongs",
               allowed=holding),
        MoveLinear(T_laid, label="lay the sheet down (45°, away from its far side)",
                   allowed=at_place, speed_fraction=p.lay_speed_fraction),
        Grip("open", label="open: the fold falls open onto the support"),
        MoveLinear(T_away, label="withdraw up", allowed=at_place),
    )


def beneath_sheets(scene: Scene, support_id: str) -> tuple[str, ...]:
    """What lies under ``support_id`` while it is a sheet thinner than ``THIN_SUPPORT_M``:
    fingers allowed to touch the sheet touch, within the collision margin, whatever the
    0.1 mm sheets lie on (the next sheet, a book or the table)."""
    below: list[str] = []
    current = support_id
    while current not in (TABLE, HOLDER):
        sheet = scene.get(current)
        if sheet.kind is not Kind.PAPER or sheet.size.height_m > THIN_SUPPORT_M:
            break
        current = sheet.support
        if current == HOLDER:
            break
        below.append(current)
    return tuple(below)


def _grasp_name(paper: SceneObject, grasp: PaperGrasp, params: PaperGraspParams) -> str:
    c, s = math.cos(paper.pose.yaw_rad), math.sin(paper.pose.yaw_rad)
    side = "+y" if float(grasp.edge_normal_xy @ np.array([-s, c])) > 0 else "-y"
    flipped = abs(wrap_angle(grasp.yaw_rad
                             - math.atan2(grasp.edge_normal_xy[1], grasp.edge_normal_xy[0]))) > 1
    return (f"grasp {params.grasp_position_m * 1000:.0f} mm in from the {side} long edge, "
            f"wrist {'turned 180°' if flipped else 'as built'}")
