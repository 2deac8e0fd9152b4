"""The full loop in physics: scene → plan → refine → execute in pybullet → judge.

By default the desk is observed before every action and the next action is planned and
refined from that observation (state feedback), as a robot with a camera would; the
observation is the simulated state read back (ground truth: the stand-in for perfect
perception) unless an ``observe`` function (perception) is given. ``Feedback.OPEN_LOOP``
refines the whole plan once and executes it blind. After every action the simulated
state is read back into a Scene and the action's physical effects are checked
(:func:`desk_tamp.sim.judge.check_action`). With state feedback a failed action is
recovered from: the gripper opens, the desk settles, it is observed again and the next
action is planned from what is there now (the failed one again, on a fresh motion seed,
if it is still needed) — up to ``max_attempts`` tries per ground action, and never after
an object fell off the table (the goal is out of reach then). Open loop stops at the
first failure. Every failed attempt stays in the result. The verdict grounds the final
simulated state; nothing here trusts the plan's intent.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np

from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.primitives.registry import DEFAULT_PRIMITIVE_PARAMS, PrimitiveParams
from desk_tamp.refine.plan import HOME_Q_RAD, ActionRefinement
from desk_tamp.refine.retreat import retreat_trajectory
from desk_tamp.refine.tamp import TampResult, TampStatus, plan_and_refine
from desk_tamp.robot.gripper import SOFT_GRIPPER, SoftGripper
from desk_tamp.scene.model import Kind, Scene
from desk_tamp.sim.camera import select_renderer
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.executor import ExecutionReport, ExecutionStatus, PybulletExecutor
from desk_tamp.sim.judge import Verdict, check_action, judge
from desk_tamp.sim.precision import install_precision_hook
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.video import VideoRecorder
from desk_tamp.sim.world import SimWorld, build_world
from desk_tamp.symbolic.planner import PlanStep

MAX_TRACKING_ERROR_RAD = 0.05
"""An action whose joint tracking error exceeds this was blocked by something (rad)."""
GROUND_TRUTH = "simulated state read back (ground truth)"
"""The default observation's name in reports."""
MAX_ACTION_FACTOR = 2
"""With state feedback, give up after this many times the first plan's length (+ 2)."""
DEFAULT_MAX_ATTEMPTS = 3
"""Tries per ground action with state feedback: the first and two recoveries."""
RECOVERY_SETTLE_S = 0.5
"""After a failed action the gripper opens and the desk settles this long (s, simulated)."""
RECOVERY_SEED_STRIDE = 1000
"""Each recovery re-plans on seed + k * this stride, so its motions differ from the last."""


class ActionStatus(StrEnum):
    """How one executed action ended."""

    SUCCEEDED = "succeeded"
    FAILED = "failed"


class RolloutStatus(StrEnum):
    """How a rollout ended."""

    TIDY = "tidy"
    NOT_TIDY = "not tidy"
    ACTION_FAILED = "action failed"
    NO_PLAN = "no plan"


@dataclass(frozen=True)
class ActionResult:
    """One executed action: what it was, how it went, and why it failed if it did."""

    index: int
    step: PlanStep
    variant: str
    status: ActionStatus
    problems: tuple[str, ...]
    execution: ExecutionReport
    wall_s: float


class Feedback(StrEnum):
    """What the planner sees between actions."""

    STATE = "state"
    """Replan and refine before every action from the observed desk."""
    OPEN_LOOP = "open-loop"
    """Refine the whole plan once from the first observation; execute it blind."""


