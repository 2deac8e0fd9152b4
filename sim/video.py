"""Record a rollout to a video file from a fixed camera, on the simulation clock.

``.mp4``: OpenCV ``cv2.VideoWriter`` with the MPEG-4 Part 2 codec (fourcc ``mp4v``),
by default 640x480 at 30 fps. ``.gif``: Pillow, by default 320x240 at 10 fps (GIF
frame delays are whole centiseconds, so 10 fps is exact, and a GIF keeps every frame
in memory until it is written: about 77 kB per 320x240 frame once palettised).

The video is written to a hidden temporary file in the target folder and renamed onto
``path`` by :meth:`VideoRecorder.close` (an atomic rename on POSIX), so ``path`` never
holds a half-written video: a crash leaves at most the hidden ``.<name>.*.part<ext>``
file, and leaving the ``with`` block by an exception removes it.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

import cv2
import numpy as np
from numpy.typing import NDArray
from PIL import Image
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.errors import InputError
from desk_tamp.sim.camera import (
    CameraIntrinsics,
    CameraPose,
    Renderer,
    overview_intrinsics,
    overview_pose,
    render,
)

VIDEO_FIELD = "--video"
MP4_DEFAULT_FPS = 30.0
GIF_DEFAULT_FPS = 10.0
MP4_DEFAULT_SIZE_PX = (640, 480)
GIF_DEFAULT_SIZE_PX = (320, 240)
_SUFFIXES = (".mp4", ".gif")


def _check_path(path: Path) -> None:
    """Raise :class:`InputError` for a bad extension or an unusable folder; writes nothing."""
    if path.suffix.lower() not in _SUFFIXES:
        raise InputError(VIDEO_FIELD, f"{str(path)!r} has extension {path.suffix!r}; "
                         "valid: .mp4 or .gif")
    folder = path.parent
    if not folder.is_dir():
        raise InputError(VIDEO_FIELD, f"folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(VIDEO_FIELD, f"folder {str(folder)!r} is not writable")
    if path.is_dir():
        raise InputError(VIDEO_FIELD, f"{str(path)!r} is a folder; valid: a file path")


def video_intrinsics(path: str | os.PathLike[str]) -> CameraIntrinsics:
    """The default frame of a video at ``path``: the overview camera's 60 deg horizontal
    field of view at the format's default size (see the module notes)."""
    w, h = GIF_DEFAULT_SIZE_PX if Path(path).suffix.lower() == ".gif" else MP4_DEFAULT_SIZE_PX
    return overview_intrinsics(width_px=w, height_px=h)


Decorator = Callable[[NDArray[np.uint8]], NDArray[np.uint8]]
"""Turns a rendered frame into the frame written (same shape), e.g. adds a caption."""


