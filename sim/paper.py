"""A sheet of paper as a chain of thin rigid strips joined by spring-loaded hinges.

A sheet is an articulated body: ``n`` strips, each the sheet's full length (its long
edge, the object's x) by ``width / n`` (at most :attr:`SimConfig.paper_strip_width_m`,
21 mm: 10 strips for A4), joined by revolute hinges whose axes run parallel to the long
edge. The sheet therefore bends across its width, which is how it buckles between the
fingertips of the paper grasp (a fold along the whole length: a sheet bends cheaply
only into developable shapes); it cannot bend along its length. The choice against
other strip widths and pybullet's cloth is measured in ``docs/paper-model.md``.

Stiffness. A plate's bending stiffness per unit width is D = E t³ / 12 (E the paper's
Young's modulus, t its thickness = grammage / 800 kg/m³). A hinge joining strips of
width w along a hinge of length L lumps the bending of one strip width:
k = D * L / w (N m / rad). 80 GSM office paper (t = 0.1 mm, E = 4 GPa) with 21 mm strips
gives k = 4.7e-3 N m / rad; k grows with grammage cubed.

Integration. A strip's inertia about its hinge is tiny (m w² / 3 = 7.3e-8 kg m² for
80 GSM, 21 mm), so the hinge's natural frequency sqrt(k / I) is ~250 rad/s and an
explicit spring torque -k θ at the 1/240 s step (ω dt ≈ 1, 2 at 15 mm) is marginal. A
torque computed outside the solver (even linearly implicitly, from the contact-free
mass matrix) also blows the chain up once the sheet is pinched between fingertips and
the table: the prediction ignores the contacts that hold the strips. The spring is therefore solved
*inside* the constraint solver, together with the contacts: each hinge carries a
position motor towards flat (0 rad) whose torque limit is set every step to the spring's
torque k |θ| (plus :data:`HINGE_HOLD_TORQUE_N_M`, so that a flat sheet stays flat). A
load bends the hinge until k |θ| balances it, so every static deflection is exactly the
spring's (tau = -k θ at rest); unloaded, the hinge returns towards flat at most at the
rate :data:`HINGE_RETURN_GAIN` per step, i.e. overdamped. The motor is a solver row, so
it is stable at any stiffness and any contact state.

Air drag. The motor damps each hinge's own fast mode but not the slow swing of a lifted
flap (~2 Hz), which rang for seconds and then wandered by ±1.5 mm. A real sheet's swing
is damped by the air; the sheet's links get pybullet's mass-proportional velocity
damping (force -m b v on every strip, b = :func:`air_drag_rate_per_s`), with b set so
that the drag equals the sheet's weight at its terminal velocity falling flat,
v_t = sqrt(2 (m/A) g / (ρ_air C_d)) (≈ 1.06 m/s for 80 GSM, b ≈ 9.3 /s). Real drag
is quadratic, so this linearisation overstates it at slower speeds (by ~3x at 0.3 m/s)
and applies it to in-plane sliding too (where it is 0.1-0.4 m/s² against ~4 m/s² of
table friction). It is explicit but stable (b dt = 0.04).

Solver accuracy. A 0.5 g strip pressed between a fingertip and the table converges only
with the multibody solver warm started (:mod:`desk_tamp.sim.warm_start`) and, while the
hand presses it, at half the step (:mod:`desk_tamp.sim.precision`). A resting sheet
sleeps (:func:`desk_tamp.sim.world.enable_sleeping`) and costs nothing; its hinge hook
then skips the motor update (the angles have not changed).

Thickness. The real sheet is 0.06-0.15 mm thick; the collision strips are
:data:`COLLISION_THICKNESS_M` thick, because Bullet's contact generation between a box
thinner than its ~0.1 mm contact slop and a falling pen or a sliding fingertip loses
contacts and lets bodies tunnel. 1 mm, not the earlier 0.5 mm: the tilted rim of an
open fingertip pressed and closed on a 0.5 mm strip sank through it to the table
(Bullet's residual penetration under a ~1.5 N point load on a 0.4-0.6 g strip), and
the fold then rose only by that interpenetration (with 4 sub-steps, the tips kept on
top of the 0.5 mm strip and the 80 GSM study lifted 0 of 5 sheets); on a 1 mm strip
with 4 sub-steps while pressed the outer fingertip catches the sheet's edge instead of
riding over it (``docs/paper-model.md``, "Why the scenes' sheets were not lifted"). It
still rests flat and stays put at the 1/240 s step (``tests/sim/test_paper.py``). The
mass is the real one (grammage times
area), spread evenly over the strips.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet

from desk_tamp.scene.model import Kind, SceneObject, paper_thickness_m
from desk_tamp.sim.materials import apply_friction, material_of, paper_mass_kg
from desk_tamp.sim.simulation import Simulation, per_substep_gain
from desk_tamp.viz.colours import COLOUR_OF_KIND

PAPER_YOUNGS_MODULUS_PA = 4.0e9
"""Office paper's Young's modulus, 3-5 GPa in the machine direction (4 GPa taken)."""
COLLISION_THICKNESS_M = 0.001
"""Thickness of the collision strips (m); see the module note (the real sheet is ~0.1 mm)."""
MIN_STRIPS = 3
HINGE_RETURN_GAIN = 0.1
"""Fraction of a hinge's angle the unloaded spring recovers per 1/240 s step (numerical:
the position motor's gain, rescaled per sub-step by
:func:`desk_tamp.sim.simulation.per_substep_gain`; a 42 ms time constant, overdamped)."""
HINGE_HOLD_TORQUE_N_M = 1e-5
"""Torque floor of the hinge motor (N m), the 80 GSM spring's torque at 1.5 mrad:
without it a flat hinge (k |θ| = 0) would have no torque to stay flat with."""
AIR_DENSITY_KG_M3 = 1.2
"""Air at 20 °C, sea level."""
FLAT_PLATE_DRAG_COEFFICIENT = 1.17
"""Drag coefficient of a flat plate broadside to the flow (Hoerner, Fluid-Dynamic Drag)."""


def air_drag_rate_per_s(gsm: float, *, gravity_m_s2: float = 9.81) -> float:
    """Linear air-drag rate b (1/s) of a sheet of ``gsm``: drag -m b v equals the weight at
    the terminal velocity of the sheet falling flat (see the module note)."""
    areal_density_kg_m2 = gsm / 1000.0
    v_terminal_m_s = math.sqrt(2.0 * areal_density_kg_m2 * gravity_m_s2
                               / (AIR_DENSITY_KG_M3 * FLAT_PLATE_DRAG_COEFFICIENT))
    return gravity_m_s2 / v_terminal_m_s


def bending_stiffness_n_m(gsm: float) -> float:
    """Plate bending stiffness per unit width D = E t³ / 12 (N m) of a sheet of ``gsm``."""
    t = paper_thickness_m(gsm)
    return PAPER_YOUNGS_MODULUS_PA * t ** 3 / 12.0


@dataclass(frozen=True)
class PaperLayout:
    """A sheet's chain: number of strips, strip width (m), strip mass (kg), and the
    hinge's stiffness (N m / rad)."""

    strips: int
    strip_width_m: float
    strip_mass_kg: float
    hinge_stiffness_n_m_rad: float


