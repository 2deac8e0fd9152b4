"""A pinhole camera rendered by pybullet: intrinsics, pose, one RGB-D-segmentation frame.

Frames and conventions
----------------------
* World frame: the pybullet world = the UR5e base frame (z up, metres).
* Camera frame (OpenCV convention): origin at the optical centre, x right in the
  image, y down in the image, z forward along the optical axis. ``T_world_camera``
  maps camera coordinates to world coordinates (``p_world = T @ p_camera``).
* Pixels (OpenCV convention): ``u`` is the column, ``v`` the row, ``(0, 0)`` the
  *centre* of the top-left pixel, so ``u = fx * x / z + cx`` and ``v = fy * y / z + cy``.
  A centred principal point is ``cx = (width_px - 1) / 2``.
* ``depth_m`` is the metric depth along the optical axis (the camera-frame ``z`` of
  the surface seen in each pixel), the quantity a RealSense reports, linearised from
  pybullet's OpenGL depth buffer; pixels that hit nothing read ``far_m``.
* ``seg`` is the pybullet body unique id seen in each pixel, ``-1`` for none.

Renderers
---------
pybullet renders ``DIRECT`` clients with its software TinyRenderer unless the EGL
plugin is loaded on that client (:func:`enable_egl`); with the plugin loaded every
``getCameraImage`` of that client goes through EGL/OpenGL, whatever renderer flag is
passed (checked with pybullet 3.2.7: the flag is then ignored). So the renderer
is a property of the client: call :func:`select_renderer` (or :func:`enable_egl`) once
per client and pass its result to :func:`render`.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import pybullet
from numpy.typing import ArrayLike, NDArray
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.errors import InputError
from desk_tamp.pinhole import Intrinsics

# OpenCV camera axes expressed in OpenGL camera axes (x right, y up, z backward).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


class Renderer(StrEnum):
    """Which pybullet rasteriser produced (or should produce) a frame."""

    EGL = "egl"  # EGL plugin + ER_BULLET_HARDWARE_OPENGL (GPU, or Mesa llvmpipe on CPU)
    TINY = "tiny"  # ER_TINY_RENDERER, pybullet's built-in software rasteriser


@dataclass(frozen=True)
class CameraIntrinsics(Intrinsics):
    """Pinhole intrinsics (:class:`desk_tamp.pinhole.Intrinsics`) plus the render clip
    range: ``near_m, far_m`` bound the rendered depth (m)."""

    near_m: float = 0.05
    far_m: float = 5.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 < self.near_m < self.far_m:
            raise InputError("intrinsics", f"near {self.near_m} m, far {self.far_m} m; "
                             "valid: 0 < near < far")

    @classmethod
    def clipped(cls, intrinsics: Intrinsics, *, near_m: float, far_m: float) -> CameraIntrinsics:
        """``intrinsics`` rendered between ``near_m`` and ``far_m`` (m)."""
        fields = {f.name: getattr(intrinsics, f.name) for f in dataclasses.fields(Intrinsics)}
        return cls(**fields, near_m=near_m, far_m=far_m)

    @classmethod
    def from_fov(
        cls,
        *,
        width_px: int,
        height_px: int,
        hfov_deg: float | None = None,
        vfov_deg: float | None = None,
        near_m: float = 0.05,
        far_m: float = 5.0,
    ) -> CameraIntrinsics:
        """Centred intrinsics from the full horizontal and/or vertical field of view (deg).

        Give one angle for square pixels (the other follows from the aspect ratio), or
        both for independent ``fx``/``fy``.
        """
        if hfov_deg is None and vfov_deg is None:
            raise InputError("fov", "neither hfov_deg nor vfov_deg given; valid: one or both")
        for name, angle in (("hfov_deg", hfov_deg), ("vfov_deg", vfov_deg)):
            if angle is not None and not 0.0 < angle < 180.0:
                raise InputError(name, f"{angle}; valid: 0 < angle < 180")
        fx = None if hfov_deg is None else 0.5 * width_px / math.tan(math.radians(hfov_deg) / 2)
        fy = None if vfov_deg is None else 0.5 * height_px / math.tan(math.radians(vfov_deg) / 2)
        fx = fy if fx is None else fx
        fy = fx if fy is None else fy
        return cls(width_px=width_px, height_px=height_px, fx_px=fx, fy_px=fy,
                   cx_px=(width_px - 1) / 2.0, cy_px=(height_px - 1) / 2.0,
                   near_m=near_m, far_m=far_m)

    @property
    def hfov_deg(self) -> float:
        """Full horizontal field of view (deg) of the image (``width_px / fx``)."""
        return math.degrees(2.0 * math.atan(0.5 * self.width_px / self.fx_px))

    @property
    def vfov_deg(self) -> float:
        """Full vertical field of view (deg) of the image (``height_px / fy``)."""
        return math.degrees(2.0 * math.atan(0.5 * self.height_px / self.fy_px))

    def gl_projection(self) -> list[float]:
        """The OpenGL projection matrix for pybullet (column-major, 16 floats).

        Derived so that the pixel centres of pybullet's image (row 0 at the top) obey
        the OpenCV pinhole model above: ``P[0,0] = 2 fx / W``,
        ``P[0,2] = 1 - 2 (cx + 0.5) / W``, ``P[1,1] = 2 fy / H``,
        ``P[1,2] = 2 (cy + 0.5) / H - 1``, standard OpenGL depth rows.
        """
        w, h, n, f = self.width_px, self.height_px, self.near_m, self.far_m
        p = np.zeros((4, 4))
        p[0, 0] = 2.0 * self.fx_px / w
        p[0, 2] = 1.0 - 2.0 * (self.cx_px + 0.5) / w
        p[1, 1] = 2.0 * self.fy_px / h
        p[1, 2] = 2.0 * (self.cy_px + 0.5) / h - 1.0
        p[2, 2] = -(f + n) / (f - n)
        p[2, 3] = -2.0 * f * n / (f - n)
        p[3, 2] = -1.0
        return p.flatten(order="F").tolist()


@dataclass(frozen=True)
class CameraPose:
    """The camera's pose in the world: ``T_world_camera`` (4x4, OpenCV camera axes)."""

    T_world_camera: NDArray[np.float64] = field(repr=False)

    def __post_init__(self) -> None:
        t = np.array(self.T_world_camera, dtype=float)
        if t.shape != (4, 4):
            raise InputError("T_world_camera", f"shape {t.shape}; valid: (4, 4)")
        rot = t[:3, :3]
        if (not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6)
                or not np.isclose(np.linalg.det(rot), 1.0, atol=1e-6)
                or not np.allclose(t[3], [0, 0, 0, 1])):
            raise InputError("T_world_camera", "not a rigid transform; valid: rotation with "
                             "det 1 and last row [0, 0, 0, 1]")
        t.flags.writeable = False
        object.__setattr__(self, "T_world_camera", t)

    @classmethod
    def look_at(
        cls,
        *,
        eye_m: ArrayLike,
        target_m: ArrayLike,
        up_world: ArrayLike = (0.0, 0.0, 1.0),
    ) -> CameraPose:
        """A camera at ``eye_m`` (world, m) whose optical axis passes through ``target_m``.

        The image's "up" (-y of the camera) is as close to ``up_world`` as possible;
        ``up_world`` must not be parallel to the viewing direction.
        """
        eye, target = np.asarray(eye_m, float), np.asarray(target_m, float)
        z = target - eye
        if np.linalg.norm(z) < 1e-9:
            raise InputError("target_m", "equals eye_m; valid: a distinct point")
        z /= np.linalg.norm(z)
        x = np.cross(z, np.asarray(up_world, float))
        if np.linalg.norm(x) < 1e-9:
            raise InputError("up_world", "parallel to the viewing direction; valid: any other")
        x /= np.linalg.norm(x)
        t = np.eye(4)
        t[:3, 0], t[:3, 1], t[:3, 2], t[:3, 3] = x, np.cross(z, x), z, eye
        return cls(t)

    @property
    def position_m(self) -> NDArray[np.float64]:
        """The optical centre in the world (m)."""
        return self.T_world_camera[:3, 3]

    def gl_view(self) -> list[float]:
        """pybullet's view matrix (world → OpenGL camera, column-major, 16 floats)."""
        return np.linalg.inv(self.T_world_camera @ _CV_TO_GL).flatten(order="F").tolist()

    def project(
        self, intrinsics: CameraIntrinsics, points_world_m: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Project world points (N,3, m) to pixels: ``(uv_px (N,2), depth_m (N,))``."""
        pts = np.atleast_2d(np.asarray(points_world_m, float))
        p_cam = (np.linalg.inv(self.T_world_camera) @ np.c_[pts, np.ones(len(pts))].T)[:3].T
        z = p_cam[:, 2]
        uv = np.c_[intrinsics.fx_px * p_cam[:, 0] / z + intrinsics.cx_px,
                   intrinsics.fy_px * p_cam[:, 1] / z + intrinsics.cy_px]
        return uv, z


def _as_pose(T_world_camera: CameraPose | ArrayLike) -> CameraPose:
    return T_world_camera if isinstance(T_world_camera, CameraPose) else CameraPose(
        np.asarray(T_world_camera, float))


@dataclass(frozen=True)
class Frame:
    """One rendered image set: ``rgb`` (H,W,3 uint8), ``depth_m`` (H,W float32, along the
    optical axis, m), ``seg`` (H,W int32 body ids, -1 none), with the camera that saw it."""

    rgb: NDArray[np.uint8] = field(repr=False)
    depth_m: NDArray[np.float32] = field(repr=False)
    seg: NDArray[np.int32] = field(repr=False)
    intrinsics: CameraIntrinsics
    pose: CameraPose
    renderer: Renderer

    def __post_init__(self) -> None:
        for name in ("rgb", "depth_m", "seg"):
            getattr(self, name).flags.writeable = False


def enable_egl(bc: BulletClient) -> bool:
    """Load pybullet's EGL renderer plugin on this client; ``True`` if it loaded.

    Call once per client (each DIRECT client is its own physics server). Afterwards
    every camera image of the client is rendered by EGL/OpenGL, headless (a GPU when
    one is visible, else Mesa's llvmpipe on the CPU).
    """
    spec = importlib.util.find_spec("eglRenderer")
    if spec is None or spec.origin is None:
        return False
    try:
        plugin_id = bc.loadPlugin(spec.origin, "_eglRendererPlugin")
    except pybullet.error:
        return False
    return plugin_id >= 0


def select_renderer(bc: BulletClient, *, prefer_egl: bool = True) -> Renderer:
    """Set up this client's renderer once: EGL if wanted and it loads, else TinyRenderer."""
    return Renderer.EGL if prefer_egl and enable_egl(bc) else Renderer.TINY


def programmatic_mesh_bodies(bc: BulletClient) -> tuple[int, ...]:
    """Bodies of this client with a visual mesh given by vertices (no mesh file): the
    table slab of a non-rectangular outline and the triangle rulers. TinyRenderer draws
    them; pybullet's EGL plugin cannot ("issue extracting mesh") and crashes on render."""
    found = []
    for k in range(bc.getNumBodies()):
        body = bc.getBodyUniqueId(k)
        if any(shape[2] == pybullet.GEOM_MESH and not shape[4]
               for shape in bc.getVisualShapeData(body)):
            found.append(body)
    return tuple(found)


def check_drawable(bc: BulletClient, renderer: Renderer) -> None:
    """Raise :class:`InputError` if ``renderer`` cannot draw every body of the client.

    TinyRenderer draws every shape the world builds (boxes, cylinders, the plane and
    meshes with their triangles listed); EGL cannot draw vertex meshes."""
    if renderer is Renderer.EGL:
        bodies = programmatic_mesh_bodies(bc)
        if bodies:
            raise InputError("renderer", f"egl cannot draw the vertex meshes of bodies "
                             f"{list(bodies)} (a non-rectangular table, triangle rulers); "
                             "valid: tiny")


def render(
    bc: BulletClient,
    *,
    intrinsics: CameraIntrinsics,
    T_world_camera: CameraPose | ArrayLike,
    renderer: Renderer,
) -> Frame:
    """Render one RGB, depth (m, along the optical axis) and segmentation frame.

    ``renderer`` must be what :func:`select_renderer` returned for this client (see
    the module notes: the EGL plugin, once loaded, renders every image of its client).
    Raises :class:`InputError` when the renderer cannot draw a body (:func:`check_drawable`).
    """
    pose = _as_pose(T_world_camera)
    check_drawable(bc, renderer)
    if renderer is Renderer.EGL:
        flag, projection = pybullet.ER_BULLET_HARDWARE_OPENGL, intrinsics.gl_projection()
    else:
        # TinyRenderer samples pixel (u, v) at (u - 0.5, v + 0.5) of the OpenGL model
        # (measured with pybullet 3.2.7: silhouette centroids and the depth of an oblique
        # plane); moving the principal point by the opposite amount makes
        # its pixels obey the same pinhole model as EGL's (residual < 0.01 px).
        flag = pybullet.ER_TINY_RENDERER
        projection = dataclasses.replace(intrinsics, cx_px=intrinsics.cx_px - 0.5,
                                         cy_px=intrinsics.cy_px + 0.5).gl_projection()
    w, h = intrinsics.width_px, intrinsics.height_px
    _, _, rgba, depth_buffer, seg = bc.getCameraImage(
        w, h, viewMatrix=pose.gl_view(), projectionMatrix=projection, renderer=flag)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
    d = np.asarray(depth_buffer, dtype=np.float64).reshape(h, w)
    n, f = intrinsics.near_m, intrinsics.far_m
    depth_m = (f * n / (f - (f - n) * d)).astype(np.float32)
    seg_ids = np.asarray(seg, dtype=np.int64).reshape(h, w)
    seg_ids = np.where(seg_ids < 0, -1, seg_ids & ((1 << 24) - 1)).astype(np.int32)
    return Frame(rgb=rgb, depth_m=depth_m, seg=seg_ids, intrinsics=intrinsics, pose=pose,
                 renderer=renderer)


# --- cameras of this project -------------------------------------------------------------

# Intel RealSense D415 colour camera (OmniVision OV2740), Intel RealSense D400 Series
# Product Family Datasheet (doc. 337029), table "Depth Camera SKU properties":
# colour FOV H 69 x V 42 x D 77 deg (+-1; rev 003 lists 69.4 x 42.5 +-3/+-2) at 16:9
# 1920x1080; depth FOV 65 x 40 deg at 16:9 HD, 50 x 40 deg at 4:3 VGA. The 4:3 modes
# crop the sensor horizontally and keep the vertical FOV (Intel support, librealsense
# issue #7170: HFOV about 55 deg at 640x480; a D435 user measured 54.7 x 42.4 deg at
# 640x480 colour, librealsense issue #2141). Depth is assumed aligned to colour
# (rs2::align), as perception will use it, so one pinhole serves both streams.
D415_COLOR_VFOV_DEG = 42.5
D415_MIN_DEPTH_M = 0.16  # D400 family spec table: D415 range 0.16 m to 10 m+; used as near_m
D415_MOUNT_HEIGHT_M = 0.74  # issue 4: mounted 0.74 m above the table, looking down


def d415_intrinsics(*, width_px: int = 640, height_px: int = 480) -> CameraIntrinsics:
    """A RealSense D415 colour (and aligned depth) camera: square pixels, the datasheet's
    vertical FOV of 42.5 deg, centred principal point. At 640x480 this gives
    fx = fy = 617.1 px, i.e. 54.8 x 42.5 deg (sources in the module constants)."""
    return CameraIntrinsics.from_fov(width_px=width_px, height_px=height_px,
                                     vfov_deg=D415_COLOR_VFOV_DEG,
                                     near_m=D415_MIN_DEPTH_M, far_m=3.0)


def top_down_pose(
    *,
    above_xy_m: tuple[float, float] = (0.5, 0.0),
    table_z_m: float = 0.0,
    height_m: float = D415_MOUNT_HEIGHT_M,
) -> CameraPose:
    """A camera ``height_m`` above the table at ``above_xy_m``, optical axis straight down.

    Image right is world -y and image down is world -x (the robot base, at x = 0, is
    at the bottom of the image when the camera is over the desk at x > 0).
    """
    t = np.eye(4)
    t[:3, 0] = (0.0, -1.0, 0.0)
    t[:3, 1] = (-1.0, 0.0, 0.0)
    t[:3, 2] = (0.0, 0.0, -1.0)
    t[:3, 3] = (above_xy_m[0], above_xy_m[1], table_z_m + height_m)
    return CameraPose(t)


def overview_intrinsics(*, width_px: int = 640, height_px: int = 480) -> CameraIntrinsics:
    """The video overview camera: square pixels, 60 deg horizontal FOV."""
    return CameraIntrinsics.from_fov(width_px=width_px, height_px=height_px, hfov_deg=60.0,
                                     near_m=0.05, far_m=6.0)


def overview_pose() -> CameraPose:
    """An oblique view of the desk (x 0.2..0.8 m, y -0.45..0.45 m, z = 0) and the robot at
    the origin, from in front of the desk, to one side and above."""
    return CameraPose.look_at(eye_m=(1.75, -0.95, 1.05), target_m=(0.4, 0.0, 0.2))
