"""Fast Downward behind the Planner seam, from the ``up-fast-downward`` wheel (extra ``fd``).

Runs the wheel's driver in a subprocess with the ``lama-first`` configuration
(lazy GBFS with hFF and hLM, preferred operators; complete), killed at the time
limit.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from importlib.util import find_spec
from pathlib import Path

from desk_tamp.errors import InputError, PlannerUnavailableError
from desk_tamp.symbolic.planner import ActionKey, PlanResult, PlanStatus, PlanStep

# Exit codes of the Fast Downward driver (fast-downward.org, "Exit codes").
_SOLVED = {0}
_UNSOLVABLE = {10, 11, 12}
_OUT_OF_TIME = {23}


def available() -> bool:
    """True when the ``up-fast-downward`` wheel is installed."""
    return find_spec("up_fast_downward") is not None


def _driver() -> Path:
    # Locate the wheel's driver without importing the package, which would pull in
    # unified-planning; we call the driver directly.
    spec = find_spec("up_fast_downward")
    assert spec is not None and spec.submodule_search_locations
    return Path(next(iter(spec.submodule_search_locations))) / "downward" / "fast-downward.py"


class FastDownwardPlanner:
    """Fast Downward (lama-first) in a subprocess."""

    name = "fd"

    def __init__(self, alias: str = "lama-first") -> None:
        if not available():
            raise InputError("--planner", "fd needs Fast Downward, which is not installed; "
                                          "install the extra: pip install 'desk-tamp[fd]'")
        self.alias = alias

    def solve(
        self,
        domain_pddl: str,
        problem_pddl: str,
        *,
        time_limit_s: float,
        excluded: frozenset[ActionKey] = frozenset(),
    ) -> PlanResult:
        """Plan within ``time_limit_s`` seconds of wall time (the subprocess is killed then).

        Fast Downward cannot be told to avoid ground actions: with ``excluded`` it
        answers UNSOLVABLE with that reason (replanning around failures uses pyperplan).
        """
        start = time.perf_counter()
        if excluded:
            return PlanResult(status=PlanStatus.UNSOLVABLE, plan=(), planner=self.name, time_s=0.0,
                              reason="the fd backend cannot exclude actions; replan with "
                                     "pyperplan")
        driver = _driver()
        with tempfile.TemporaryDirectory(prefix="desk-tamp-fd-") as tmp:
            work = Path(tmp)
            (work / "domain.pddl").write_text(domain_pddl)
            (work / "problem.pddl").write_text(problem_pddl)
            cmd = [sys.executable, str(driver), "--plan-file", "plan", "--alias", self.alias,
                   "domain.pddl", "problem.pddl"]
            # The driver starts the search binary as its own child: run it in a new
            # session so a timeout can kill the whole group, not just the driver.
            proc = subprocess.Popen(cmd, cwd=work, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True, start_new_session=True)
            try:
                stdout, stderr = proc.communicate(timeout=time_limit_s)
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                return PlanResult(status=PlanStatus.TIMEOUT, plan=(), planner=self.name,
                                  time_s=time.perf_counter() - start,
                                  reason=f"no plan within the {time_limit_s:g} s limit",
                                  cut_by_time_limit=True)
            except BaseException:
                _kill_group(proc)
                raise
            elapsed = time.perf_counter() - start
            if proc.returncode in _SOLVED:
                lines = (work / "plan").read_text().splitlines()
                steps = tuple(PlanStep.parse(line) for line in lines if line.startswith("("))
                return PlanResult(status=PlanStatus.SOLVED, plan=steps, planner=self.name,
                                  time_s=elapsed, expanded=_expanded(stdout))
            if proc.returncode in _UNSOLVABLE:
                return PlanResult(status=PlanStatus.UNSOLVABLE, plan=(), planner=self.name,
                                  time_s=elapsed, reason="Fast Downward proved the task "
                                                         f"unsolvable (exit {proc.returncode})")
            if proc.returncode in _OUT_OF_TIME:
                return PlanResult(status=PlanStatus.TIMEOUT, plan=(), planner=self.name,
                                  time_s=elapsed, reason="Fast Downward ran out of time",
                                  cut_by_time_limit=True)
            tail = (stderr or stdout).strip().splitlines()[-1:] or ["no output"]
            raise PlannerUnavailableError(
                f"Fast Downward failed with exit {proc.returncode}: {tail[0]}")


def _kill_group(proc: subprocess.Popen) -> None:
    """Kill the driver and every process it started, then reap the driver."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()


def _expanded(log: str) -> int | None:
    for line in log.splitlines():
        if line.startswith("Expanded ") and " state" in line:
            try:
                return int(line.split()[1])
            except ValueError:
                return None
    return None
