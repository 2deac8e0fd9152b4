"""The closed loop: observe → plan → pre-flight → execute → check → recover.

By default the desk is observed before every action and the next action is planned and
refined from that observation (state feedback), as a robot with a camera does;
``Feedback.OPEN_LOOP`` refines the whole plan once and executes it blind. Every
trajectory passes the pre-flight check (:mod:`desk_tamp.safety.preflight`) against the
arm's measured position before the executor gets it; a refusal ends the run and nothing
of that trajectory moves. After every action the desk is read back
(:class:`~desk_tamp.execution.observer.StateReader`) and the action's physical effects
are checked (:func:`desk_tamp.execution.judge.check_action`). With state feedback a
failed action is recovered from: the gripper opens, the desk settles, it is observed
again and the next action is planned from what is there now (the failed one again, on a
fresh motion seed, if it is still needed) — up to ``max_attempts`` tries per ground
action, and never after an object fell off the table (the goal is out of reach then).
An execution *fault* (protective stop, lost link, following error, gripper fault) ends
the run at once and leaves the gripper as it is. Open loop stops at the first failure.
Every failed attempt stays in the result. The verdict grounds the last state read;
nothing here trusts the plan's intent, and nothing here knows whether the arm is real.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum

from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.execution.executor import ExecutionReport, ExecutionStatus, Executor
from desk_tamp.execution.judge import Verdict, check_action, judge
from desk_tamp.execution.observer import DeskState, Observer, StateReader
from desk_tamp.motion.trajectory import Trajectory
from desk_tamp.primitives.registry import DEFAULT_PRIMITIVE_PARAMS, PrimitiveParams
from desk_tamp.refine.plan import ActionRefinement
from desk_tamp.refine.retreat import retreat
from desk_tamp.refine.tamp import TampResult, TampStatus, plan_and_refine
from desk_tamp.safety.preflight import Preflight
from desk_tamp.scene.model import Scene
from desk_tamp.symbolic.planner import PlanStep

MAX_TRACKING_ERROR_RAD = 0.05
"""An action whose joint tracking error exceeds this was blocked by something (rad)."""
MAX_ACTION_FACTOR = 2
"""With state feedback, give up after this many times the first plan's length (+ 2)."""
DEFAULT_MAX_ATTEMPTS = 3
"""Tries per ground action with state feedback: the first and two recoveries."""
RECOVERY_SETTLE_S = 0.5
"""After a failed action the gripper opens and the desk settles this long (s)."""
RECOVERY_SEED_STRIDE = 1000
"""Each recovery re-plans on seed + k * this stride, so its motions differ from the last."""


class ActionStatus(StrEnum):
    """How one executed action ended."""

    SUCCEEDED = "succeeded"
    FAILED = "failed"


class RolloutStatus(StrEnum):
    """How a run ended."""

    TIDY = "tidy"
    NOT_TIDY = "not tidy"
    ACTION_FAILED = "action failed"
    NO_PLAN = "no plan"
    REFUSED = "refused by pre-flight"
    STOPPED = "stopped"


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
    """Everything a run measured.

    ``plans`` holds every planning call (one per action with state feedback);
    ``sim_time_s`` is time spent executing on the executor's clock (simulated, or the
    robot's), ``execution_wall_s`` the wall time that took (so ``real_time_factor`` =
    sim / wall), ``wall_s`` the whole run including planning and setting up;
    ``preflight_s`` the pre-flight check's wall time for each trajectory (s).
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
    preflight_s: tuple[float, ...] = ()
    retreat_cut_by_time_limit: bool = False

    @property
    def cut_by_time_limit(self) -> bool:
        """True when a wall-clock safety net (planner, free motion) cut any planning call:
        the run then depends on the machine's speed and load, not only on its seed."""
        return self.retreat_cut_by_time_limit or any(p.cut_by_time_limit for p in self.plans)

    @property
    def tidy(self) -> bool:
        """True when the final observed state meets the goal (after any recoveries)."""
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
        """Executor-clock seconds per wall second while executing."""
        return self.sim_time_s / self.execution_wall_s if self.execution_wall_s > 0 else 0.0

    @property
    def max_tracking_error_rad(self) -> float:
        """The largest joint tracking error of any executed action (rad)."""
        return max((a.execution.max_tracking_error_rad for a in self.actions), default=0.0)


