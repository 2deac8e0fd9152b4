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
from desk_tamp.symbolic.sas import to_sas
from desk_tamp.symbolic.task import GroundTask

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
            raise InputError("planner", "fd needs Fast Downward, which is not installed; "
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
        with tempfile.TemporaryDirectory(prefix="desk-tamp-fd-") as tmp:
            work = Path(tmp)
            (work / "domain.pddl").write_text(domain_pddl)
            (work / "problem.pddl").write_text(problem_pddl)
            cmd = [sys.executable, str(_driver()), "--plan-file", "plan", "--alias", self.alias,
                   "domain.pddl", "problem.pddl"]
            return self._finish(_run(cmd, cwd=work, stdin_path=None, time_limit_s=time_limit_s),
                                work / "plan", start=start, time_limit_s=time_limit_s)

    def solve_task(self, task: GroundTask, *, time_limit_s: float) -> PlanResult:
        """Search a task grounded by desk-tamp (``desk_tamp.symbolic.task``) with
        ``TASK_SEARCH``, written straight to SAS+ (no translator run)."""
        start = time.perf_counter()
        if task.trivial:
            return PlanResult(status=PlanStatus.SOLVED, plan=(), planner=self.name, time_s=0.0)
        with tempfile.TemporaryDirectory(prefix="desk-tamp-fd-") as tmp:
            work = Path(tmp)
            (work / "output.sas").write_text(to_sas(task))
            cmd = [str(_search_binary()), "--search", TASK_SEARCH,
                   "--internal-plan-file", "plan"]
            return self._finish(_run(cmd, cwd=work, stdin_path=work / "output.sas",
                                     time_limit_s=time_limit_s),
                                work / "plan", start=start, time_limit_s=time_limit_s)

    def _finish(self, ran: tuple[int, str, str] | None, plan_file: Path, *, start: float,
                time_limit_s: float) -> PlanResult:
        elapsed = time.perf_counter() - start
        if ran is None:
            return PlanResult(status=PlanStatus.TIMEOUT, plan=(), planner=self.name,
                              time_s=elapsed, reason=f"no plan within the {time_limit_s:g} s limit",
                              cut_by_time_limit=True)
        code, stdout, stderr = ran
        if code in _SOLVED:
            lines = plan_file.read_text().splitlines()
            steps = tuple(PlanStep.parse(line) for line in lines if line.startswith("("))
            return PlanResult(status=PlanStatus.SOLVED, plan=steps, planner=self.name,
                              time_s=elapsed, expanded=_expanded(stdout))
        if code in _UNSOLVABLE:
            return PlanResult(status=PlanStatus.UNSOLVABLE, plan=(), planner=self.name,
                              time_s=elapsed, reason="Fast Downward proved the task "
                                                     f"unsolvable (exit {code})")
        if code in _OUT_OF_TIME:
            return PlanResult(status=PlanStatus.TIMEOUT, plan=(), planner=self.name,
                              time_s=elapsed, reason="Fast Downward ran out of time",
                              cut_by_time_limit=True)
        tail = (stderr or stdout).strip().splitlines()[-1:] or ["no output"]
        raise PlannerUnavailableError(f"Fast Downward failed with exit {code}: {tail[0]}")


TASK_SEARCH = "let(hff, ff(), lazy_greedy([hff], preferred=[hff], reopen_closed=false))"
"""The search for tasks desk-tamp grounds: ``lama-first`` (``driver/aliases.py`` of the
wheel) without its landmark heuristic, i.e. lazy greedy best-first search with hFF and
preferred operators (complete). Measured on a random 80-object desk (4,023 ground
actions, loaded 2-core machine): finding lama-first's landmarks took 1.9 s of its
2.1 s; without them the search took 0.08 s (289 states expanded for a 207-step plan)."""


def _search_binary() -> Path:
    return _driver().parent / "builds" / "release" / "bin" / "downward"


def _run(cmd: list[str], *, cwd: Path, stdin_path: Path | None, time_limit_s: float
         ) -> tuple[int, str, str] | None:
    """Run ``cmd`` in its own session; None when it was killed at the time limit."""
    stdin = stdin_path.open("rb") if stdin_path is not None else subprocess.DEVNULL
    try:
        proc = subprocess.Popen(cmd, cwd=cwd, stdin=stdin, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            stdout, stderr = proc.communicate(timeout=time_limit_s)
        except subprocess.TimeoutExpired:
            _kill_group(proc)
            return None
        except BaseException:
            _kill_group(proc)
            raise
    finally:
        if stdin_path is not None:
            stdin.close()
    return proc.returncode, stdout, stderr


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
