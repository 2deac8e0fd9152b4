"""A rollout video a person can read: the view fitted to the desk, an inset on the hand,
a caption, a verdict frame.

* :func:`fitted_view` places the video camera so that the table outline and the pen
  holder fill the frame (within :data:`FIT_MARGIN`), looking down on the desk's centre
  from :data:`VIEW_ELEVATION_DEG` above the horizon, from the far side of the desk
  (:data:`VIEW_AZIMUTH_DEG`), so the arm reaches towards the camera.
* :class:`RolloutOverlay` decorates every frame: while the robot touches something (a
  carried object, the holder) or the tool centre point is within
  ``PAPER_APPROACH_HEIGHT_M`` of the table (the height every primitive descends from),
  in short the contact phases, an inset in the top corner away from the holder renders the hand from
  :data:`INSET_DISTANCE_M` away; a caption band at the bottom says which action is
  running, its attempt and, once it ends, its result.
* :meth:`RolloutOverlay.verdict_frame` draws the verdict and every object's end state.

Frames are (H, W, 3) uint8 RGB; the caption and the verdict are drawn with OpenCV.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import cv2
import numpy as np
from numpy.typing import NDArray
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.primitives.base import PAPER_APPROACH_HEIGHT_M
from desk_tamp.scene.model import Scene
from desk_tamp.sim.camera import CameraIntrinsics, CameraPose, Renderer, render

VIEW_ELEVATION_DEG = 60.0
"""How far above the horizon the video camera looks down on the desk (deg): steep
enough to see into the holder, oblique enough to see the fingers' height."""
VIEW_AZIMUTH_DEG = 0.0
"""Direction from the desk's centre to the camera, from the base's +x axis (deg): from
the far side of the desk, so the arm reaches towards the camera and hides little."""
FIT_MARGIN = 0.04
"""Share of the frame's half-size left free around the desk."""
INSET_SHARE = 0.36
"""The inset's width as a share of the frame's width (4:3 like the frame)."""
INSET_DISTANCE_M = 0.25
"""Distance of the inset camera from the tool centre point (m)."""
INSET_ELEVATION_DEG = 35.0
"""The inset camera's elevation above the tool centre point (deg)."""
INSET_HFOV_DEG = 50.0
CAPTION_SHARE = 0.075
"""Height of the caption band as a share of the frame's height."""

TcpSource = Callable[[], NDArray[np.float64]]
"""Returns the tool centre point's world position (3,), m."""
TouchSource = Callable[[], bool]
"""Returns whether the robot touches anything but itself now."""


def robot_touches(bc: BulletClient, robot_body: int) -> bool:
    """Whether pybullet holds a contact between ``robot_body`` and any other body."""
    return any(c[2] != robot_body for c in bc.getContactPoints(bodyA=robot_body))


def desk_points_m(scene: Scene) -> NDArray[np.float64]:
    """Points the video must show (world, m): the table corners at the top, the holder's
    rim (16 points round it)."""
    top = scene.table.top_z_m
    outline = np.asarray(scene.table.outline_m)
    pts = [np.c_[outline, np.full(len(outline), top)]]
    h = scene.holder
    angles = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
    pts.append(np.c_[h.x_m + h.radius_m * np.cos(angles), h.y_m + h.radius_m * np.sin(angles),
                     np.full(16, top + h.height_m)])
    return np.vstack(pts)


def _fits(pose: CameraPose, intrinsics: CameraIntrinsics, points: NDArray[np.float64]) -> bool:
    uv, z = pose.project(intrinsics, points)
    if np.any(z <= intrinsics.near_m):
        return False
    half_w = (1.0 - FIT_MARGIN) * intrinsics.width_px / 2.0
    half_h = (1.0 - FIT_MARGIN) * (1.0 - CAPTION_SHARE) * intrinsics.height_px / 2.0
    du = np.abs(uv[:, 0] - intrinsics.cx_px)
    dv = np.abs(uv[:, 1] - intrinsics.cy_px)
    return bool(np.all(du <= half_w) and np.all(dv <= half_h))


def fitted_view(scene: Scene, *, intrinsics: CameraIntrinsics) -> CameraPose:
    """The video camera that frames the table outline and the holder (see the module
    note): the nearest distance along the fixed viewing direction at which every point
    of :func:`desk_points_m` lies in the frame, found by bisection to 1 mm."""
    points = desk_points_m(scene)
    target = np.r_[np.asarray(scene.table.outline_m).mean(axis=0), scene.table.top_z_m]
    el, az = math.radians(VIEW_ELEVATION_DEG), math.radians(VIEW_AZIMUTH_DEG)
    direction = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                          math.sin(el)])

    def pose_at(distance_m: float) -> CameraPose:
        return CameraPose.look_at(eye_m=target + distance_m * direction, target_m=target)

    near, far = 0.2, 0.5
    while not _fits(pose_at(far), intrinsics, points):
        near, far = far, 2.0 * far
        if far > intrinsics.far_m:
            break
    while far - near > 1e-3:
        mid = 0.5 * (near + far)
        near, far = (near, mid) if _fits(pose_at(mid), intrinsics, points) else (mid, far)
    return pose_at(far)


