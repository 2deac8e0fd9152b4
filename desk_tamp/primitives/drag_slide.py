"""Sliding a ruler off a sheet by pressing on it and dragging it (ours, for ``slide-off-paper``).

Pushed at its 2 mm side, a ruler lying on paper is hard to reach: a fingertip low enough to
meet that side also meets the sheet (Bullet's contact envelope round the fingers is ~1 mm),
and pushes the sheet along with the ruler (measured in C311: the sheet travelled 0.15 m with
the ruler, which stayed on it). Pressed from above and dragged, the ruler moves with the
fingers and the sheet stays: with the fingertips pressing down with N, the fingertip holds
the ruler with mu_fr N (silicone on acrylic, 0.7), the ruler pulls on the sheet with at most
mu_rp (N + W_r) (acrylic on paper, 0.32) and the sheet holds to the table with
mu_pt (N + W_r + W_p) (paper on laminate, 0.44): mu_fr N > mu_rp (N + W_r) for any
N > 0.12 N, and mu_pt > mu_rp always (the coefficients are
:mod:`desk_tamp.sim.materials`' pair values). In the simulation this needs the press
sub-steps of :mod:`desk_tamp.sim.precision`: at the plain step the pressed ruler sank
0.9 mm into the sheet's 1 mm collision strips, caught their edges and dragged the sheet
48 mm along (C311, seed 0).

The fingers close in the air (the tips meet, a 2 x 2 bundle about 16 mm across the closing
direction and 46 mm along the pair pitch), closing across the ruler, so every tip lands on
it; the TCP comes down to ``PRESS_DEPTH_M`` below the ruler's top (the fingers' axial
springs press: ~1.2 N a finger at 2 mm), drags along the slide and lifts.
"""

from __future__ import annotations

import math

from desk_tamp.collision.allowed import AllowedContacts
from desk_tamp.primitives.base import (
    SHORT_APPROACH_HEIGHT_M,
    SLOW_DESCENT_M,
    Grip,
    MoveLinear,
    MoveTo,
    SketchStep,
    top_down,
)
from desk_tamp.primitives.contact_grasp import FINGERS
from desk_tamp.scene.model import Scene, SceneObject

PRESS_DEPTH_M = 0.002
"""How far below the ruler's top the (straight-finger) TCP is sent: the sprung fingertips
stop on the ruler and press on it."""
LIFT_M = 0.08
"""Straight lift after the drag."""


def drag_steps(scene: Scene, obj: SceneObject, *, vector_xy_m: tuple[float, float],
               yaw_rad: float) -> tuple[SketchStep, ...]:
    """Close, come down on ``obj``'s centroid, press, drag it by ``vector_xy_m`` (m), lift.

    ``yaw_rad`` is the closing direction (across the ruler: its yaw ± 90°).
    """
    x, y = (float(v) for v in obj.pose.xy)
    dx, dy = vector_xy_m
    z_press = obj.top_z_m - PRESS_DEPTH_M
    surfaces = scene.supports_chain(obj.id)
    pressing = AllowedContacts.of((FINGERS, obj.id), *((FINGERS, s) for s in surfaces))

    def pose(px: float, py: float, z: float):
        return top_down(x_m=px, y_m=py, z_m=z, yaw_rad=yaw_rad)

    return (
        Grip("close", label="close the fingers into a bundle"),
        MoveTo(pose(x, y, obj.top_z_m + SHORT_APPROACH_HEIGHT_M), label=f"above {obj.id}"),
        MoveLinear(pose(x, y, obj.top_z_m + SLOW_DESCENT_M), label=f"down near {obj.id}",
                   allowed=pressing),
        MoveLinear(pose(x, y, z_press), label=f"press the fingertips on {obj.id}",
                   allowed=pressing),
        MoveLinear(pose(x + dx, y + dy, z_press),
                   label=f"drag {obj.id} {math.hypot(dx, dy):.3f} m", allowed=pressing),
        MoveLinear(pose(x + dx, y + dy, z_press + LIFT_M), label="lift clear",
                   allowed=pressing),
    )