def paper_layout(obj: SceneObject, *, strip_width_m: float) -> PaperLayout:
    """The chain layout of a paper object: strips across its width, each at most
    ``strip_width_m`` (m) wide (:attr:`SimConfig.paper_strip_width_m`)."""
    if obj.kind is not Kind.PAPER or obj.gsm is None:
        raise ValueError(f"{obj.id}: not a paper with a grammage")
    n = max(MIN_STRIPS, math.ceil(obj.size.width_m / strip_width_m - 1e-9))
    w = obj.size.width_m / n
    m = paper_mass_kg(obj) / n
    k = bending_stiffness_n_m(obj.gsm) * obj.size.length_m / w
    return PaperLayout(strips=n, strip_width_m=w, strip_mass_kg=m, hinge_stiffness_n_m_rad=k)


class HingeSprings:
    """The step hook of one sheet: sets its hinge motors' torque limits to the springs'."""

    def __init__(self, sim: Simulation, body_id: int, layout: PaperLayout) -> None:
        self._sim = sim
        self._body = body_id
        self._joints = list(range(layout.strips - 1))
        self._k = layout.hinge_stiffness_n_m_rad
        n = len(self._joints)
        self._last_q: np.ndarray | None = None
        self._last_substeps = sim.substeps
        self._zeros = [0.0] * n
        self._velocity_gains = [1.0] * n

    def __call__(self) -> None:
        """Set this step's hinge motors: target flat, torque limit k |θ| (N m)."""
        bc = self._sim.bc
        q = np.array([s[0] for s in bc.getJointStates(self._body, self._joints)])
        substeps = self._sim.substeps
        if (self._last_q is not None and np.array_equal(q, self._last_q)
                and substeps == self._last_substeps):
            return  # unchanged (a sleeping sheet): the motors keep their last limits
        self._last_q = q
        self._last_substeps = substeps
        limit = self._k * np.abs(q) + HINGE_HOLD_TORQUE_N_M
        gain = per_substep_gain(HINGE_RETURN_GAIN, substeps)
        bc.setJointMotorControlArray(self._body, self._joints, pybullet.POSITION_CONTROL,
                                     targetPositions=self._zeros,
                                     targetVelocities=self._zeros,
                                     forces=limit.tolist(),
                                     positionGains=[gain] * len(self._joints),
                                     velocityGains=self._velocity_gains)