def _text_scale(height_px: int) -> float:
    return max(0.3, 0.45 * height_px / 480.0)


def draw_caption(rgb: NDArray[np.uint8], text: str) -> NDArray[np.uint8]:
    """``rgb`` with a dark band at the bottom holding ``text`` (a copy)."""
    out = rgb.copy()
    h, w = out.shape[:2]
    band = max(10, round(CAPTION_SHARE * h))
    out[h - band:] = (0.25 * out[h - band:]).astype(np.uint8)
    scale = _text_scale(h)
    size, _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    if size[0] > w - 8:  # too long: shrink to fit
        scale *= (w - 8) / size[0]
    cv2.putText(out, text, (4, h - band // 3), cv2.FONT_HERSHEY_SIMPLEX, scale,
                (255, 255, 255), 1, cv2.LINE_AA)
    return out


class RolloutOverlay:
    """Decorates video frames of one rollout: the hand inset and the caption.

    ``follow`` gives it the tool centre point once the robot is loaded; ``caption`` is
    the text of the band (set it from the rollout's progress events).
    """

    def __init__(self, bc: BulletClient, *, scene: Scene, renderer: Renderer,
                 main_pose: CameraPose, intrinsics: CameraIntrinsics) -> None:
        self._bc = bc
        self._renderer = renderer
        self._table_top_z_m = scene.table.top_z_m
        self._main_eye = np.asarray(main_pose.position_m, dtype=float)
        h = scene.holder
        uv, _ = main_pose.project(intrinsics, [(h.x_m, h.y_m, scene.table.top_z_m)])
        #: The inset sits in the top corner away from the holder, so the cup stays in view.
        self.inset_left = bool(uv[0, 0] > intrinsics.cx_px)
        self._tcp: TcpSource | None = None
        self._touching: TouchSource | None = None
        self.caption = f"scene {scene.name}"
        self.inset_frames = 0

    def follow(self, tcp_position: TcpSource, *, touching: TouchSource | None = None) -> None:
        """Follow the hand at ``tcp_position()`` (world, m) in the inset; ``touching()``
        says whether the robot is in contact with something."""
        self._tcp = tcp_position
        self._touching = touching

    def in_contact_phase(self) -> bool:
        """Whether the robot touches something (a carried pen, the holder), or the tool
        centre point is within the approach height of the table."""
        if self._tcp is None:
            return False
        if self._touching is not None and self._touching():
            return True
        return float(self._tcp()[2]) - self._table_top_z_m < PAPER_APPROACH_HEIGHT_M

    def _inset(self, width_px: int) -> NDArray[np.uint8]:
        assert self._tcp is not None
        tcp = np.asarray(self._tcp(), dtype=float)
        towards = self._main_eye[:2] - tcp[:2]
        towards /= max(float(np.linalg.norm(towards)), 1e-9)
        el = math.radians(INSET_ELEVATION_DEG)
        eye = tcp + INSET_DISTANCE_M * np.r_[math.cos(el) * towards, math.sin(el)]
        height_px = round(0.75 * width_px)
        intrinsics = CameraIntrinsics.from_fov(width_px=width_px, height_px=height_px,
                                               hfov_deg=INSET_HFOV_DEG, near_m=0.02, far_m=3.0)
        return render(self._bc, intrinsics=intrinsics,
                      T_world_camera=CameraPose.look_at(eye_m=eye, target_m=tcp),
                      renderer=self._renderer).rgb

    def __call__(self, rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """The decorated frame: inset (in contact phases) and caption."""
        out = rgb.copy()
        w = out.shape[1]
        if self.in_contact_phase():
            inset = self._inset(round(INSET_SHARE * w))
            ih, iw = inset.shape[:2]
            left = 2 if self.inset_left else w - iw - 2
            out[2:2 + ih, left:left + iw] = inset
            cv2.rectangle(out, (left - 1, 1), (left + iw, 2 + ih), (255, 255, 0), 1)
            self.inset_frames += 1
        return draw_caption(out, self.caption)

    def verdict_frame(self, rgb: NDArray[np.uint8], *, headline: str,
                      lines: Sequence[tuple[str, bool]]) -> NDArray[np.uint8]:
        """``rgb`` dimmed with ``headline`` and one line per object (text, goal met)."""
        out = (0.35 * rgb).astype(np.uint8)
        h = out.shape[0]
        scale = _text_scale(h)
        step = max(8, round(30 * scale))
        cv2.putText(out, headline, (8, step + 4), cv2.FONT_HERSHEY_SIMPLEX, 1.6 * scale,
                    (255, 255, 255), 2 if h >= 300 else 1, cv2.LINE_AA)
        for k, (text, ok) in enumerate(lines):
            colour = (120, 255, 120) if ok else (255, 110, 110)
            cv2.putText(out, text, (12, round((k + 2.3) * step)), cv2.FONT_HERSHEY_SIMPLEX,
                        scale, colour, 1, cv2.LINE_AA)
        return out
