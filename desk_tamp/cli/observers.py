"""The one place that wires the simulator, the camera and perception together into
observers: the desk camera over a scene, a rendered (or captured) snapshot with the D415
depth noise, the ``run --perception`` observer and the real desk's :class:`CameraView`.

Only the snapshot (colour, noisy depth, the camera model) goes to perception; the
simulator's segmentation and poses never do. Every import of ``desk_tamp.sim``,
``desk_tamp.perception`` and ``desk_tamp.hardware`` is inside a function.
"""

from __future__ import annotations

from typing import Any

from desk_tamp.d415 import D415_DESK_MOUNT_HEIGHT_M
from desk_tamp.errors import InputError


def desk_camera(scene: Any, *, width_px: int = 640, height_px: int = 480,
                camera_height_m: float | None = None) -> Any:
    """The default D415 (``perception.camera``) over ``scene``'s table (its top_z_m)."""
    import numpy as np

    from desk_tamp.perception.camera import d415_desk_camera

    height = D415_DESK_MOUNT_HEIGHT_M if camera_height_m is None else camera_height_m
    if not 0.2 <= height <= 3.0:
        raise InputError("--camera-height", f"{height} m; valid: 0.2 to 3 m above the table")
    camera = d415_desk_camera(width_px=width_px, height_px=height_px, height_m=height)
    t = np.array(camera.T_base_camera)
    t[2, 3] += scene.table.top_z_m
    return type(camera)(intrinsics=camera.intrinsics, T_base_camera=t, model=camera.model)


def capture_snapshot(bc: Any, *, camera: Any, renderer: Any, seed: int, source: str,
                     lighting: Any = None) -> Any:
    """Render the pybullet client ``bc`` through ``camera`` and add the D415 depth noise.

    ``lighting`` (a ``desk_tamp.sim.camera.Lighting``) replaces pybullet's default light.
    For the closed loop: call it on the running simulation (``sim.bc``) at any time;
    ``renderer`` is what ``desk_tamp.sim.camera.select_renderer`` returned for that client.
    Only the colour and the noisy depth go into the snapshot (no segmentation, no poses).
    """
    import numpy as np

    from desk_tamp.perception.noise import DepthNoiseModel
    from desk_tamp.perception.snapshot import Snapshot
    from desk_tamp.sim.camera import CameraIntrinsics, CameraPose, render

    i = camera.intrinsics
    far_m = 3.0 + float(camera.T_base_camera[2, 3])
    frame = render(bc, intrinsics=CameraIntrinsics.clipped(i, near_m=0.16, far_m=far_m),
        T_world_camera=CameraPose(np.array(camera.T_base_camera)), renderer=renderer,
        lighting=lighting)
    depth = np.where(frame.depth_m >= 0.999 * far_m, 0.0, frame.depth_m)
    noisy = DepthNoiseModel().apply(depth, rng=np.random.default_rng(seed))
    return Snapshot(rgb=frame.rgb, depth_m=noisy, camera=camera,
                    source=f"{source}; pybullet {renderer.value} render, D415 depth-noise model")


def render_snapshot(scene: Any, *, seed: int, width_px: int = 640, height_px: int = 480,
                    camera_height_m: float | None = None, prefer_egl: bool = False) -> Any:
    """Build ``scene`` in pybullet (seeded), render the desk camera, add D415 noise.

    Returns a ``perception.snapshot.Snapshot``: rendered colour, noisy depth (m, 0 =
    no return), the camera model. The seed drives both the world's random parts and the
    depth noise. The simulator's segmentation and object poses are NOT passed on.
    TinyRenderer is the default: pybullet's EGL renderer does not draw the triangle
    rulers' programmatic meshes ("issue extracting mesh"), and adds shadow artefacts.
    """
    from desk_tamp.sim.camera import select_renderer
    from desk_tamp.sim.config import SimConfig
    from desk_tamp.sim.simulation import Simulation, connect
    from desk_tamp.sim.world import build_world

    camera = desk_camera(scene, width_px=width_px, height_px=height_px,
                         camera_height_m=camera_height_m)
    sim = Simulation(connect(), SimConfig())
    try:
        # The EGL plugin only draws bodies created after it is loaded: select it first.
        renderer = select_renderer(sim.bc, prefer_egl=prefer_egl)
        build_world(scene, sim=sim, seed=seed)
        return capture_snapshot(sim.bc, camera=camera, renderer=renderer, seed=seed,
                                source=f"rendered: scene {scene.name!r}, seed {seed}")
    finally:
        sim.close()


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