class VideoRecorder:
    """Grabs a frame from one camera every ``1 / fps`` seconds of simulated time.

    Feed it the simulation clock (``maybe_capture(sim.time_s)``, e.g. from the executor's
    loop or a step hook); :meth:`close` writes the file. ``fps`` and ``intrinsics``
    default per format (see the module notes); the pose defaults to the overview camera.
    Use as a context manager to have the file written on success and discarded on error.
    ``decorate``, if given, turns each rendered frame into the one written (a caption,
    an inset); :attr:`last_rgb` is the last rendered frame before decoration.
    """

    def __init__(
        self,
        bc: BulletClient,
        *,
        path: str | os.PathLike[str],
        renderer: Renderer,
        fps: float | None = None,
        intrinsics: CameraIntrinsics | None = None,
        T_world_camera: CameraPose | None = None,
        decorate: Decorator | None = None,
    ) -> None:
        self.path = Path(path)
        _check_path(self.path)
        self.is_gif = self.path.suffix.lower() == ".gif"
        self.fps = fps if fps is not None else (GIF_DEFAULT_FPS if self.is_gif
                                                else MP4_DEFAULT_FPS)
        if not (math.isfinite(self.fps) and 0.0 < self.fps <= 120.0):
            raise InputError("fps", f"{self.fps}; valid: 0 < fps <= 120")
        if intrinsics is None:
            intrinsics = video_intrinsics(self.path)
        self.intrinsics = intrinsics
        self.decorate = decorate
        self.last_rgb: NDArray[np.uint8] | None = None
        self.pose = T_world_camera if T_world_camera is not None else overview_pose()
        self._bc = bc
        self._renderer = renderer
        self.frames_written = 0
        self._t0_s: float | None = None
        self._gif_frames: list[Image.Image] = []
        self._writer: cv2.VideoWriter | None = None
        try:
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.stem}.",
                                       suffix=f".part{self.path.suffix}")
        except OSError as err:
            raise InputError(VIDEO_FIELD, f"cannot write in {str(self.path.parent)!r}: "
                             f"{err.strerror}") from err
        os.close(fd)
        self._tmp_path: Path | None = Path(tmp)
        if not self.is_gif:
            size = (intrinsics.width_px, intrinsics.height_px)
            writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), self.fps, size)
            if not writer.isOpened():
                self._discard()
                raise InputError(VIDEO_FIELD, f"OpenCV cannot open an mp4v writer for {tmp!r}")
            self._writer = writer

    @property
    def is_open(self) -> bool:
        """Whether frames can still be captured (neither closed nor aborted)."""
        return self._tmp_path is not None

    def maybe_capture(self, sim_time_s: float) -> bool:
        """Render and append a frame if a frame period has passed at ``sim_time_s``.

        The first call captures; later calls capture when ``sim_time_s`` reaches the next
        multiple of ``1 / fps`` after it. When the clock jumps over several periods the
        new frame is repeated so the video keeps real-time playback. ``True`` if captured.
        """
        if self._tmp_path is None:
            raise RuntimeError("VideoRecorder.maybe_capture after close/abort")
        if self._t0_s is None:
            self._t0_s = sim_time_s
        # The 1e-9 guards float error: 0.1 s of 1/240 s steps must count as a full period.
        due = math.floor((sim_time_s - self._t0_s) * self.fps + 1e-9) + 1
        if due <= self.frames_written:
            return False
        self._append(self._frame(), due - self.frames_written)
        return True

    def capture_rgb(self) -> NDArray[np.uint8]:
        """Render the recorder's camera now: an (H, W, 3) uint8 RGB image."""
        return render(self._bc, intrinsics=self.intrinsics, T_world_camera=self.pose,
                      renderer=self._renderer).rgb

    def _frame(self) -> NDArray[np.uint8]:
        rgb = self.capture_rgb()
        self.last_rgb = rgb
        return rgb if self.decorate is None else self.decorate(rgb)

    def hold(self, rgb: NDArray[np.uint8], *, duration_s: float) -> int:
        """Append the still ``rgb`` (the recorder's frame size) for ``duration_s`` of video
        (at least one frame), e.g. a final verdict; returns the frames added. The video
        is then that much longer than the simulated time it shows."""
        if self._tmp_path is None:
            raise RuntimeError("VideoRecorder.hold after close/abort")
        want = (self.intrinsics.height_px, self.intrinsics.width_px, 3)
        if rgb.shape != want:
            raise ValueError(f"a still of shape {rgb.shape}; the video's frames are {want}")
        count = max(1, round(duration_s * self.fps))
        self._append(np.ascontiguousarray(rgb, dtype=np.uint8), count)
        if self._t0_s is not None:  # the clock's frames resume after the still
            self._t0_s -= count / self.fps
        return count

    def _append(self, rgb: NDArray[np.uint8], count: int) -> None:
        if self._writer is not None:
            bgr = np.ascontiguousarray(rgb[:, :, ::-1])
            for _ in range(count):
                self._writer.write(bgr)
        else:
            image = Image.fromarray(rgb).quantize(colors=256)
            self._gif_frames.extend([image] * count)
        self.frames_written += count

    def close(self) -> Path:
        """Finish the file and move it onto ``path``; returns ``path``.

        A recorder that never captured renders one frame now, so the file is always a
        valid video. Closing twice is harmless.
        """
        if self._tmp_path is None:
            return self.path
        try:
            if self.frames_written == 0:
                self._append(self._frame(), 1)
            if self._writer is not None:
                self._writer.release()
                self._writer = None
            else:
                first, *rest = self._gif_frames
                first.save(self._tmp_path, format="GIF", save_all=True, append_images=rest,
                           duration=round(1000.0 / self.fps), loop=0)
                self._gif_frames = []
            os.replace(self._tmp_path, self.path)
            self._tmp_path = None
        except BaseException:
            self.abort()
            raise
        return self.path

    def abort(self) -> None:
        """Stop recording and delete the temporary file; ``path`` is left untouched."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        self._gif_frames = []
        self._discard()

    def _discard(self) -> None:
        if self._tmp_path is not None:
            self._tmp_path.unlink(missing_ok=True)
            self._tmp_path = None

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
