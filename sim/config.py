"""Simulation settings shared by the world, the robot and the executor."""

from __future__ import annotations

from dataclasses import dataclass

from desk_tamp.errors import InputError


@dataclass(frozen=True)
class SimConfig:
    """Physics engine settings (SI units).

    ``time_step_s`` is the pybullet step (the executor's control rate is the same);
    ``solver_iterations`` the constraint solver's iterations per step.
    ``object_friction_scale`` multiplies every desk object's friction coefficients
    (1.0 = the documented physical values of :mod:`desk_tamp.sim.materials`); the
    zero-friction test sets it to 0 to show that grasps hold by friction alone.
    ``articulated_warm_starting`` is the fraction of the previous step's impulses the
    multibody constraint solver starts from (:mod:`desk_tamp.sim.warm_start`; 0 =
    Bullet's default cold start for multibodies; 0.85 = Bullet's default for rigid
    bodies, taken here; 1.0 over-drives a light body pinched between closing fingers: a
    10 g pen was thrown 0.4 m): a numerical setting of the solver, not a physical
    constant.

    The sheet model (:mod:`desk_tamp.sim.paper`, :mod:`desk_tamp.sim.precision`):
    ``paper_strip_width_m`` the target width of a sheet's rigid strips (m);
    ``paper_press_substeps`` and ``paper_press_iterations`` the physics sub-steps per
    step and the solver iterations while the robot touches a sheet that touches another
    body (4 and the base 50 by default: with 2 the open fingertips' rims sank through
    the strips to the table and the fold rose by that interpenetration;
    ``docs/paper-model.md`` compares settings).
    """

    time_step_s: float = 1.0 / 240.0
    solver_iterations: int = 50
    gravity_m_s2: float = 9.81
    object_friction_scale: float = 1.0
    articulated_warm_starting: float = 0.85
    paper_strip_width_m: float = 0.021
    paper_press_substeps: int = 4
    paper_press_iterations: int = 50

    def __post_init__(self) -> None:
        if not 1e-4 <= self.time_step_s <= 0.01:
            raise InputError("time_step_s", f"{self.time_step_s} s; valid: 0.0001 to 0.01 s")
        if self.solver_iterations < 1:
            raise InputError("solver_iterations", f"{self.solver_iterations}; valid: >= 1")
        if not 0.0 <= self.articulated_warm_starting <= 1.0:
            raise InputError("articulated_warm_starting",
                             f"{self.articulated_warm_starting}; valid: 0 to 1")
        if not 0.002 <= self.paper_strip_width_m <= 0.3:
            raise InputError("paper_strip_width_m",
                             f"{self.paper_strip_width_m} m; valid: 0.002 to 0.3 m")
        if self.paper_press_substeps < 1:
            raise InputError("paper_press_substeps", f"{self.paper_press_substeps}; valid: >= 1")
        if self.paper_press_iterations < self.solver_iterations:
            raise InputError("paper_press_iterations",
                             f"{self.paper_press_iterations}; valid: >= solver_iterations "
                             f"({self.solver_iterations})")
        if self.object_friction_scale < 0.0:
            raise InputError("object_friction_scale",
                             f"{self.object_friction_scale}; valid: >= 0")