class StepStatus(StrEnum):
    """How one of the loop's internal steps (read, look, retreat, plan, act) ended."""

    DONE = "done"
    """It did its work."""
    FAILED = "failed"
    """It failed and the run may go on: an action that failed its checks (the loop may
    recover), no motion out of the camera's view (the desk is read as it can be seen)."""
    ENDED = "ended"
    """The run is over; :attr:`StepOutcome.ended` says how."""


@dataclass(frozen=True)
class StepOutcome:
    """How one internal step of the loop ended, and why when it did not do its work:
    ``reason`` says what happened, ``ended`` how the run ended (with ``ENDED`` only)."""

    status: StepStatus
    reason: str = ""
    ended: RolloutStatus | None = None


_DONE = StepOutcome(StepStatus.DONE)


def _failed(reason: str) -> StepOutcome:
    return StepOutcome(StepStatus.FAILED, reason)


@dataclass(frozen=True)
class RolloutEvent:
    """Progress of a run, for displays: a stage name, an action, a fraction done."""

    stage: str
    index: int = 0
    total: int = 0
    fraction: float = 0.0
    text: str = ""
    result: ActionResult | None = field(default=None, compare=False)
    attempt: int = 1


ProgressCallback = Callable[[RolloutEvent], None]


def _noop(_: RolloutEvent) -> None:
    return None


@dataclass(frozen=True, eq=False)
class LoopSetup:
    """How the loop plans and checks: symbolic ``planner``, motion ``seed``, what the
    planner sees between actions, the tries per ground action, the primitives'
    ``params`` (the paper's by default), and the pre-flight check (its speed scaling and
    workspace are also what refinement plans with). ``before_action(k, action)`` runs
    after action ``k`` (1-based) is planned and before it is executed (an experiment's
    disturbance; the desk is read again after it), ``at_end()`` before the final state
    is judged."""

    preflight: Preflight
    seed: int = 0
    planner: str = "pyperplan"
    feedback: Feedback = Feedback.STATE
    max_attempts: int = DEFAULT_MAX_ATTEMPTS
    params: PrimitiveParams = DEFAULT_PRIMITIVE_PARAMS
    before_action: Callable[[int, ActionRefinement], None] | None = None
    at_end: Callable[[], None] | None = None

    def __post_init__(self) -> None:
        attempts = self.max_attempts
        if isinstance(attempts, bool) or not isinstance(attempts, int) or attempts < 1:
            raise InputError("max_attempts", f"{attempts!r}; valid: an integer >= 1")


def run_loop(scene: Scene, *, executor: Executor, observer: Observer, reader: StateReader,
             setup: LoopSetup, on_event: ProgressCallback = _noop,
             started_s: float | None = None) -> RolloutResult:
    """Tidy ``scene``'s desk with ``executor``, seeing it through ``observer`` and judging
    it through ``reader`` (module docstring). ``started_s`` (``time.perf_counter()``)
    is when the caller began, for ``wall_s``."""
    start = time.perf_counter() if started_s is None else started_s
    loop = _Loop(scene=scene, executor=executor, observer=observer, reader=reader,
                 setup=setup, on_event=on_event)
    end = loop.execute(open_loop=setup.feedback is Feedback.OPEN_LOOP)
    if setup.at_end is not None:
        setup.at_end()
    state = loop.state
    verdict = judge(scene, state.scene, off_table=state.off_table,
                    unsupported=state.unsupported)
    reason = end.reason
    if end.ended is not None:
        status = end.ended
    elif end.status is StepStatus.FAILED:
        status = RolloutStatus.ACTION_FAILED
    else:
        status = RolloutStatus.TIDY if verdict.tidy else RolloutStatus.NOT_TIDY
        reason = "" if verdict.tidy else verdict.summary()
    return RolloutResult(
        scene_name=scene.name, seed=setup.seed, status=status, feedback=setup.feedback,
        observation=observer.name, plans=tuple(loop.plans), actions=tuple(loop.results),
        verdict=verdict, final_scene=state.scene, off_table=state.off_table,
        sim_time_s=loop.sim_time_s, execution_wall_s=loop.execution_wall_s,
        wall_s=time.perf_counter() - start, reason=reason, preflight_s=tuple(loop.preflight_s),
        retreat_cut_by_time_limit=loop.retreat_cut)


