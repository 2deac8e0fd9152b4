"""The camera model perception works with: pinhole intrinsics and the camera's pose.

Frames and conventions (the same as ``desk_tamp.sim.camera``, which renders the images;
perception does not import it because it imports pybullet; both use the core's
:class:`desk_tamp.pinhole.Intrinsics`):

* Base frame: the UR5e base frame (z up, metres); in simulation also the world frame.
* Camera frame (OpenCV): x right in the image, y down, z forward along the optical axis.
  ``T_base_camera`` maps camera coordinates to base coordinates.
* Pixels: ``u`` column, ``v`` row, ``(0, 0)`` the centre of the top-left pixel;
  ``u = fx x / z + cx``, ``v = fy y / z + cy``.
* Depth: metres along the optical axis (the camera-frame ``z``), 0 where invalid.

The D415's datasheet facts and mount heights live in :mod:`desk_tamp.d415` (one source
for perception, the simulated camera and the reports); they are re-exported here.

Mount. The paper's D415 hangs 0.74 m above its desk. At 640 x 480 that sees only
0.77 x 0.58 m of table, less than the built-in desk (0.6 m deep, 0.9 m wide), and at
1280 x 720 1.02 x 0.58 m (the desk's depth still does not fit). The table-edge estimate
needs the edges in view, so the default mount is :data:`D415_DESK_MOUNT_HEIGHT_M` =
0.93 m above the table over the desk's centre, image long axis along the desk's width:
the lowest height at which 640 x 480 holds the whole desk with a margin of at least
3 cm on every side (0.96 x 0.72 m in view). Any other mount works; edges that leave
the image are reported as not observed (``perception.table``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from desk_tamp.d415 import (  # noqa: F401  (the camera facts perception works with)
    D415_COLOR_VFOV_DEG,
    D415_DESK_MOUNT_HEIGHT_M,
    D415_MIN_DEPTH_M,
    D415_PAPER_MOUNT_HEIGHT_M,
    DESK_CENTRE_XY_M,
    d415_intrinsics,
)
from desk_tamp.errors import InputError
from desk_tamp.pinhole import Intrinsics


def _rigid(matrix: ArrayLike, field_name: str) -> NDArray[np.float64]:
    t = np.array(matrix, dtype=float)
    if t.shape != (4, 4) or not np.all(np.isfinite(t)):
        raise InputError(field_name, f"shape {t.shape}; valid: a finite 4x4 matrix")
    rot = t[:3, :3]
    if (not np.allclose(rot.T @ rot, np.eye(3), atol=1e-5)
            or not np.isclose(np.linalg.det(rot), 1.0, atol=1e-5)
            or not np.allclose(t[3], [0.0, 0.0, 0.0, 1.0])):
        raise InputError(field_name, "not a rigid transform; valid: an orthonormal rotation "
                                     "(det 1) and last row [0, 0, 0, 1]")
    t.flags.writeable = False
    return t


@dataclass(frozen=True)
class CameraModel:
    """A calibrated camera: intrinsics and its pose ``T_base_camera`` (4x4, OpenCV axes)."""

    intrinsics: Intrinsics
    T_base_camera: NDArray[np.float64] = field(repr=False)
    model: str = "generic pinhole"

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_base_camera", _rigid(self.T_base_camera, "T_base_camera"))

    def to_dict(self) -> dict[str, Any]:
        """The camera JSON's content (see ``perception.snapshot``)."""
        i = self.intrinsics
        return {"model": self.model,
                "intrinsics": {"width_px": i.width_px, "height_px": i.height_px,
                               "fx_px": i.fx_px, "fy_px": i.fy_px, "cx_px": i.cx_px,
                               "cy_px": i.cy_px},
                "T_base_camera": [[float(v) for v in row] for row in self.T_base_camera]}

    def back_project(self, depth_m: NDArray[np.floating]) -> NDArray[np.float64]:
        """Base-frame points (H, W, 3, m) of every pixel of a depth image (NaN where 0)."""
        i = self.intrinsics
        h, w = depth_m.shape
        z = np.where(depth_m > 0.0, depth_m, np.nan).astype(np.float64)
        u = (np.arange(w, dtype=np.float64) - i.cx_px) / i.fx_px
        v = (np.arange(h, dtype=np.float64) - i.cy_px) / i.fy_px
        rot, t = self.T_base_camera[:3, :3], self.T_base_camera[:3, 3]
        # p_base = R [u z, v z, z] + t, evaluated per axis without an (H, W, 3) temporary.
        out = np.empty((h, w, 3))
        for k in range(3):
            out[:, :, k] = z * (rot[k, 0] * u[None, :] + rot[k, 1] * v[:, None] + rot[k, 2])
            out[:, :, k] += t[k]
        return out

    def project(self, points_base_m: ArrayLike) -> tuple[NDArray[np.float64],
                                                         NDArray[np.float64]]:
        """Project base-frame points (N, 3, m) to pixels: ``(uv_px (N, 2), depth_m (N,))``."""
        pts = np.atleast_2d(np.asarray(points_base_m, dtype=float))
        inv = np.linalg.inv(self.T_base_camera)
        p = pts @ inv[:3, :3].T + inv[:3, 3]
        i = self.intrinsics
        z = p[:, 2]
        uv = np.c_[i.fx_px * p[:, 0] / z + i.cx_px, i.fy_px * p[:, 1] / z + i.cy_px]
        return uv, z


def top_down_T_base_camera(*, above_xy_m: tuple[float, float] = DESK_CENTRE_XY_M,
                           table_z_m: float = 0.0,
                           height_m: float = D415_DESK_MOUNT_HEIGHT_M) -> NDArray[np.float64]:
    """A camera ``height_m`` above the table at ``above_xy_m`` looking straight down.

    Image right is base -y (the long image axis along the desk's width), image down is
    base -x (the robot at the bottom of the image).
    """
    t = np.eye(4)
    t[:3, 0] = (0.0, -1.0, 0.0)
    t[:3, 1] = (-1.0, 0.0, 0.0)
    t[:3, 2] = (0.0, 0.0, -1.0)
    t[:3, 3] = (above_xy_m[0], above_xy_m[1], table_z_m + height_m)
    return t


def d415_desk_camera(*, width_px: int = 640, height_px: int = 480,
                     height_m: float = D415_DESK_MOUNT_HEIGHT_M) -> CameraModel:
    """The default D415: ``width_px x height_px`` colour + aligned depth, looking down on
    the desk's centre from ``height_m`` above the table (z = 0)."""
    return CameraModel(intrinsics=d415_intrinsics(width_px=width_px, height_px=height_px),
                       T_base_camera=top_down_T_base_camera(height_m=height_m),
                       model="Intel RealSense D415 (colour, depth aligned to colour)")
