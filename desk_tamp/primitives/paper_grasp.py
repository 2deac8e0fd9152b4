"""Paper grasp by bending the sheet against its support; place it on the stack or set it aside.

The paper's contact grasp applied to a sheet (Section III-B, Fig. "paper grasping"): the
open gripper comes down at a long-edge midpoint of the sheet, ``PaperGraspParams.grasp_position_m``
(70 mm, the paper's choice for 60–80 GSM) in from the edge, the fingers closing along
the sheet's short direction. It presses the fingertips on the sheet and closes; the
sheet buckles up between the fingertips and is held. It is lifted, carried, lowered
onto its new support and released.

Where the sheet goes (a modelling choice, stated here and kept by ``result_scene``):

- ``place-paper``: *centred* on the target sheet with the target's yaw. The original
  placed the sheet "near the book's far edge, aligned with the book's yaw"; centring
  keeps the whole sheet's weight over the book (a letter sheet is larger than the
  books) and is what the stack's neatness asks for.
- ``set-paper-aside``: back on the table, square with the desk, at the nearest free
  spot that lies on the table, clear of every other object and the pen holder, and in
  the arm's reach.

Reading of the grasp position: the paper's "grasping position x" is taken as the
distance from the sheet's edge to the TCP (the point between the fingertips). The
paper's remark that x is capped by the gripper's opening (90 mm) suggests it may
instead be measured to the inner fingertip, with the outer one at the edge; the
parameter is the single place to change if that reading is adopted.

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
from desk_tamp.errors import DeskTampError, InputError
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

    ``grasp_position_m``: grasp position x, from the long edge's midpoint inward to the TCP
    (the paper's 70 mm, chosen for 60–80 GSM paper; the critical thickness peaks at
    120 GSM at 90 mm); ``press_depth_m``: how far below the sheet's top the straight-finger
    TCP is sent, so the soft fingertips press on the sheet (the support stops them);
    ``lift_height_m``: lift above the sheet's support after closing (the original's
    contact-grasp lift, 0.15 m); ``approach_height_m``: approach and withdraw distance
    above the grasp and release poses (the original's 0.10 m).
    """

    grasp_position_m: float = 0.070
    press_depth_m: float = 0.002
    lift_height_m: float = 0.15
    approach_height_m: float = PAPER_APPROACH_HEIGHT_M

    def __post_init__(self) -> None:
        for name in ("grasp_position_m", "lift_height_m", "approach_height_m"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"PaperGraspParams.{name}", f"{getattr(self, name)}; valid: > 0")
        if not self.press_depth_m >= 0.0:
            raise InputError("PaperGraspParams.press_depth_m",
                             f"{self.press_depth_m}; valid: >= 0")


DEFAULT_PAPER_GRASP_PARAMS = PaperGraspParams()


class PaperGraspError(DeskTampError):
    """A paper action names a missing object or objects of the wrong kind."""


@dataclass(frozen=True)
class PaperGrasp:
    """One grasp of a sheet: the TCP point (base frame, m) and closing yaw (rad)."""

    point_xy_m: NDArray[np.float64]
    yaw_rad: float
    edge_normal_xy: NDArray[np.float64]


def paper_grasps(paper: SceneObject, *, grasp_position_m: float) -> list[PaperGrasp]:
    """The sheet's grasps, best first: long edge nearer the robot base, then wrist turn.

    Each long edge gives two grasps (closing yaw along the edge normal, and turned 180°).
    """
    c, s = math.cos(paper.pose.yaw_rad), math.sin(paper.pose.yaw_rad)
    grasps: list[tuple[float, float, PaperGrasp]] = []
    for normal in (np.array([-s, c]), np.array([s, -c])):
        edge = paper.pose.xy + 0.5 * paper.size.width_m * normal
        point = edge - grasp_position_m * normal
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
    pressed = sheets_pressed_through(scene, paper.support,
                                     fingertip_z_m=paper.top_z_m - params.press_depth_m)
    through = sheets_pressed_through(scene, target.id,
                                     fingertip_z_m=target.top_z_m + paper.size.height_m)
    for grasp in paper_grasps(paper, grasp_position_m=params.grasp_position_m):
        yield Sketch(action=step,
                     variant=f"{_grasp_name(paper, grasp, params)}, centred on {target.id}",
                     steps=paper_steps(paper, grasp, place=place, support_id=target.id,
                                       support_top_z_m=target.top_z_m, params=params,
                                       pressed_through=pressed, place_through=through),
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
    spots = aside_spots(scene, paper, grasp_position_m=params.grasp_position_m)
    if not spots:
        # Wider: the same search on a grid half as coarse (finds gaps the grid straddled).
        spots = aside_spots(scene, paper, grasp_position_m=params.grasp_position_m,
                            grid_step_m=ASIDE_GRID_STEP_M / 2)
    if not spots:
        yield Rejection(action=step, reason=(
            f"no free table spot for {paper.id} ({paper.size.length_m * 1000:.0f} x "
            f"{paper.size.width_m * 1000:.0f} mm, square with the desk, "
            f"{ASIDE_CLEARANCE_M * 1000:.0f} mm clear of everything, in reach)"))
        return
    grasps = paper_grasps(paper, grasp_position_m=params.grasp_position_m)
    pressed = sheets_pressed_through(scene, paper.support,
                                     fingertip_z_m=paper.top_z_m - params.press_depth_m)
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
                             steps=paper_steps(paper, grasp, place=spot, support_id=TABLE,
                                               support_top_z_m=scene.table.top_z_m,
                                               params=params, pressed_through=pressed),
                             result_scene=result, carried=paper.id)