def build_paper(sim: Simulation, obj: SceneObject, *, position_m: tuple[float, float, float],
                yaw_rad: float, friction_scale: float) -> tuple[int, tuple[int, ...]]:
    """Create a flat sheet with its centre (mid-thickness) at ``position_m`` (world, m).

    Strip 0 (the base, link -1) lies along the sheet's -y edge; link ``i`` is strip
    ``i + 1``. Registers the sheet's hinge hook with ``sim``. Returns the body id and
    the link indices from the -y edge to the +y edge.
    """
    bc = sim.bc
    layout = paper_layout(obj, strip_width_m=sim.config.paper_strip_width_m)
    n, w = layout.strips, layout.strip_width_m
    half = [obj.size.length_m / 2.0, w / 2.0, COLLISION_THICKNESS_M / 2.0]
    colour = COLOUR_OF_KIND[Kind.PAPER]
    col = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
    vis = bc.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=colour)
    # A link's shapes are placed in its link (hinge) frame: shift them onto the strip.
    link_col = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half,
                                       collisionFramePosition=[0.0, w / 2.0, 0.0])
    link_vis = bc.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=colour,
                                    visualFramePosition=[0.0, w / 2.0, 0.0])
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    off = -obj.size.width_m / 2.0 + w / 2.0
    base = (position_m[0] - s * off, position_m[1] + c * off, position_m[2])
    links = n - 1
    # Each link frame sits on its hinge (the shared edge); its strip lies +w/2 beyond.
    body = bc.createMultiBody(
        baseMass=layout.strip_mass_kg,
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=base,
        baseOrientation=(0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0)),
        linkMasses=[layout.strip_mass_kg] * links,
        linkCollisionShapeIndices=[link_col] * links,
        linkVisualShapeIndices=[link_vis] * links,
        linkPositions=[[0.0, w / 2.0, 0.0]] + [[0.0, w, 0.0]] * (links - 1),
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * links,
        linkInertialFramePositions=[[0.0, w / 2.0, 0.0]] * links,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * links,
        linkParentIndices=list(range(links)),
        linkJointTypes=[pybullet.JOINT_REVOLUTE] * links,
        linkJointAxis=[[1.0, 0.0, 0.0]] * links,
    )
    material = material_of(obj)
    for link in range(-1, links):
        apply_friction(bc, body, link, material, scale=friction_scale)
    drag = air_drag_rate_per_s(obj.gsm, gravity_m_s2=sim.config.gravity_m_s2)
    bc.changeDynamics(body, -1, linearDamping=drag, angularDamping=drag)
    sim.add_hook(HingeSprings(sim, body, layout))
    return body, tuple(range(-1, links))