@dataclass(frozen=True)
class RolloutResult:
    """Everything a rollout measured.

    ``plans`` holds every planning call (one per action with state feedback);
    ``sim_time_s`` is simulated time spent executing, ``execution_wall_s`` the wall time
    that took (so ``real_time_factor`` = sim / wall), ``wall_s`` the whole rollout
    including planning and building the world.
    """

    scene_name: str
    seed: int
    status: RolloutStatus
    feedback: Feedback
    observation: str
    plans: tuple[TampResult, ...]
    actions: tuple[ActionResult, ...]
    verdict: Verdict
    final_scene: Scene
    off_table: tuple[str, ...]
    sim_time_s: float
    execution_wall_s: float
    wall_s: float
    reason: str = ""

    @property
    def tidy(self) -> bool:
        """True when the final simulated state meets the goal (after any recoveries)."""
        return self.status is RolloutStatus.TIDY

    @property
    def failed_actions(self) -> int:
        """How many executed actions failed (recovered from or not)."""
        return sum(a.status is ActionStatus.FAILED for a in self.actions)

    @property
    def planning_s(self) -> float:
        """Wall time spent planning and refining (s), all calls together."""
        return sum(p.time_s for p in self.plans)

    @property
    def first_plan(self) -> tuple[PlanStep, ...]:
        """The symbolic plan found from the first observation."""
        if not self.plans or not self.plans[0].symbolic:
            return ()
        return self.plans[0].symbolic[-1].plan

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second while executing."""
        return self.sim_time_s / self.execution_wall_s if self.execution_wall_s > 0 else 0.0

    @property
    def max_tracking_error_rad(self) -> float:
        """The largest joint tracking error of any executed action (rad)."""
        return max((a.execution.max_tracking_error_rad for a in self.actions), default=0.0)


@dataclass(frozen=True)
class RolloutEvent:
    """Progress of a rollout, for displays: a stage name, an action, a fraction done."""

    stage: str
    index: int = 0
    total: int = 0
    fraction: float = 0.0
    text: str = ""
    result: ActionResult | None = field(default=None, compare=False)


ProgressCallback = Callable[[RolloutEvent], None]
Observer = Callable[[SimWorld], Scene]
"""Turns the simulated world into the Scene the planner sees (must not change the world)."""


def _noop(_: RolloutEvent) -> None:
    return None


def rollout(
    scene: Scene,
    *,
    seed: int = 0,
    config: SimConfig | None = None,
    gui: bool = False,
    video_path: str | Path | None = None,
    planner: str = "pyperplan",
    feedback: Feedback = Feedback.STATE,
    observe: Observer | None = None,
    clear_view: bool = False,
    observation: str = "",
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    on_event: ProgressCallback = _noop,
    params: PrimitiveParams = DEFAULT_PRIMITIVE_PARAMS,
    gripper: SoftGripper = SOFT_GRIPPER,
) -> RolloutResult:
    """Plan, refine and execute ``scene`` in pybullet; judge the final state.

    With ``feedback`` STATE (the default) the desk is observed before every action and
    the next action is planned and refined from what is observed; with OPEN_LOOP the
    whole plan is refined once from the first observation and executed blind.
    ``observe`` turns the world into the Scene the planner sees; by default it is the
    simulated state read back (ground truth, a stand-in for perfect perception). With
    ``clear_view`` the arm first moves out of the overhead camera's view
    (:data:`desk_tamp.refine.retreat.OBSERVE_Q_RAD`) before each observation.
    ``observation`` names what ``observe`` is, for the reports. ``max_attempts`` (≥ 1)
    bounds the tries per ground action with state feedback (1: stop at the first failure,
    as the paper's experiments count).
    ``seed`` seeds the motion planner and the world's random parts (e.g. each book's
    spine gap); the same seed repeats the rollout. ``video_path`` (``.mp4`` or ``.gif``)
    records the rollout from an overview camera. ``gripper`` is the simulated gripper
    (the pry plans with ``params.pry.gripper``: pass the same). ``params`` are the primitives'
    parameters (the paper's by default).
    """
    if isinstance(max_attempts, bool) or not isinstance(max_attempts, int) or max_attempts < 1:
        raise InputError("max_attempts", f"{max_attempts!r}; valid: an integer >= 1")
    start = time.perf_counter()
    sim = Simulation(connect(gui=gui), config or SimConfig())
    recorder = None
    try:
        if video_path is not None:
            recorder = _recorder(sim, video_path)  # checks the path before anything runs
        on_event(RolloutEvent("building", text="building the pybullet world"))
        world = build_world(scene, sim=sim, seed=seed)
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD, gripper=gripper)
        install_precision_hook(sim, robot_body=robot.body_id, paper_bodies=[
            o.body_id for o in world.objects.values() if o.kind is Kind.PAPER])
        run = _Run(scene=scene, world=world, robot=robot, seed=seed, planner=planner,
                   observe=observe or _read_back, clear_view=clear_view,
                   max_attempts=max_attempts, on_event=on_event, params=params)
        reason = run.execute(open_loop=feedback is Feedback.OPEN_LOOP)
        state = run.state
        verdict = judge(scene, state.scene, off_table=state.off_table,
                        unsupported=state.unsupported)
        if run.no_plan:
            status = RolloutStatus.NO_PLAN
        elif reason:
            status = RolloutStatus.ACTION_FAILED
        else:
            status = RolloutStatus.TIDY if verdict.tidy else RolloutStatus.NOT_TIDY
            reason = "" if verdict.tidy else verdict.summary()
        return RolloutResult(
            scene_name=scene.name, seed=seed, status=status, feedback=feedback,
            observation=observation or (GROUND_TRUTH if observe is None else "custom"),
            plans=tuple(run.plans), actions=tuple(run.results), verdict=verdict,
            final_scene=state.scene, off_table=state.off_table, sim_time_s=run.sim_time_s,
            execution_wall_s=run.execution_wall_s, wall_s=time.perf_counter() - start,
            reason=reason)
    except BaseException:
        if recorder is not None:
            recorder.abort()
            recorder = None
        raise
    finally:
        if recorder is not None:
            recorder.close()
        sim.close()


def _read_back(world: SimWorld) -> Scene:
    return read_state(world).scene


class _Run:
    """The mutable bookkeeping of one rollout (kept out of the public result types)."""

    def __init__(self, *, scene: Scene, world: SimWorld, robot: SimRobot, seed: int,
                 planner: str, observe: Observer, clear_view: bool, max_attempts: int,
                 on_event: ProgressCallback, params: PrimitiveParams) -> None:
        self.scene, self.world, self.robot = scene, world, robot
        self.params = params
        self.seed, self.planner, self.observe, self.on_event = seed, planner, observe, on_event
        self.clear_view, self.max_attempts = clear_view, max_attempts
        self.failures: Counter[str] = Counter()
        self.executor = PybulletExecutor(world.sim, robot)
        self.state = read_state(world)
        self.plans: list[TampResult] = []
        self.results: list[ActionResult] = []
        self.sim_time_s = self.execution_wall_s = 0.0
        self.no_plan = False
        self.observe_failure = ""

    def _plan(self, *, horizon: int | None) -> TampResult | None:
        self.on_event(RolloutEvent("planning", len(self.results) + 1,
                                   text=f"planning from the observed desk "
                                        f"({len(self.results)} actions done)"))
        if self.clear_view and not self._retreat():
            self.no_plan = True
            self.observe_failure = "no free motion takes the arm out of the camera's view"
            return None
        try:
            observed = self.observe(self.world)
        except DeskTampError as err:
            self.no_plan = True
            self.observe_failure = f"observing the desk failed: {err}"
            return None
        seed = self.seed + RECOVERY_SEED_STRIDE * sum(self.failures.values())
        tamp = plan_and_refine(observed, planner=self.planner, seed=seed,
                               q_start_rad=self.robot.arm_q_rad(), horizon=horizon,
                               params=self.params)
        self.plans.append(tamp)
        if tamp.status is not TampStatus.SOLVED:
            self.no_plan = True
            return None
        return tamp

    def _retreat(self) -> bool:
        """Move the arm out of the camera's view; False when no motion was found."""
        trajectory = retreat_trajectory(self.state.scene, q_start_rad=self.robot.arm_q_rad(),
                                        seed=self.seed)
        if trajectory is None:
            return False
        if trajectory.duration_s > 0.0:
            t0 = time.perf_counter()
            report = self.executor.execute(trajectory)
            self.execution_wall_s += time.perf_counter() - t0
            self.sim_time_s += report.duration_s
            self.state = read_state(self.world)
        return True

    def execute(self, *, open_loop: bool) -> str:
        """Run actions until the desk is tidy or something fails; return why it stopped."""
        if open_loop:
            tamp = self._plan(horizon=None)
            if tamp is None:
                return self.observe_failure or self.plans[-1].reason
            for action in tamp.actions:
                problem = self._act(action, total=len(tamp.actions))
                if problem:
                    return problem
            return ""
        budget = None
        while True:
            if judge(self.scene, self.state.scene, off_table=self.state.off_table,
                     unsupported=self.state.unsupported).tidy:
                return ""
            tamp = self._plan(horizon=1)
            if tamp is None:
                return self.observe_failure or self.plans[-1].reason
            plan = tamp.symbolic[-1].plan
            if not tamp.actions:
                return "the plan from the observed desk is empty, yet the desk is not tidy"
            budget = budget if budget is not None else MAX_ACTION_FACTOR * len(plan) + 2
            if len(self.results) >= budget:
                return f"gave up after {len(self.results)} actions"
            problem = self._act(tamp.actions[0], total=len(self.results) + len(plan))
            if problem:
                key = str(tamp.actions[0].step)
                self.failures[key] += 1
                if self.state.off_table:
                    gone = ", ".join(self.state.off_table)
                    return f"{problem} (not recoverable: the goal needs {gone}, now off the table)"
                if self.failures[key] >= self.max_attempts:
                    tries = self.failures[key]
                    return problem + (f" ({tries} attempts)" if tries > 1 else "")
                self._settle_after_failure()

    def _settle_after_failure(self) -> None:
        """Open the gripper and let the desk come to rest before observing it again."""
        self.on_event(RolloutEvent("recovering", len(self.results),
                                   text="recovering: gripper open, desk settling"))
        self.robot.grip("open")
        t0 = time.perf_counter()
        steps = round(RECOVERY_SETTLE_S / self.world.sim.dt_s)
        q_hold = self.robot.arm_q_rad()
        for _ in range(steps):
            self.robot.command_arm(q_rad=q_hold, qd_rad_s=np.zeros_like(q_hold))
            self.world.sim.step(1)
        self.execution_wall_s += time.perf_counter() - t0
        self.sim_time_s += steps * self.world.sim.dt_s
        self.state = read_state(self.world)

    def _act(self, action: ActionRefinement, *, total: int) -> str:
        """Execute one refined action, read the state back, check the action's effects."""
        k = len(self.results) + 1
        self.on_event(RolloutEvent("action", k, total, 0.0, str(action.step)))
        t0 = time.perf_counter()
        report = self.executor.execute(
            action.trajectory,
            on_progress=lambda f: self.on_event(RolloutEvent("action", k, total, f,
                                                             str(action.step))))
        self.execution_wall_s += time.perf_counter() - t0
        self.sim_time_s += report.duration_s
        before = self.state.scene
        self.state = read_state(self.world)
        problems = list(check_action(action.step, before=before, after=self.state.scene,
                                     off_table=self.state.off_table,
                                     unsupported=self.state.unsupported))
        if report.status is not ExecutionStatus.COMPLETED:
            problems.append(f"execution stopped: {report.detail}")
        elif report.max_tracking_error_rad > MAX_TRACKING_ERROR_RAD:
            problems.append(f"arm blocked: joint tracking error "
                            f"{report.max_tracking_error_rad:.3f} rad > "
                            f"{MAX_TRACKING_ERROR_RAD} rad")
        status = ActionStatus.FAILED if problems else ActionStatus.SUCCEEDED
        result = ActionResult(k, action.step, action.variant, status, tuple(problems), report,
                              time.perf_counter() - t0)
        self.results.append(result)
        self.on_event(RolloutEvent("done", k, total, 1.0, str(action.step), result))
        return f"action {k} ({action.step}) failed: {problems[0]}" if problems else ""


def _recorder(sim: Simulation, path: str | Path) -> VideoRecorder:
    """A recorder from the overview camera, capturing before every physics step."""
    # TinyRenderer: the EGL plugin here skips mesh shapes (the triangle rulers).
    recorder = VideoRecorder(sim.bc, path=path, renderer=select_renderer(sim.bc, prefer_egl=False))
    sim.add_hook(lambda: recorder.maybe_capture(sim.time_s))
    return recorder
