"""An independent read of the simulator: does the desk meet its goal, by plain geometry?

The verdict of a rollout (:func:`desk_tamp.execution.judge.judge`) grounds the state read back
by :mod:`desk_tamp.sim.readback`. This module checks the same goal atoms another way,
straight from pybullet's body states and the template sizes, sharing no code with the
read-back, so a bug in either shows up as a disagreement:

- ``in-holder x``: the lower end of ``x``'s long axis (its centre for a short, squat
  object) lies inside the cup: within the cup's inner radius of its axis and below the
  rim, above the table top;
- ``in-stack x``: ``x``'s centre lies over another sheet or book (inside its footprint
  read from its body) and above that one's centre;
- ``neat x``: ``x``'s yaw is square with the sheet it lies over (mod 180°) or, on the
  table, with the table's axes (mod 90°), within the grounding's ALIGN_TOL_RAD;
- any object whose centre fell below the table top, or left its outline, fails every
  atom that names it.

Frames: base frame (m, rad). Paper: its strips' mean centre and mean x axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from desk_tamp.geometry import contains_point, rectangle, right_triangle, wrap_angle
from desk_tamp.scene.model import Category, Kind
from desk_tamp.sim.holder import holder_inner_radius_m
from desk_tamp.sim.world import SimWorld
from desk_tamp.symbolic.grounding import ALIGN_TOL_RAD, ground
from desk_tamp.symbolic.names import pddl_name
from desk_tamp.symbolic.pddl import atom_text

FALLEN_M = 0.02
"""A centre this far below the table top is off the table (m)."""


@dataclass(frozen=True)
class Body:
    """One object's state from pybullet: centre (m), long (x) axis unit vector, yaw (rad)."""

    id: str
    centre_m: np.ndarray
    x_axis: np.ndarray
    yaw_rad: float


@dataclass(frozen=True)
class CrossCheck:
    """The independent verdict: tidy when every goal atom holds; the atoms that do not."""

    tidy: bool
    failed: tuple[str, ...]

    def record(self) -> dict[str, object]:
        """JSON-ready."""
        return {"tidy": self.tidy, "failed": list(self.failed)}


def read_bodies(world: SimWorld) -> dict[str, Body]:
    """Every object's centre and orientation, straight from pybullet."""
    bc = world.sim.bc
    out = {}
    for oid, so in world.objects.items():
        centres, axes = [], []
        for link in so.link_indices:
            if link < 0:
                pos, quat = bc.getBasePositionAndOrientation(so.body_id)
            else:
                state = bc.getLinkState(so.body_id, link)
                pos, quat = state[0], state[1]
            rot = np.array(bc.getMatrixFromQuaternion(quat)).reshape(3, 3)
            origin = np.asarray(so.origin_in_body_m) if link < 0 else np.zeros(3)
            centres.append(np.asarray(pos) + rot @ origin)
            axes.append(rot[:, 0])
        axis = np.sum(axes, axis=0)
        axis /= max(float(np.linalg.norm(axis)), 1e-12)
        out[oid] = Body(oid, np.mean(centres, axis=0), axis,
                        math.atan2(float(axis[1]), float(axis[0])))
    return out


def _footprint(world: SimWorld, body: Body) -> np.ndarray:
    obj = world.scene.get(body.id)
    s = obj.size
    local = (right_triangle(s.length_m, s.width_m) if obj.kind is Kind.TRIANGLE_RULER
             else rectangle(s.length_m, s.width_m))
    c, si = math.cos(body.yaw_rad), math.sin(body.yaw_rad)
    pts = np.asarray(local)
    return np.column_stack([body.centre_m[0] + c * pts[:, 0] - si * pts[:, 1],
                            body.centre_m[1] + si * pts[:, 0] + c * pts[:, 1]])


def _sheet_below(world: SimWorld, bodies: dict[str, Body], body: Body) -> Body | None:
    """The highest sheet (book or paper) whose footprint holds ``body``'s centre, below it."""
    best = None
    for other in bodies.values():
        if other.id == body.id or world.scene.get(other.id).category is not Category.DEFORMABLE:
            continue
        if other.centre_m[2] >= body.centre_m[2]:
            continue
        if contains_point(_footprint(world, other), body.centre_m[:2]) and (
                best is None or other.centre_m[2] > best.centre_m[2]):
            best = other
    return best


def _in_holder(world: SimWorld, body: Body) -> bool:
    holder = world.scene.holder
    top = world.scene.table.top_z_m
    length = world.scene.get(body.id).size.length_m
    ends = [body.centre_m + sign * 0.5 * length * body.x_axis for sign in (-1.0, 1.0)]
    low = min(ends, key=lambda p: p[2]) if abs(body.x_axis[2]) > 0.5 else body.centre_m
    inside = math.hypot(low[0] - holder.x_m, low[1] - holder.y_m) < holder_inner_radius_m(holder)
    return inside and top - 0.005 < low[2] < top + holder.height_m


def crosscheck(world: SimWorld) -> CrossCheck:
    """Check the world's goal (its template scene's) against pybullet's body states."""
    scene = world.scene
    goal = ground(scene).goal
    bodies = read_bodies(world)
    by_name = {pddl_name(oid): oid for oid in bodies}
    top = scene.table.top_z_m
    fallen = {oid for oid, b in bodies.items()
              if b.centre_m[2] < top - FALLEN_M
              or not contains_point(scene.table.outline_m, b.centre_m[:2])}
    failed = []
    for atom in sorted(goal):
        predicate, name = atom[0], atom[1]
        oid = by_name.get(name)
        if oid is None or oid in fallen:
            failed.append(atom_text(atom))
            continue
        body = bodies[oid]
        if predicate == "in-holder":
            ok = _in_holder(world, body)
        elif predicate == "in-stack":
            ok = _sheet_below(world, bodies, body) is not None
        elif predicate == "neat":
            below = _sheet_below(world, bodies, body)
            if below is None:
                diff = wrap_angle(4.0 * (body.yaw_rad - scene.table.axis_yaw_rad)) / 4.0
            else:
                diff = wrap_angle(2.0 * (body.yaw_rad - below.yaw_rad)) / 2.0
            ok = abs(diff) <= ALIGN_TOL_RAD
        else:
            ok = False  # a goal this check cannot read is never confirmed
        if not ok:
            failed.append(atom_text(atom))
    return CrossCheck(tidy=not failed, failed=tuple(failed))
