"""The one place that wires the simulator, the camera and perception together into
observers: the ``run --perception`` observer, the real desk's :class:`CameraView` and its
captured snapshot. The desk camera and its rendered snapshot are
:mod:`desk_tamp.sim.desk_snapshot`'s.

Only the snapshot (colour, noisy depth, the camera model) goes to perception; the
simulator's segmentation and poses never do. Every import of ``desk_tamp.sim``,
``desk_tamp.perception`` and ``desk_tamp.hardware`` is inside a function.
"""

from __future__ import annotations

from typing import Any

PERCEPTION_OBSERVATION = ("perception: rendered desk camera (D415 model, noisy depth), "
                          "weights-free geometric detector")
"""How ``run --perception`` observes the desk, in its reports."""


def perception_observer(scene: Any, *, seed: int) -> Any:
    """An observer for ``desk_tamp.sim.rollout.rollout``: render the desk camera, perceive.

    Each call renders the running simulation through the D415 model (fresh depth noise
    per call, seeded from ``seed``) and runs the default detector on the colour and
    noisy depth only. The perceived objects are then *labelled* with the ids of the
    simulated objects nearest to them of the same class (labels only: the rollout's
    per-action checks name objects by their scene ids); poses, sizes, classes and
    supports stay perception's own.
    """
    import itertools

    from desk_tamp.perception.pipeline import perceive_scene
    from desk_tamp.sim.camera import select_renderer
    from desk_tamp.sim.desk_snapshot import capture_snapshot, desk_camera
    from desk_tamp.sim.readback import read_state

    camera = desk_camera(scene)
    calls = itertools.count()
    renderers: dict[int, Any] = {}

    def observe(world: Any) -> Any:
        bc = world.sim.bc
        renderer = renderers.setdefault(id(bc), select_renderer(bc, prefer_egl=False))
        snapshot = capture_snapshot(bc, camera=camera, renderer=renderer,
                                    seed=seed * 1000 + next(calls),
                                    source=f"rollout of {scene.name}")
        perceived = perceive_scene(snapshot, name=scene.name).scene
        return relabel_like(perceived, read_state(world).scene)

    return observe


def relabel_like(perceived: Any, reference: Any) -> Any:
    """``perceived`` with each object renamed to the nearest same-kind object of ``reference``.

    Greedy by distance between footprint centres; an object with no same-kind partner
    within 0.05 m keeps its perceived id. Supports are renamed with their objects.
    """
    import dataclasses
    import math

    pairs = sorted(
        (math.dist((p.pose.x_m, p.pose.y_m), (r.pose.x_m, r.pose.y_m)), p.id, r.id)
        for p in perceived.objects for r in reference.objects if p.kind == r.kind)
    names: dict[str, str] = {}
    taken: set[str] = set()
    for distance, pid, rid in pairs:
        if distance <= 0.05 and pid not in names and rid not in taken:
            names[pid] = rid
            taken.add(rid)
    free = {o.id for o in perceived.objects} - set(names)
    for pid in free:  # keep unmatched ids unless they collide with a taken name
        names[pid] = pid if pid not in taken else f"{pid}_unmatched"
    objects = tuple(dataclasses.replace(o, id=names[o.id],
                                        support=names.get(o.support, o.support))
                    for o in perceived.objects)
    return dataclasses.replace(perceived, objects=objects)


class CameraView:
    """Observer and StateReader of the real desk: one D415 frame, perceived, per look.

    Each look captures an aligned frame, saves nothing, perceives it with the default
    detector and labels the perceived objects with the reference scene's ids (nearest of
    the same class within 5 cm; labels only). Needs the arm out of the camera's view.
    """

    name = "perception: RealSense D415 frame, weights-free geometric detector"
    needs_clear_view = True

    def __init__(self, *, T_base_camera: Any, seed: int) -> None:
        self.T_base_camera = T_base_camera
        self.seed = seed

    def observe(self, *, reference: Any) -> Any:
        """The desk as the camera sees it now, labelled like ``reference``."""
        from desk_tamp.perception.pipeline import perceive_scene

        perceived = perceive_scene(self.snapshot(), name=reference.name).scene
        return relabel_like(perceived, reference)

    def read(self, *, reference: Any) -> Any:
        """:meth:`observe` as a DeskState (nothing is known to be off the table)."""
        from desk_tamp.execution.observer import DeskState

        return DeskState(self.observe(reference=reference))

    def snapshot(self) -> Any:
        """One D415 frame as a ``perception.snapshot.Snapshot``."""
        return realsense_snapshot(self.T_base_camera)


def realsense_snapshot(T_base_camera: Any) -> Any:
    """Capture one aligned D415 frame into a Snapshot with the given camera pose."""
    from desk_tamp.hardware.realsense import capture_d415
    from desk_tamp.perception.camera import CameraModel
    from desk_tamp.perception.snapshot import Snapshot

    frame = capture_d415()
    camera = CameraModel(intrinsics=frame.intrinsics, T_base_camera=T_base_camera,
                         model=f"RealSense {frame.device}")
    return Snapshot(rgb=frame.rgb, depth_m=frame.depth_m, camera=camera,
                    source=f"captured: {frame.device}, aligned to colour")
