"""The pen holder is found and measured when a ruler or triangle stands in it leaning out.

The frames are the desk camera's snapshots (D415 model, noisy depth) from
``desk-tamp bench rollout C423 --seed 0 --perception`` and ``... C432 ...`` at 0917a3d,
taken right after the robot put the ruler (C423) or the triangle (C432) in the cup: it
leans out of the cup over the table's edge. There, the segmentation gave the cup's walls
to the off-table marker and perception answered "no pen holder". The built-in cup stands
at (0.30, 0.36) m, 45 mm in radius, 100 mm tall.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from desk_tamp.perception.pipeline import perceive_scene
from desk_tamp.perception.snapshot import load_snapshot

FRAMES = Path(__file__).parent / "frames"


@pytest.mark.parametrize("frame", ["c423_ruler_leaning_out", "c432_triangle_leaning_out"])
def test_holder_found_with_a_flat_object_leaning_out(frame: str) -> None:
    result = perceive_scene(load_snapshot(FRAMES / frame), name=frame)
    holder = result.output.holder
    assert holder is not None
    assert math.hypot(holder.x_m - 0.30, holder.y_m - 0.36) < 0.003
    assert abs(holder.radius_m - 0.045) < 0.002
    assert abs(holder.height_m - 0.100) < 0.004
    # The flat object leaning out is seen standing in the cup (it protrudes above the rim).
    assert len(result.output.in_holder) >= 1
    assert result.scene.resting_on("holder")
