"""Reading the simulated desk back into a Scene: poses, heights, supports, fallen objects.

Supports are inferred from geometry alone, in this order for each object:

- OFF_TABLE: its centre is outside the table outline, or its underside is more than
  :data:`FALLEN_DROP_M` below the table top (it fell to the floor).
- HOLDER: its lowest point is inside the cup: within the cup's inner radius of its axis
  (or up to :data:`WALL_SINK_M` into the wall, the object's centre over the cup) and
  below the rim by at least :data:`RIM_DEPTH_M` (an object standing or leaning in
  the cup; a long ruler leaning on the rim has its centre outside the cup's radius, and
  a pen lying across the rim has no point inside), and its underside is above the table
  top (less :data:`SUPPORT_TOL_M`).
- ON_OBJECT: a book or paper whose footprint (read-back pose, template size) contains
  the object's centre, whose top is within :data:`SUPPORT_TOL_M` of the object's
  underside, and whose own underside is at least :data:`MIN_STACK_STEP_M` lower (so two
  sheets can never support each other); the highest such top wins.
- TABLE: its underside is within :data:`SUPPORT_TOL_M` of the table top.
- UNSUPPORTED: none of these (in the air, leaning, held). In the read-back Scene such an
  object gets the support that is under its centre and below its underside (the
  highest), else the table, so the Scene stays well formed; the readout keeps
  ``support=None``.

The tolerance is 3 mm: Bullet's contacts rest a body up to ~0.1 mm into its support,
a paper's collision strips are 1 mm thick against the real 0.1 mm, and a book's
cover or a lying pen may rest a millimetre high on a sheet's edge.

A book's spine is reported where the simulator built it (the ground truth a perfect
perception would see). The Scene is built from the model classes directly
(``desk_tamp.scene.io`` would reject a physical state: objects overlapping by a
millimetre after a push, say); sizes, kinds and grammage come from the world's template
scene, ``z_m`` is the measured underside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from desk_tamp.geometry import Pose2D, contains_point, rectangle, right_triangle
from desk_tamp.scene.io import SUPPORT_TOL_M, SUPPORTING_KINDS
from desk_tamp.scene.model import HOLDER, TABLE, Kind, PenHolder, Scene, SceneObject
from desk_tamp.sim.holder import holder_inner_radius_m
from desk_tamp.sim.paper import COLLISION_THICKNESS_M
from desk_tamp.sim.world import SimObject, SimWorld, sim_height_m

FALLEN_DROP_M = 0.01
"""An underside this far below the table top means the object fell (m)."""
RIM_DEPTH_M = 0.01
"""An object whose lowest point is this far below the rim, inside the cup, is in it (m)."""
WALL_SINK_M = 0.003
"""A lowest point this far into the cup's wall counts as inside when the object's centre
is over the cup (m): a triangle ruler's sharp corner sinks up to 2.6 mm into what it
rests on (its convex hull's contacts, :mod:`desk_tamp.sim.objects`; measured: a 30°
corner in the cup's floor-wall corner read 43.5-44.1 mm from the axis of a 42 mm cup,
2.6 mm below the table top). With its centre over the cup it went in from above; an
object outside leaning on the wall has its centre outside."""
MIN_STACK_STEP_M = 0.00025
"""A support's underside must be at least this much lower than the object's (m)."""


class Placement(StrEnum):
    """Where a read-back object rests."""

    TABLE = "table"
    ON_OBJECT = "on_object"
    HOLDER = "holder"
    OFF_TABLE = "off_table"
    UNSUPPORTED = "unsupported"


@dataclass(frozen=True)
class ObjectReadout:
    """One object's simulated state (base frame, m, rad).

    ``pose`` is the footprint bounding-box centre projected on the table plane and the
    yaw of the object's x axis; ``z_bottom_m`` its lowest point; ``top_z_m`` its highest;
    ``tilt_rad`` the angle of its z axis from vertical (a paper's: its centre strip's);
    ``support`` the supporting object's id, "table" or "holder" (None when unsupported
    or off the table).
    """

    id: str
    pose: Pose2D
    z_bottom_m: float
    top_z_m: float
    tilt_rad: float
    placement: Placement
    support: str | None


@dataclass(frozen=True)
class SimState:
    """The read-back desk: every object's readout, the Scene of those still on the table
    (or in the holder), the ids of objects that fell off, and of those resting on nothing
    (held by the gripper, in the air, leaning): their Scene support is only a stand-in."""

    time_s: float
    objects: tuple[ObjectReadout, ...]
    scene: Scene
    off_table: tuple[str, ...]
    unsupported: tuple[str, ...] = ()

    def get(self, object_id: str) -> ObjectReadout:
        """The readout of one object (KeyError if absent)."""
        for r in self.objects:
            if r.id == object_id:
                return r
        raise KeyError(object_id)


@dataclass(frozen=True)
class _Measured:
    pose: Pose2D
    bottom: float
    top: float
    tilt: float
    lowest_xy: tuple[float, float] = (math.nan, math.nan)


def _rotation(bc, quaternion) -> np.ndarray:
    return np.array(bc.getMatrixFromQuaternion(quaternion)).reshape(3, 3)


def _local_corners(template: SceneObject, height_m: float) -> np.ndarray:
    """Corners of a box or prism solid in its object frame (m)."""
    s = template.size
    if template.kind is Kind.TRIANGLE_RULER:
        footprint = np.asarray(right_triangle(s.length_m, s.width_m))
    else:
        footprint = np.asarray(rectangle(s.length_m, s.width_m))
    h = height_m / 2.0
    return np.array([[x, y, z] for z in (-h, h) for x, y in footprint])


def _measure_rigid(world: SimWorld, so: SimObject, template: SceneObject) -> _Measured:
    bc = world.sim.bc
    com, quat = bc.getBasePositionAndOrientation(so.body_id)
    rot = _rotation(bc, quat)
    origin = np.asarray(com) + rot @ np.asarray(so.origin_in_body_m)
    if template.kind is Kind.PEN:
        radius = sim_height_m(template) / 2.0
        ends = np.array([[-template.size.length_m / 2.0, 0.0, 0.0],
                         [template.size.length_m / 2.0, 0.0, 0.0]]) @ rot.T + origin
        # Lowest point of a cylinder: its lower end's rim.
        axis = rot[:, 0]
        rim = radius * math.sqrt(max(0.0, 1.0 - axis[2] ** 2))
        bottom, top = float(ends[:, 2].min() - rim), float(ends[:, 2].max() + rim)
        low = ends[int(np.argmin(ends[:, 2]))]
    else:
        corners = _local_corners(template, sim_height_m(template)) @ rot.T + origin
        bottom, top = float(corners[:, 2].min()), float(corners[:, 2].max())
        low = corners[int(np.argmin(corners[:, 2]))]
    yaw = math.atan2(rot[1, 0], rot[0, 0])
    tilt = math.acos(max(-1.0, min(1.0, float(rot[2, 2]))))
    return _Measured(Pose2D(float(origin[0]), float(origin[1]), yaw), bottom, top, tilt,
                     (float(low[0]), float(low[1])))


def _measure_paper(world: SimWorld, so: SimObject) -> _Measured:
    bc = world.sim.bc
    states = []
    for link in so.link_indices:
        if link < 0:
            states.append(bc.getBasePositionAndOrientation(so.body_id))
        else:
            st = bc.getLinkState(so.body_id, link)
            states.append((st[0], st[1]))
    centres = np.array([s[0] for s in states])
    rots = [_rotation(bc, s[1]) for s in states]
    x_axes = np.array([r[:, 0] for r in rots])
    mean_x = x_axes.sum(axis=0)
    yaw = math.atan2(float(mean_x[1]), float(mean_x[0]))
    centre = centres.mean(axis=0)
    middle = len(states) // 2
    half = COLLISION_THICKNESS_M / 2.0
    if len(states) % 2 == 0:
        mid_z = 0.5 * (centres[middle - 1, 2] + centres[middle, 2])
    else:
        mid_z = centres[middle, 2]
    tilt = math.acos(max(-1.0, min(1.0, float(rots[middle][2, 2]))))
    return _Measured(Pose2D(float(centre[0]), float(centre[1]), yaw), float(mid_z - half),
                     float(centres[:, 2].max() + half), tilt)


def _footprint(template: SceneObject, pose: Pose2D) -> np.ndarray:
    s = template.size
    local = (right_triangle(s.length_m, s.width_m) if template.kind is Kind.TRIANGLE_RULER
             else rectangle(s.length_m, s.width_m))
    return pose.to_world(local)


def _lowest_in_cup(m: _Measured, holder: PenHolder) -> bool:
    """Whether a body's lowest point lies within the cup's wall (see ``WALL_SINK_M``)."""
    low = math.hypot(m.lowest_xy[0] - holder.x_m, m.lowest_xy[1] - holder.y_m)
    if low < holder_inner_radius_m(holder):
        return True
    centre = math.hypot(m.pose.x_m - holder.x_m, m.pose.y_m - holder.y_m)
    return low < holder_inner_radius_m(holder) + WALL_SINK_M and centre < holder.radius_m


def read_state(world: SimWorld) -> SimState:
    """Read every object's pose, heights and support from the simulation now.

    Returns the readouts (scene order), the Scene of every object not off the table
    (template sizes, measured poses and undersides, inferred supports) and the ids of
    the objects off the table.
    """
    template = world.scene
    table = template.table
    holder = template.holder
    measured: dict[str, _Measured] = {}
    for oid, so in world.objects.items():
        t = template.get(oid)
        measured[oid] = (_measure_paper(world, so) if t.kind is Kind.PAPER
                         else _measure_rigid(world, so, t))
    footprints = {oid: _footprint(template.get(oid), m.pose) for oid, m in measured.items()}

    off = [oid for oid, m in measured.items()
           if not contains_point(table.outline_m, m.pose.xy)
           or m.bottom < table.top_z_m - FALLEN_DROP_M]
    readouts: list[ObjectReadout] = []
    scene_objects: list[SceneObject] = []
    for oid, m in measured.items():
        t = template.get(oid)
        centre = m.pose.xy
        below = [(measured[j].top, j) for j in measured
                 if j != oid and j not in off and template.get(j).kind in SUPPORTING_KINDS
                 and measured[j].bottom <= m.bottom - MIN_STACK_STEP_M
                 and measured[j].top <= m.bottom + SUPPORT_TOL_M
                 and contains_point(footprints[j], centre)]
        support: str | None
        if oid in off:
            placement, support = Placement.OFF_TABLE, None
        elif (_lowest_in_cup(m, holder)
              and table.top_z_m - SUPPORT_TOL_M < m.bottom
              < table.top_z_m + holder.height_m - RIM_DEPTH_M):
            placement, support = Placement.HOLDER, HOLDER
        elif below and max(below)[0] >= m.bottom - SUPPORT_TOL_M:
            placement, support = Placement.ON_OBJECT, max(below)[1]
        elif abs(m.bottom - table.top_z_m) <= SUPPORT_TOL_M:
            placement, support = Placement.TABLE, TABLE
        else:
            placement, support = Placement.UNSUPPORTED, None
        readouts.append(ObjectReadout(id=oid, pose=m.pose, z_bottom_m=m.bottom, top_z_m=m.top,
                                      tilt_rad=m.tilt, placement=placement, support=support))
        if placement is Placement.OFF_TABLE:
            continue
        scene_support = support if support is not None else (max(below)[1] if below else TABLE)
        scene_objects.append(SceneObject(id=oid, kind=t.kind, pose=m.pose, size=t.size,
                                         support=scene_support, z_m=m.bottom, gsm=t.gsm,
                                         angle_deg=t.angle_deg,
                                         spine=world.book_spines.get(oid)))
    scene = Scene(name=template.name, table=table, holder=holder, objects=tuple(scene_objects),
                  goal=template.goal, description=template.description)
    return SimState(time_s=world.sim.time_s, objects=tuple(readouts), scene=scene,
                    off_table=tuple(off),
                    unsupported=tuple(r.id for r in readouts
                                      if r.placement is Placement.UNSUPPORTED))