def aside_spots(scene: Scene, paper: SceneObject, *,
                grasp_position_m: float = DEFAULT_PAPER_GRASP_PARAMS.grasp_position_m,
                grid_step_m: float = ASIDE_GRID_STEP_M) -> list[Pose2D]:
    """Up to ``ASIDE_SPOTS`` free table spots for ``paper``, nearest its current centre first,
    on a grid of ``grid_step_m`` (m).

    A spot's footprint (yaw square with the desk, the choice nearer the sheet's yaw
    first) lies on the table at least ``ASIDE_EDGE_MARGIN_M`` in from its edge, at least
    ``ASIDE_CLEARANCE_M`` from every other object not in the holder and from the pen
    holder, and outside the base keep-out; the grasp points of the laid-down sheet are
    within the arm's reach (``UR5E_REACH_M`` from the base axis).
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
    # Every grasp point of the laid-down sheet must be in reach, not just its centre.
    reach = UR5E_REACH_M - abs(0.5 * paper.size.width_m - grasp_position_m)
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


def _spot_ok(footprint: NDArray[np.float64], outline: NDArray[np.float64],
             others: list[NDArray[np.float64]]) -> bool:
    if not contains_polygon(outline, footprint, tol_m=-ASIDE_EDGE_MARGIN_M):
        return False
    base = np.zeros(2)
    if contains_point(footprint, base) or min(
            point_segment_distance(base, a, b) for a, b in edges(footprint)) < BASE_KEEPOUT_M:
        return False
    return all(polygon_distance(footprint, other) >= ASIDE_CLEARANCE_M for other in others)


def paper_steps(paper: SceneObject, grasp: PaperGrasp, *, place: Pose2D, support_id: str,
                support_top_z_m: float,
                params: PaperGraspParams = DEFAULT_PAPER_GRASP_PARAMS,
                pressed_through: tuple[str, ...] = (),
                place_through: tuple[str, ...] = ()) -> tuple[SketchStep, ...]:
    """Grasp ``paper`` with ``grasp``, carry it, release it at ``place`` on ``support_id``.

    The sheet turns with the wrist by the smaller rotation taking its yaw to
    ``place.yaw_rad`` (mod 180°); the TCP goes where the grasp point lands when the
    sheet's centre is at ``place``. ``support_top_z_m`` is the new support's top (m).
    ``pressed_through`` and ``place_through``: what lies under the sheet's support, and
    under the new support, close enough below the fingertips to be touched through the
    sheets (:func:`sheets_pressed_through`).
    """
    turn = wrap_angle(2.0 * (place.yaw_rad - paper.pose.yaw_rad)) / 2.0
    c, s = math.cos(turn), math.sin(turn)
    offset = grasp.point_xy_m - paper.pose.xy
    place_xy = place.xy + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
    place_yaw = grasp.yaw_rad + turn
    gx, gy = (float(v) for v in grasp.point_xy_m)
    px, py = (float(v) for v in place_xy)
    p = params
    T_above = top_down(x_m=gx, y_m=gy, z_m=paper.z_m + p.approach_height_m, yaw_rad=grasp.yaw_rad)
    T_press = top_down(x_m=gx, y_m=gy, z_m=paper.top_z_m - p.press_depth_m, yaw_rad=grasp.yaw_rad)
    T_lift = top_down(x_m=gx, y_m=gy, z_m=paper.z_m + p.lift_height_m, yaw_rad=grasp.yaw_rad)
    T_over = top_down(x_m=px, y_m=py, z_m=support_top_z_m + p.lift_height_m, yaw_rad=place_yaw)
    T_release = top_down(x_m=px, y_m=py, z_m=support_top_z_m + paper.size.height_m,
                         yaw_rad=place_yaw)
    T_away = top_down(x_m=px, y_m=py, z_m=support_top_z_m + p.approach_height_m,
                      yaw_rad=place_yaw)
    fingers = "finger_*"
    at_grasp = AllowedContacts.of((fingers, paper.id), (fingers, paper.support),
                                  *((fingers, s) for s in pressed_through))
    holding = AllowedContacts.of((fingers, paper.id))
    at_place = AllowedContacts.of((fingers, paper.id), (fingers, support_id),
                                  *((fingers, s) for s in place_through))
    return (
        Grip("open", label="open over the sheet"),
        MoveTo(T_above, label="above the paper grasp point"),
        MoveLinear(T_press, label="press the fingertips on the sheet", allowed=at_grasp),
        Grip("close", label="close: the sheet buckles up between the fingertips"),
        MoveLinear(T_lift, label="lift the sheet", allowed=at_grasp),
        MoveTo(T_over, label="carry the sheet over its new place", allowed=holding),
        MoveLinear(T_release, label="lower the sheet onto its new support", allowed=at_place),
        Grip("open", label="release the sheet"),
        MoveLinear(T_away, label="withdraw up", allowed=at_place),
    )


def sheets_pressed_through(scene: Scene, support_id: str, *,
                           fingertip_z_m: float) -> tuple[str, ...]:
    """What lies under ``support_id`` within ``THIN_SUPPORT_M`` below fingertips at
    ``fingertip_z_m`` (m): the sheets, book or table pressed on through a thin stack.

    Fingertips pressing on a sheet that lies on other sheets touch, within the collision
    margin, whatever those 0.1 mm sheets lie on; this is the contact grasp's rule
    (:func:`~desk_tamp.primitives.contact_grasp.pressed_surfaces`) applied under the
    sheet's support.
    """
    if support_id in (TABLE, HOLDER):
        return ()
    below: list[str] = []
    for surface in scene.supports_chain(support_id):
        if surface == HOLDER:
            break
        top = scene.table.top_z_m if surface == TABLE else scene.get(surface).top_z_m
        if fingertip_z_m - top > THIN_SUPPORT_M:
            break
        below.append(surface)
    return tuple(below)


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
