"""The motion benchmark returns plausible figures on a handful of queries."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from desk_tamp.bench.motion import (
    Q_DESK_HOME_RAD,
    MotionBenchmark,
    TablePlaneCheck,
    motion_benchmark,
)
from desk_tamp.errors import InputError


def test_benchmark_figures_are_plausible() -> None:
    figures = motion_benchmark(6, seed=3)
    assert isinstance(figures, MotionBenchmark)
    assert dataclasses.is_dataclass(figures)
    assert figures.n_queries == 6 and 0 <= figures.n_solved <= 6
    assert figures.n_segments == figures.n_solved
    assert 0.0 <= figures.straight_line_share <= 1.0
    assert 0.0 < figures.ompl_median_ms <= figures.ompl_p90_ms
    assert figures.check_us > 0.0 and figures.checks_median >= 2
    if figures.n_segments:
        assert figures.toppra_median_ms > 0.0
        assert figures.peak_velocity_ratio <= 1.0 + 1e-9
        assert figures.peak_acceleration_ratio <= 1.0 + 1e-9


def test_table_plane_check_is_a_real_constraint() -> None:
    check = TablePlaneCheck()
    assert check(Q_DESK_HOME_RAD)
    dipped = Q_DESK_HOME_RAD + np.array([0.0, 0.9, 0.0, 0.0, 0.0, 0.0])  # shoulder down
    assert not check(dipped)


def test_benchmark_rejects_bad_query_count() -> None:
    with pytest.raises(InputError) as info:
        motion_benchmark(0)
    assert info.value.field == "n_queries"
