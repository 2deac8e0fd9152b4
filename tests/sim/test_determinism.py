"""Same seed, same rollout, whatever the load: the budgets count work, not seconds."""

from __future__ import annotations

import contextlib
import json
import os
import resource
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest

from desk_tamp.execution.report import rollout_record
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.sim.experiments.compare import outcome
from desk_tamp.sim.rollout import RolloutResult, rollout


def rollout_fingerprint(result: RolloutResult) -> tuple[str, list[str]]:
    """The record without wall times, and every refined trajectory as file text."""
    record = json.dumps(outcome(rollout_record(result)), sort_keys=True)
    trajectories = [a.trajectory.to_json() for p in result.plans for a in p.actions]
    return record, trajectories


@contextlib.contextmanager
def busy_cores(count: int) -> Iterator[None]:
    """``count`` processes spinning on the CPU for the duration of the block."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
             for _ in range(count)]
    try:
        time.sleep(0.5)  # let them start spinning
        assert all(p.poll() is None for p in procs)
        yield
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def _children_cpu_s() -> float:
    """CPU seconds used so far by this process's waited-for children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


@pytest.mark.slow
def test_one_rollout_quiet_and_with_the_cores_saturated_is_the_same():
    """C211 plans a free motion with RRTConnect: with the old 0.5 s clock budget its
    simplification (and, slowed enough, its search) was cut at a different point under
    load. Now every trajectory matches byte for byte, and so do the verdicts."""
    scene = builtin_scene("C211")
    quiet = rollout(scene, seed=0)
    spun_before_s = _children_cpu_s()
    with busy_cores(os.cpu_count() or 2):
        loaded = rollout(scene, seed=0)
    spun_s = _children_cpu_s() - spun_before_s
    assert not quiet.cut_by_time_limit and not loaded.cut_by_time_limit
    assert loaded.status is quiet.status and loaded.verdict == quiet.verdict
    quiet_record, quiet_trajectories = rollout_fingerprint(quiet)
    loaded_record, loaded_trajectories = rollout_fingerprint(loaded)
    assert quiet_trajectories and loaded_trajectories == quiet_trajectories
    assert loaded_record == quiet_record
    # The load was real: the spinners took CPU time beside the rollout. (Not a wall-time
    # comparison: on a machine already busy the "quiet" run may be the slower one.)
    assert spun_s > 1.0
