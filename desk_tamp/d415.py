"""The Intel RealSense D415 and where it is mounted: one source for perception, the
simulated camera and the rollout reports.

Datasheet (Intel D400 Series Product Family Datasheet, doc. 337029, table "Depth Camera
SKU properties"): colour FOV 69.4 x 42.5 deg at 16:9 (rev 003; H 69 x V 42 +-1 in older
revisions); the 4:3 modes crop the sensor horizontally and keep the vertical FOV (Intel
support, librealsense issue #7170: about 55 deg horizontal at 640 x 480; a D435 user
measured 54.7 x 42.4 deg at 640 x 480 colour, librealsense issue #2141). So square pixels
give fx = fy = 617.1 px at 640 x 480 (54.8 x 42.5 deg) and 925.7 px at 1280 x 720. Depth
is aligned to colour (rs2::align), so one pinhole serves both streams.

Mount: the paper's D415 hangs :data:`D415_PAPER_MOUNT_HEIGHT_M` above its desk, which at
640 x 480 sees only 0.77 x 0.58 m of table, less than the built-in 0.6 x 0.9 m desk; the
project's default mount, :data:`D415_DESK_MOUNT_HEIGHT_M` over :data:`DESK_CENTRE_XY_M`, is
the lowest at which 640 x 480 holds the whole desk with >= 3 cm margins
(``desk_tamp.perception.camera``'s module note).
"""

from __future__ import annotations

from desk_tamp.pinhole import Intrinsics

D415_COLOR_VFOV_DEG = 42.5
"""Vertical colour FOV of the D415 (deg; datasheet; also the 4:3 modes' vertical FOV)."""
D415_MIN_DEPTH_M = 0.16
"""The D415's minimum depth at its default resolution (m; datasheet: range 0.16 m to 10 m+)."""
D415_PAPER_MOUNT_HEIGHT_M = 0.74
"""The paper's mount: the camera 0.74 m above the table (m)."""
D415_DESK_MOUNT_HEIGHT_M = 0.93
"""This project's default mount height above the table (m): the whole 0.6 x 0.9 m desk in a
640 x 480 view with >= 3 cm margins."""
DESK_CENTRE_XY_M = (0.5, 0.0)
"""Centre of the built-in desk in the base frame (m): the default point under the camera."""


def d415_intrinsics(*, width_px: int = 640, height_px: int = 480) -> Intrinsics:
    """The D415's colour (and aligned depth) intrinsics: square pixels, 42.5 deg vertical
    FOV, centred principal point (pixels)."""
    return Intrinsics.from_vfov(width_px=width_px, height_px=height_px,
                                vfov_deg=D415_COLOR_VFOV_DEG)
