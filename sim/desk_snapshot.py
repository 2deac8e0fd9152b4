"""The desk camera over a simulated desk, and its snapshot: the rendered colour with the
D415 depth-noise model on the rendered depth.

Only the snapshot (colour, noisy depth, the camera model) goes to perception; the
simulator's segmentation and poses never do. The CLI's observers
(:mod:`desk_tamp.cli.observers`) and the dataset generator (:mod:`desk_tamp.dataset`)
render through these functions.
"""

from __future__ import annotations

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.d415 import D415_DESK_MOUNT_HEIGHT_M
from desk_tamp.errors import InputError
from desk_tamp.perception.camera import CameraModel, d415_desk_camera
from desk_tamp.perception.noise import DepthNoiseModel
from desk_tamp.perception.snapshot import Snapshot
from desk_tamp.scene.model import Scene
from desk_tamp.sim.camera import (
    CameraIntrinsics,
    CameraPose,
    Lighting,
    Renderer,
    render,
    select_renderer,
)
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import build_world


def desk_camera(scene: Scene, *, width_px: int = 640, height_px: int = 480,
                camera_height_m: float | None = None) -> CameraModel:
    """The default D415 (``perception.camera``) over ``scene``'s table (its top_z_m);
    ``camera_height_m`` above the table (m), the desk mount's by default."""
    height = D415_DESK_MOUNT_HEIGHT_M if camera_height_m is None else camera_height_m
    if not 0.2 <= height <= 3.0:
        raise InputError("camera_height_m", f"{height} m; valid: 0.2 to 3 m above the table")
    camera = d415_desk_camera(width_px=width_px, height_px=height_px, height_m=height)
    t = np.array(camera.T_base_camera)
    t[2, 3] += scene.table.top_z_m
    return type(camera)(intrinsics=camera.intrinsics, T_base_camera=t, model=camera.model)


def capture_snapshot(bc: BulletClient, *, camera: CameraModel, renderer: Renderer, seed: int,
                     source: str, lighting: Lighting | None = None) -> Snapshot:
    """Render the pybullet client ``bc`` through ``camera`` and add the D415 depth noise.

    ``lighting`` replaces pybullet's default light. For the closed loop: call it on the
    running simulation (``sim.bc``) at any time; ``renderer`` is what
    :func:`desk_tamp.sim.camera.select_renderer` returned for that client. Only the colour
    and the noisy depth go into the snapshot (no segmentation, no poses).
    """
    i = camera.intrinsics
    far_m = 3.0 + float(camera.T_base_camera[2, 3])
    frame = render(bc, intrinsics=CameraIntrinsics.clipped(i, near_m=0.16, far_m=far_m),
        T_world_camera=CameraPose(np.array(camera.T_base_camera)), renderer=renderer,
        lighting=lighting)
    depth = np.where(frame.depth_m >= 0.999 * far_m, 0.0, frame.depth_m)
    noisy = DepthNoiseModel().apply(depth, rng=np.random.default_rng(seed))
    return Snapshot(rgb=frame.rgb, depth_m=noisy, camera=camera,
                    source=f"{source}; pybullet {renderer.value} render, D415 depth-noise model")


def render_snapshot(scene: Scene, *, seed: int, width_px: int = 640, height_px: int = 480,
                    camera_height_m: float | None = None, prefer_egl: bool = False) -> Snapshot:
    """Build ``scene`` in pybullet (seeded), render the desk camera, add D415 noise.

    Returns the snapshot: rendered colour, noisy depth (m, 0 = no return), the camera
    model. The seed drives both the world's random parts and the depth noise. The
    simulator's segmentation and object poses are NOT passed on. TinyRenderer is the
    default: pybullet's EGL renderer does not draw the triangle rulers' programmatic
    meshes ("issue extracting mesh"), and adds shadow artefacts.
    """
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
