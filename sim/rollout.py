"""The full loop in physics: scene → plan → refine → execute in pybullet → judge.

This module builds the pybullet world from the scene and hands the closed loop
(:func:`desk_tamp.execution.loop.run_loop`: observe, plan, pre-flight, execute, check,
recover) its three seams: the executor (:class:`~desk_tamp.sim.executor.PybulletExecutor`,
or another one made by ``make_executor`` from the simulation and the robot — the
hardware servo loop on a pybullet ``RobotLink``, say), the observer (by default the
simulated state read back: ground truth, the stand-in for perfect perception; or an
``observe`` function, e.g. perception of a rendered camera frame) and the state reader
for the checks and the verdict (always the simulated state read back). The verdict
grounds the final simulated state; nothing here trusts the plan's intent.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from desk_tamp.execution.executor import Executor
from desk_tamp.execution.loop import (
    DEFAULT_MAX_ATTEMPTS,
    Feedback,
    LoopSetup,
    ProgressCallback,
    RolloutEvent,
    RolloutResult,
    run_loop,
)
from desk_tamp.execution.observer import DeskState
from desk_tamp.primitives.registry import DEFAULT_PRIMITIVE_PARAMS, PrimitiveParams
from desk_tamp.refine.plan import HOME_Q_RAD, ActionRefinement
from desk_tamp.robot import JointLimits
from desk_tamp.safety.preflight import Preflight
from desk_tamp.safety.workspace import Workspace
from desk_tamp.scene.model import Kind, Scene
from desk_tamp.sim.camera import select_renderer
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.executor import PybulletExecutor
from desk_tamp.sim.precision import install_precision_hook
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.rollout_film import start_film
from desk_tamp.sim.rollout_report import ReportLog, check_report_dir, write_report
from desk_tamp.sim.rollout_video import robot_touches
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import SimWorld, build_world

GROUND_TRUTH = "simulated state read back (ground truth)"
"""The default observation's name in reports."""

WorldObserver = Callable[[SimWorld], Scene]
"""Turns the simulated world into the Scene the planner sees (must not change the world)."""
ExecutorFactory = Callable[[Simulation, SimRobot], Executor]
"""Makes the executor of a rollout from its simulation and robot."""


class RolloutHooks(Protocol):
    """What an experiment does to a rollout from outside (fault injection, a cross-check).

    ``on_world`` runs once the world and the robot are built; ``before_action`` after
    action ``index`` (1-based) is planned and before it is executed (it may step the
    simulation, e.g. to push an object as a person would); ``at_end`` before the final
    state is judged (read only). Hooks act through physics (forces, the gripper's supply
    pressure, friction coefficients set before the first step), never by setting poses.
    """

    def on_world(self, world: SimWorld, robot: SimRobot) -> None:
        """The world and the robot exist; nothing has been planned yet."""

    def before_action(self, world: SimWorld, robot: SimRobot, *, index: int,
                      action: ActionRefinement) -> None:
        """Action ``index`` is planned and about to run."""

    def at_end(self, world: SimWorld) -> None:
        """The rollout is over; the final state is about to be judged."""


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
    observe: WorldObserver | None = None,
    clear_view: bool = False,
    observation: str = "",
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    on_event: ProgressCallback = _noop,
    speed_fraction: float = 1.0,
    workspace: Workspace | None = None,
    make_executor: ExecutorFactory | None = None,
    params: PrimitiveParams = DEFAULT_PRIMITIVE_PARAMS,
    hooks: RolloutHooks | None = None,
    report_dir: str | Path | None = None,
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
    records the rollout, framed on the desk, with captions (:mod:`desk_tamp.sim.rollout_film`);
    ``report_dir`` gets a Markdown report with images (:mod:`desk_tamp.sim.rollout_report`).
    ``speed_fraction`` scales the joint limits the plans are timed with; every
    trajectory passes the pre-flight check with that speed and ``workspace`` (default:
    the scene's box, reaching behind the base when ``clear_view``). ``make_executor``
    replaces the pybullet executor. ``params`` are the primitives' parameters (the
    paper's by default). ``hooks`` (:class:`RolloutHooks`) let an experiment disturb the
    rollout through physics and
    read the final world.
    """
    if report_dir is not None:
        check_report_dir(Path(report_dir))
    start = time.perf_counter()
    workspace = workspace or Workspace.around(scene, behind_base=clear_view)
    preflight = Preflight(JointLimits.ur5e_default(), speed_fraction, workspace)
    sim = Simulation(connect(gui=gui), config or SimConfig())
    recorder = film = None
    try:
        if video_path is not None:
            film = start_film(sim, video_path, scene)  # checks the path before anything runs
            recorder = film.recorder
            on_event = _both(film.on_event, on_event)
        on_event(RolloutEvent("building", text="building the pybullet world"))
        world = build_world(scene, sim=sim, seed=seed)
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD)
        if film is not None:
            film.overlay.follow(lambda: robot.link_pose(robot.tcp_link_index)[:3, 3],
                                touching=lambda: robot_touches(sim.bc, robot.body_id))
        log = None
        if report_dir is not None:
            log = ReportLog(world, robot, renderer=select_renderer(sim.bc, prefer_egl=False),
                            folder=Path(report_dir))
            on_event = _both(log.on_event, on_event)
        install_precision_hook(sim, robot_body=robot.body_id, paper_bodies=[
            o.body_id for o in world.objects.values() if o.kind is Kind.PAPER])
        if hooks is not None:
            hooks.on_world(world, robot)
        before_action = None if hooks is None else (
            lambda k, action: hooks.before_action(world, robot, index=k, action=action))
        setup = LoopSetup(preflight=preflight, seed=seed, planner=planner, feedback=feedback,
                          max_attempts=max_attempts, params=params,
                          before_action=before_action,
                          at_end=None if hooks is None else (lambda: hooks.at_end(world)))
        executor = (make_executor or PybulletExecutor)(sim, robot)
        observer = _SimObserver(
            world=world, function=observe or _read_back, needs_clear_view=clear_view,
            name=observation or (GROUND_TRUTH if observe is None else "custom"))
        result = run_loop(scene, executor=executor, observer=observer,
                          reader=_SimStateReader(world), setup=setup, on_event=on_event,
                          started_s=start)
        if film is not None:
            film.show_verdict(scene.name, result.status.value, result.verdict)
        if log is not None:
            write_report(result, log)
        return result
    except BaseException:
        if recorder is not None:
            recorder.abort()
            recorder = None
        raise
    finally:
        if recorder is not None:
            recorder.close()
        sim.close()


def _both(first: ProgressCallback, then: ProgressCallback) -> ProgressCallback:
    def handle(event: RolloutEvent) -> None:
        first(event)
        then(event)

    return handle


def _read_back(world: SimWorld) -> Scene:
    return read_state(world).scene


@dataclass(frozen=True, eq=False)
class _SimObserver:
    """:class:`~desk_tamp.execution.observer.Observer` of a simulated world."""

    world: SimWorld
    function: WorldObserver
    needs_clear_view: bool
    name: str

    def observe(self, *, reference: Scene) -> Scene:
        """The function's view of the world (the reference is not needed in simulation)."""
        return self.function(self.world)


@dataclass(frozen=True, eq=False)
class _SimStateReader:
    """:class:`~desk_tamp.execution.observer.StateReader`: the simulated state read back."""

    world: SimWorld
    needs_clear_view: bool = False

    def read(self, *, reference: Scene) -> DeskState:
        """Every object's simulated pose and support, and what fell off the table."""
        state = read_state(self.world)
        return DeskState(state.scene, state.off_table)
