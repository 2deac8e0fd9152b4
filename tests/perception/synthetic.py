"""Synthetic RGB-D frames made with numpy alone: a box-shaped desk seen from above.

Each frame is ray-cast analytically (no renderer): the table top (a rectangle at
z = 0), optional axis-aligned boxes standing on it (each with its own colour), and a
floor 0.75 m below; depth along the optical axis, colour flat per surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from desk_tamp.perception.camera import CameraModel, d415_desk_camera
from desk_tamp.perception.snapshot import Snapshot

TABLE_RGB = (180, 144, 108)
FLOOR_RGB = (235, 235, 235)


@dataclass(frozen=True)
class Box:
    """A box on the table: x/y ranges (m) before it is turned by ``yaw_rad`` about their
    centre, top height (m), colour."""

    x_m: tuple[float, float]
    y_m: tuple[float, float]
    top_m: float
    rgb: tuple[int, int, int]
    yaw_rad: float = 0.0

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether base-frame points (m) lie in the box's footprint."""
        cx, cy = 0.5 * sum(self.x_m), 0.5 * sum(self.y_m)
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        lx = c * (x - cx) + s * (y - cy)
        ly = -s * (x - cx) + c * (y - cy)
        return (np.abs(lx) <= 0.5 * (self.x_m[1] - self.x_m[0])) & (
            np.abs(ly) <= 0.5 * (self.y_m[1] - self.y_m[0]))


def synthetic_snapshot(*, table_x_m: tuple[float, float] = (0.2, 0.8),
                       table_y_m: tuple[float, float] = (-0.45, 0.45),
                       boxes: tuple[Box, ...] = (), camera: CameraModel | None = None,
                       noise_m: float = 0.0, seed: int = 0) -> Snapshot:
    """Ray-cast a desk (+ boxes, tallest drawn on top) and return it as a Snapshot."""
    cam = d415_desk_camera() if camera is None else camera
    i = cam.intrinsics
    u, v = np.meshgrid(np.arange(i.width_px), np.arange(i.height_px))
    rays_cam = np.stack([(u - i.cx_px) / i.fx_px, (v - i.cy_px) / i.fy_px,
                         np.ones(u.shape)], axis=2)
    rot, origin = cam.T_base_camera[:3, :3], cam.T_base_camera[:3, 3]
    rays = rays_cam @ rot.T  # base-frame ray per unit camera-z
    depth = np.zeros(u.shape)
    rgb = np.zeros((*u.shape, 3), np.uint8)

    def hit_plane(z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = (z - origin[2]) / rays[:, :, 2]  # camera-z depth of the plane hit
        return s, origin[0] + s * rays[:, :, 0], origin[1] + s * rays[:, :, 1]

    s, x, y = hit_plane(-0.75)
    depth[:] = s
    rgb[:] = FLOOR_RGB
    s, x, y = hit_plane(0.0)
    on = (x >= table_x_m[0]) & (x <= table_x_m[1]) & (y >= table_y_m[0]) & (y <= table_y_m[1])
    depth[on] = s[on]
    rgb[on] = TABLE_RGB
    for box in sorted(boxes, key=lambda b: b.top_m):
        s, x, y = hit_plane(box.top_m)
        on = box.covers(x, y)
        depth[on] = s[on]
        rgb[on] = box.rgb
    if noise_m > 0.0:
        depth = depth + np.random.default_rng(seed).normal(0.0, noise_m, depth.shape)
        # D415 quantisation (perception.noise.DEPTH_UNIT_M)
        depth = np.round(depth / 0.001) * 0.001
    return Snapshot(rgb=rgb, depth_m=depth.astype(np.float32), camera=cam, source="synthetic")
