"""Contact-adaptive sub-stepping: a finer physics step while the robot presses a sheet.

A sheet's strips weigh a fraction of a gram (0.5 g for a 21 mm strip of 80 GSM A4).
Pressed between a fingertip link and the table, a strip is a light body squeezed between
a heavier one and an immovable one; when the fingertips slide over the strips while
they close (the paper grasp) or spread the fold on release, the contacts change every
step, so warm starting (:mod:`desk_tamp.sim.warm_start`) has no history to start from,
and at the 1/240 s step the solver lets a tip sink into the 1 mm collision strip and
catch its edge (at 2 sub-steps an open tip's rim still sank through a 0.5 mm strip
to the table). That kicks the strip (its moment of inertia about its hinge is ~1e-7
kg m²), and the chain crumples or a strip edge is driven into the table. Quartering the
step while the hand touches a sheet that also touches a support keeps the press and
the drag on top of the sheet, and the lay-down and release of the place repeatable
(measured in ``docs/paper-model.md``). The same squeeze happens one body removed, when
the hand presses a body that lies on a sheet (``slide-off-paper`` presses a ruler on
its sheet and drags it): at the base step, 0.8-1.9 N a fingertip sank the ruler 0.9 mm
into the 1 mm strips (its underside at the table's height), the strips' edges caught,
and the sheet travelled 48 mm with the ruler, which stayed on it (C311, seed 0); sub-
stepped, the ruler stayed on top and the sheet moved 1.4 mm. And the fold held between
the fingers is squeezed between two links of the hand: at the base step, 0.2 s after a
lifted sheet left the table, the tips sank 0.5-10 mm into the pinched strips within
three steps and threw the sheet (C353, seed 3), so a sheet touched by two links of the
robot is sub-stepped too, all the way through the carry. Everywhere else (a single
fingertip touching a sheet in the air, nothing near a sheet) the desk runs at the base
step.

The hook reads pybullet's contact points of the last step, so the first step of a touch
still runs at the base step (a press builds up over several steps, as the fingertips'
does), and it keeps the finer step :data:`HOLD_S` after the last contact (hysteresis:
a pinch that flickers does not toggle every step). The control rate (the executor's
commands, the gripper's and the sheets' step hooks) stays at the base step; pybullet
divides each step into ``substeps`` equal sub-steps with the same joint commands. This
is a numerical setting of the integrator only; no physical constant changes.

Reading contact forces under sub-steps: pybullet reports a contact point's normal force
as the *last sub-step's* impulse divided by the *whole* step, so a step
run with ``n`` sub-steps reports ``1/n`` of the force (measured: a 1 kg box at rest on a
plane reads 9.81, 4.9, 2.45, 1.23 N at 1, 2, 4, 8 sub-steps).
:func:`contact_normal_force_n` undoes that; :meth:`PrecisionHook.substeps_of_last_step`
says which setting the last step ran with. (The fingertips' press on a sheet measured so
is 6.8-7.7 N at 2-8 sub-steps: ``docs/paper-model.md``.)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from desk_tamp.sim.simulation import Simulation

HOLD_S = 0.2
"""How long the finer step is kept after the last robot-sheet contact (s)."""


class PrecisionHook:
    """Step hook: the config's ``paper_press_substeps`` sub-steps and
    ``paper_press_iterations`` solver iterations per step while ``robot_body``, or a
    movable body it touches, touches one of ``paper_bodies`` that touches another body
    too (and for ``hold_s`` after), the plain step otherwise."""

    def __init__(self, sim: Simulation, *, robot_body: int, paper_bodies: Iterable[int],
                 hold_s: float = HOLD_S) -> None:
        if hold_s < 0.0:
            raise ValueError(f"hold_s {hold_s} < 0")
        self._sim = sim
        self._robot = robot_body
        self._papers = tuple(paper_bodies)
        self._substeps = sim.config.paper_press_substeps
        self._iterations = sim.config.paper_press_iterations
        self._hold_s = hold_s
        self._last_contact_s: float | None = None
        self._precise = False
        self._movable_bodies: dict[int, bool] = {}
        #: Simulated seconds spent sub-stepped (s), for timing reports.
        self.precise_time_s = 0.0

    @property
    def substeps(self) -> int:
        """The sub-steps the coming step runs with."""
        return self._substeps if self._precise else 1

    def substeps_of_last_step(self) -> int:
        """The sub-steps the last completed physics step ran with (read from any hook or
        after ``Simulation.step``: the contacts pybullet reports now are that step's)."""
        return self._sim.last_step_substeps

    @property
    def precise(self) -> bool:
        """True while the precise setting is on."""
        return self._precise

    def touching(self) -> bool:
        """True when the last step left a sheet squeezed: in contact with the robot, or
        with a movable body the robot touches, and with another body (the table, a book,
        another sheet) at once, or with two links of the robot (a fold pinched between
        the fingers)."""
        bc = self._sim.bc
        if not self._papers:
            return False
        pressing = {self._robot} | {
            body for body in {contact[2] for contact in bc.getContactPoints(bodyA=self._robot)}
            if body not in self._papers and self._movable(body)}
        for paper in self._papers:
            contacts = bc.getContactPoints(bodyA=paper)
            others = {contact[2] for contact in contacts}
            if any(others - {body} for body in pressing & others):
                return True
            # A fold pinched between the fingers: the same squeeze, between two links of
            # the robot (a lifted sheet touches nothing else).
            if len({contact[4] for contact in contacts if contact[2] == self._robot}) > 1:
                return True
        return False

    def _movable(self, body: int) -> bool:
        """Whether a body has mass (the table and the floor do not: pressing on them
        squeezes no sheet)."""
        if body not in self._movable_bodies:
            self._movable_bodies[body] = self._sim.bc.getDynamicsInfo(body, -1)[0] > 0.0
        return self._movable_bodies[body]

    def __call__(self) -> None:
        """Choose this step's sub-steps from the sheets' contacts."""
        now_s = self._sim.time_s
        if self.touching():
            self._last_contact_s = now_s
        recent = (self._last_contact_s is not None
                  and now_s - self._last_contact_s <= self._hold_s + 1e-9)
        if recent != self._precise:
            config = self._sim.config
            self._sim.set_precision(
                substeps=self._substeps if recent else 1,
                solver_iterations=(self._iterations if recent else config.solver_iterations))
            self._precise = recent
        if self.precise:
            self.precise_time_s += self._sim.dt_s


def install_precision_hook(sim: Simulation, *, robot_body: int,
                           paper_bodies: Iterable[int],
                           hold_s: float = HOLD_S) -> PrecisionHook:
    """Register a :class:`PrecisionHook` with ``sim`` and return it.

    ``robot_body`` and ``paper_bodies`` are pybullet body ids. With no paper bodies the
    hook never sub-steps. It runs before the other hooks, so that the hooks whose motor
    gains are per step (the sheets' hinges) see the coming step's sub-steps.
    """
    hook = PrecisionHook(sim, robot_body=robot_body, paper_bodies=paper_bodies,
                         hold_s=hold_s)
    sim.add_hook(hook, first=True)
    return hook


def contact_normal_force_n(contact: Sequence[object], *, substeps: int) -> float:
    """The normal force (N) of one pybullet contact point (an entry of
    ``getContactPoints``) of a step that ran ``substeps`` sub-steps: the reported force
    times ``substeps`` (the module note)."""
    if substeps < 1:
        raise ValueError(f"substeps {substeps} < 1")
    return float(contact[9]) * substeps