class _Loop:
    """The mutable bookkeeping of one run (kept out of the public result types). Each
    step returns a :class:`StepOutcome`; ``end`` keeps the one that ended the run."""

    def __init__(self, *, scene: Scene, executor: Executor, observer: Observer,
                 reader: StateReader, setup: LoopSetup, on_event: ProgressCallback) -> None:
        self.scene, self.executor, self.observer, self.reader = scene, executor, observer, reader
        self.setup, self.on_event = setup, on_event
        self.failures: Counter[str] = Counter()
        self.reference = scene
        self.state = DeskState(scene)  # the belief until the desk is first read
        self.plans: list[TampResult] = []
        self.results: list[ActionResult] = []
        self.preflight_s: list[float] = []
        self.sim_time_s = self.execution_wall_s = 0.0
        self.end: StepOutcome | None = None
        self.retreat_cut = False

    def _stop(self, status: RolloutStatus, reason: str) -> StepOutcome:
        """End the run: ``status``, because of ``reason``."""
        self.end = StepOutcome(StepStatus.ENDED, reason, status)
        return self.end

    def _plan(self, *, horizon: int | None) -> TampResult | StepOutcome:
        """Observe the desk (clearing the camera's view first if the observer needs it),
        plan and refine from it; the solved plan, or the outcome that ended the run."""
        self.on_event(RolloutEvent("planning", len(self.results) + 1,
                                   text=f"planning from the observed desk "
                                        f"({len(self.results)} actions done)"))
        if self.observer.needs_clear_view:
            cleared = self._retreat()
            if cleared.status is StepStatus.ENDED:
                return cleared
            if cleared.status is StepStatus.FAILED:
                return self._stop(RolloutStatus.NO_PLAN, "no free motion takes the arm out "
                                  f"of the camera's view ({cleared.reason})")
        try:
            observed = self.observer.observe(reference=self.reference)
        except DeskTampError as err:
            return self._stop(RolloutStatus.NO_PLAN, f"observing the desk failed: {err}")
        preflight = self.setup.preflight
        seed = self.setup.seed + RECOVERY_SEED_STRIDE * sum(self.failures.values())
        tamp = plan_and_refine(observed, planner=self.setup.planner, seed=seed,
                               q_start_rad=self.executor.joint_positions_rad(),
                               horizon=horizon, limits=preflight.limits,
                               speed_fraction=preflight.speed_fraction,
                               workspace=preflight.workspace, params=self.setup.params)
        self.plans.append(tamp)
        if tamp.status is not TampStatus.SOLVED:
            return self._stop(RolloutStatus.NO_PLAN, tamp.reason)
        return tamp

    def _retreat(self) -> StepOutcome:
        """Move the arm out of the camera's view, then read the desk: DONE; FAILED (why)
        when no motion was found; ENDED when the run ended on the way."""
        preflight = self.setup.preflight
        moved = retreat(self.state.scene, q_start_rad=self.executor.joint_positions_rad(),
                        seed=self.setup.seed, limits=preflight.limits,
                        speed_fraction=preflight.speed_fraction, workspace=preflight.workspace)
        self.retreat_cut = self.retreat_cut or moved.cut_by_time_limit
        trajectory = moved.trajectory
        if trajectory is None:
            return _failed(moved.reason)
        if trajectory.duration_s > 0.0:
            report = self._run(trajectory, on_progress=None)
            if isinstance(report, StepOutcome):
                return report
            if self.end is not None:  # a fault in it ended the run
                return self.end
        return self._read()

    def _read(self) -> StepOutcome:
        """Read the desk into ``state``; a failed read ends the run (the state is kept)."""
        try:
            self.state = self.reader.read(reference=self.reference)
        except DeskTampError as err:
            return self._stop(RolloutStatus.STOPPED, f"reading the desk failed: {err}")
        return _DONE

    def _look(self) -> StepOutcome:
        """Read the desk, first clearing the camera's view if the reader needs it (if no
        motion clears it, read what can be seen): DONE, or the outcome that ended the run."""
        if self.reader.needs_clear_view:
            cleared = self._retreat()
            if cleared.status is not StepStatus.FAILED:
                return cleared
        return self._read()

    def _run(self, trajectory: Trajectory, *,
             on_progress: Callable[[float], None] | None) -> ExecutionReport | StepOutcome:
        """Pre-flight check, then execute: the execution's report (a fault in it ends the
        run), or the refusal that ended the run (nothing moved)."""
        check = self.setup.preflight.check(trajectory,
                                           q_actual_rad=self.executor.joint_positions_rad())
        self.preflight_s.append(check.time_s)
        if not check.passed:
            return self._stop(RolloutStatus.REFUSED, check.message())
        t0 = time.perf_counter()
        report = self.executor.execute(trajectory, on_progress=on_progress)
        self.execution_wall_s += time.perf_counter() - t0
        self.sim_time_s += report.duration_s
        if report.status.is_fault:
            self._stop(RolloutStatus.STOPPED, f"execution stopped: {report.detail}")
        return report

    def execute(self, *, open_loop: bool) -> StepOutcome:
        """Run actions until the desk is tidy or something fails: DONE when no action
        failed (the final state is then judged), FAILED or ENDED with why it stopped."""
        looked = self._look()
        if looked.status is StepStatus.ENDED:
            return looked
        if open_loop:
            tamp = self._plan(horizon=None)
            if isinstance(tamp, StepOutcome):
                return tamp
            for action in tamp.actions:
                acted = self._act(action, total=len(tamp.actions), intended=tamp.scene)
                if acted.status is not StepStatus.DONE:
                    return acted
            return _DONE
        budget = None
        while True:
            if judge(self.scene, self.state.scene, off_table=self.state.off_table,
                     unsupported=self.state.unsupported).tidy:
                return _DONE
            tamp = self._plan(horizon=1)
            if isinstance(tamp, StepOutcome):
                return tamp
            plan = tamp.symbolic[-1].plan
            if not tamp.actions:
                return _failed("the plan from the observed desk is empty, yet the desk is "
                               "not tidy")
            budget = budget if budget is not None else MAX_ACTION_FACTOR * len(plan) + 2
            if len(self.results) >= budget:
                return _failed(f"gave up after {len(self.results)} actions")
            acted = self._act(tamp.actions[0], total=len(self.results) + len(plan),
                              intended=tamp.scene)
            if acted.status is StepStatus.ENDED:
                return acted
            if acted.status is StepStatus.DONE:
                continue
            key = str(tamp.actions[0].step)
            self.failures[key] += 1
            if self.state.off_table:
                gone = ", ".join(self.state.off_table)
                return _failed(f"{acted.reason} (not recoverable: the goal needs {gone}, now "
                               "off the table)")
            if self.failures[key] >= self.setup.max_attempts:
                tries = self.failures[key]
                return _failed(acted.reason + (f" ({tries} attempts)" if tries > 1 else ""))
            settled = self._settle_after_failure()
            if settled.status is StepStatus.ENDED:
                return settled

    def _settle_after_failure(self) -> StepOutcome:
        """Open the gripper and let the desk come to rest, then read it: DONE, or the
        failed read that ended the run."""
        self.on_event(RolloutEvent("recovering", len(self.results),
                                   text="recovering: gripper open, desk settling"))
        t0 = time.perf_counter()
        self.sim_time_s += self.executor.release_and_settle(RECOVERY_SETTLE_S)
        self.execution_wall_s += time.perf_counter() - t0
        return self._read()

    def _act(self, action: ActionRefinement, *, total: int, intended: Scene) -> StepOutcome:
        """Execute one refined action, read the state back, check the action's effects:
        DONE, FAILED (the action's first problem: the loop may recover), or ENDED."""
        k = len(self.results) + 1
        if self.setup.before_action is not None:
            self.setup.before_action(k, action)
            read = self._read()
            if read.status is StepStatus.ENDED:
                return replace(read, reason=f"action {k} ({action.step}): {read.reason}")
        attempt = self.failures[str(action.step)] + 1
        self.on_event(RolloutEvent("action", k, total, 0.0, str(action.step), attempt=attempt))
        t0 = time.perf_counter()
        report = self._run(
            action.trajectory,
            on_progress=lambda f: self.on_event(RolloutEvent("action", k, total, f,
                                                             str(action.step),
                                                             attempt=attempt)))
        if isinstance(report, StepOutcome):  # refused: nothing moved
            return replace(report, reason=f"action {k} ({action.step}) {report.reason}")
        before = self.state.scene
        if report.status.is_fault:
            problems = [f"execution stopped: {report.detail}"]
        else:
            self.reference = intended
            looked = self._look()
            if looked.status is StepStatus.ENDED:
                return replace(looked, reason=f"action {k} ({action.step}): {looked.reason}")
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
        self.on_event(RolloutEvent("done", k, total, 1.0, str(action.step), result,
                                   attempt=attempt))
        if not problems:
            return _DONE
        why = f"action {k} ({action.step}) failed: {problems[0]}"
        return _failed(why) if self.end is None else replace(self.end, reason=why)
