"""What the rollout video says: captions from the rollout's progress events, a still of
each action's result, and the verdict frame at the end.

The caption reads ``k/N action objects | attempt a | running p%`` while an action
executes; when it ends, the frame with ``succeeded`` or ``FAILED: first problem`` is
held for :data:`RESULT_HOLD_S` (planning takes no simulated time, so without the still
the result would never be on screen); the verdict frame is held for
:data:`VERDICT_HOLD_S`. Stills make the video longer than the simulated time it shows
by those holds, and nothing else.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from desk_tamp.execution.judge import Verdict
from desk_tamp.scene.model import Scene
from desk_tamp.sim.camera import select_renderer
from desk_tamp.sim.rollout_video import RolloutOverlay, fitted_view
from desk_tamp.sim.simulation import Simulation
from desk_tamp.sim.video import VideoRecorder, video_intrinsics

if TYPE_CHECKING:
    from desk_tamp.execution.loop import RolloutEvent

RESULT_HOLD_S = 1.0
"""How long an action's result stays on screen as a still (s of video)."""
VERDICT_HOLD_S = 3.0
"""How long the verdict frame stays on screen (s of video)."""


def caption_of(event: RolloutEvent) -> str | None:
    """The caption for a progress event, or None to keep the current one."""
    if event.stage == "building":
        return "building the desk in pybullet"
    if event.stage == "planning":
        return f"planning action {event.index} from the observed desk"
    if event.stage in ("action", "done"):
        head = f"{event.index}/{event.total} {event.text} | attempt {event.attempt}"
        if event.stage == "action":
            return f"{head} | running {event.fraction:.0%}"
        result = event.result
        if result is None or not result.problems:
            return f"{head} | succeeded"
        return f"{head} | FAILED: {result.problems[0]}"
    if event.stage == "recovering":
        return "recovering: gripper open, desk settling"
    return None


class RolloutFilm:
    """A rollout's recorder and overlay, driven by the rollout's progress events."""

    def __init__(self, recorder: VideoRecorder, overlay: RolloutOverlay) -> None:
        self.recorder = recorder
        self.overlay = overlay

    def on_event(self, event: RolloutEvent) -> None:
        """Set the caption from ``event``; hold the result of a finished action."""
        text = caption_of(event)
        if text is None:
            return
        self.overlay.caption = text
        if event.stage == "done" and self.recorder.last_rgb is not None:
            self.recorder.hold(self.overlay(self.recorder.last_rgb), duration_s=RESULT_HOLD_S)

    def show_verdict(self, scene_name: str, status: str, verdict: Verdict) -> None:
        """Append the verdict frame: the status and every object's end state."""
        rgb = self.recorder.last_rgb
        if rgb is None:
            rgb = self.recorder.capture_rgb()
        lines = []
        for obj in verdict.objects:
            where = obj.placement.value + (f" ({obj.support})" if obj.support and
                                           obj.placement.value == "on another object" else "")
            missing = "" if obj.goal_met else f"  missing: {', '.join(obj.missing)}"
            lines.append((f"{obj.id}: {where}{missing}", obj.goal_met))
        frame = self.overlay.verdict_frame(rgb, headline=f"{scene_name}: {status.upper()}",
                                           lines=lines)
        self.recorder.hold(frame, duration_s=VERDICT_HOLD_S)


def start_film(sim: Simulation, path: str | Path, scene: Scene) -> RolloutFilm:
    """A recorder at ``path`` framed on ``scene``'s desk with the rollout's overlay,
    capturing before every physics step (checks the path before anything runs)."""
    # TinyRenderer: the EGL plugin cannot draw vertex meshes (see sim.camera).
    renderer = select_renderer(sim.bc, prefer_egl=False)
    intrinsics = video_intrinsics(path)
    pose = fitted_view(scene, intrinsics=intrinsics)
    overlay = RolloutOverlay(sim.bc, scene=scene, renderer=renderer, main_pose=pose,
                             intrinsics=intrinsics)
    recorder = VideoRecorder(sim.bc, path=path, renderer=renderer, intrinsics=intrinsics,
                             T_world_camera=pose, decorate=overlay)
    sim.add_hook(lambda: recorder.maybe_capture(sim.time_s))
    return RolloutFilm(recorder, overlay)
