"""Running many trials: in parallel processes, one JSON record per trial, resumable.

Each trial's record is written to ``<out_dir>/trials/<key>.json`` as soon as it ends
(atomically: a temporary file renamed into place). A later sweep over the same folder
skips every trial whose record exists and was made from the same spec, so an
interrupted sweep resumes where it stopped; a record whose spec differs (other
perturbation, other variant) is run again and overwritten. A trial that raises is
recorded with status "error" and its message (and is retried by the next sweep).

Workers are separate processes started with the ``spawn`` context, each with its own
pybullet client; a trial's primitive parameters are values passed to its rollout
(:meth:`.trial.Overrides.primitive_params`), so nothing is shared between trials.
With ``workers=1`` the trials run in this process. With ``ray_address`` the same trials
run as Ray tasks (one CPU each) on a Ray cluster (``"local"`` starts one on this machine
with ``workers`` CPUs), and come back as the same records, written here as they end.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
import tempfile
import time
import traceback
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

from desk_tamp.errors import InputError
from desk_tamp.quiet_stdout import QuietStdout
from desk_tamp.sim.experiments.trial import TrialSpec, run_trial

TRIALS_DIR = "trials"
"""Sub-folder of the output folder holding one JSON record per trial."""
ERROR = "error"
"""Status of a record whose trial raised."""


def record_path(out_dir: Path, key: str) -> Path:
    """Where the record of trial ``key`` is stored."""
    return Path(out_dir) / TRIALS_DIR / f"{key}.json"


def load_record(path: Path) -> dict[str, Any] | None:
    """A stored record, or None when it is missing or unreadable (a torn write)."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def is_done(out_dir: Path, spec: TrialSpec) -> bool:
    """True when a record of ``spec`` (same spec, not an error) is stored."""
    record = load_record(record_path(out_dir, spec.key))
    return (record is not None and record.get("status") != ERROR
            and record.get("spec") == spec.record())


def _write(out_dir: Path, record: dict[str, Any]) -> None:
    path = record_path(out_dir, record["key"])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    tmp.replace(path)


@contextmanager
def quiet_stdout_fd() -> Iterator[None]:
    """Send file descriptor 1 to /dev/null for the block (pybullet's C code prints there);
    C stdio's buffer is flushed while it is muted (:class:`~desk_tamp.quiet_stdout.QuietStdout`)."""
    with QuietStdout():
        yield


def _quiet_worker() -> None:
    """Worker initializer: a worker never writes to stdout (records come back as data)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)


def run_trial_safely(spec: TrialSpec, reports_dir: Path | None = None) -> dict[str, Any]:
    """:func:`run_trial`, with any exception turned into an "error" record; with
    ``reports_dir`` the trial's rollout report goes to ``reports_dir / spec.key``."""
    start = time.perf_counter()
    try:
        return run_trial(spec, report_dir=None if reports_dir is None
                         else reports_dir / spec.key)
    except Exception as err:  # one broken trial must not end a sweep
        return {"key": spec.key, "study": spec.study, "labels": dict(spec.labels),
                "spec": spec.record(), "status": ERROR, "tidy": False,
                "reason": f"{type(err).__name__}: {err}", "traceback": traceback.format_exc(),
                "trial_wall_s": time.perf_counter() - start}


class Progress:
    """A progress bar on a stream (stderr): a live line on a terminal, else a line per trial."""

    def __init__(self, total: int, *, skipped: int, stream: TextIO | None) -> None:
        self.total, self.done, self.stream = total, skipped, stream
        self.start = time.monotonic()
        self.ran = 0
        self.live = bool(stream is not None and stream.isatty())
        if stream is not None and skipped:
            stream.write(f"resuming: {skipped}/{total} trials already recorded\n")

    def update(self, record: dict[str, Any]) -> None:
        """Count one finished trial and redraw."""
        self.done += 1
        self.ran += 1
        if self.stream is None:
            return
        elapsed = time.monotonic() - self.start
        left = self.total - self.done
        eta = elapsed / self.ran * left
        bar = "#" * round(24 * self.done / max(self.total, 1))
        what = record.get("status", "")
        if record.get("spec", {}).get("target") and "outcome" in record:
            what += f", {record['spec']['target']}: {record['outcome']}"
        text = (f"[{bar:<24}] {self.done}/{self.total} {record['key']}: {what} "
                f"({record.get('trial_wall_s', 0.0):.1f} s); eta {eta / 60:.1f} min")
        if self.live:
            self.stream.write("\r\x1b[2K" + text + ("\n" if left == 0 else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def run_sweep(
    specs: Sequence[TrialSpec], *, out_dir: str | Path, workers: int = 1,
    progress: TextIO | None = sys.stderr, ray_address: str | None = None,
    reports_dir: str | Path | None = None,
) -> list[dict[str, Any]]:
    """Run every trial of ``specs`` not already recorded in ``out_dir``; return all records.

    Records come back in ``specs`` order (those found on disk included). ``workers``
    processes run trials side by side (``spawn`` context); ``progress`` gets the bar
    (None for silence). ``ray_address`` ("local", or a cluster's ``host:port``) runs the
    trials on Ray instead (:func:`run_on_ray`). With ``reports_dir`` every trial run now
    (not those found on disk) also writes its rollout report to
    ``reports_dir/<key>/report.md`` (not on Ray: its workers' files stay on their machines).
    """
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise InputError("specs", f"trial key {dup!r} is used twice; keys must be unique")
    if workers < 1:
        raise InputError("workers", f"{workers}; valid: an integer >= 1")
    if ray_address is not None and reports_dir is not None:
        raise InputError("--reports", "not with --ray (a Ray worker's files stay on its "
                                      "machine); valid: the process pool (--workers)")
    out = Path(out_dir)
    reports = None if reports_dir is None else Path(reports_dir)
    if reports is not None:
        reports.mkdir(parents=True, exist_ok=True)
    todo = [s for s in specs if not is_done(out, s)]
    bar = Progress(len(specs), skipped=len(specs) - len(todo), stream=progress)
    if ray_address is not None:
        for record in run_on_ray(todo, address=ray_address, cpus=workers):
            _write(out, record)
            bar.update(record)
    elif workers == 1 or len(todo) <= 1:
        for spec in todo:
            with quiet_stdout_fd():
                record = run_trial_safely(spec, reports)
            _write(out, record)
            bar.update(record)
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(workers, len(todo)),
                                 mp_context=context, initializer=_quiet_worker) as pool:
            pending: set[Future[dict[str, Any]]] = {pool.submit(run_trial_safely, s, reports)
                                                    for s in todo}
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    record = future.result()
                    _write(out, record)
                    bar.update(record)
    return load_records(out, keys)


def _ray_trial(spec: TrialSpec) -> dict[str, Any]:
    """A Ray task: one trial, stdout muted (records come back as data)."""
    with QuietStdout():
        return run_trial_safely(spec)


def run_on_ray(specs: Sequence[TrialSpec], *, address: str, cpus: int) -> Iterator[dict[str, Any]]:
    """Run ``specs`` as Ray tasks, one CPU each; yield each record as it ends.

    ``address`` "local" starts a Ray instance on this machine with ``cpus`` CPUs (and
    stops it after); otherwise it is the address of a running cluster (``ray start
    --head`` prints it), whose nodes must have this version of desk-tamp installed.
    """
    try:
        import ray
    except ImportError:
        raise InputError("--ray", "needs Ray: pip install 'desk-tamp[ray]'") from None
    if not specs:
        return
    local = address == "local"
    started = not ray.is_initialized()
    # Ray puts the driver's working folder first on every worker's sys.path unless the job
    # has a working_dir; from a checkout, its desk_tamp/ (which lacks sim/, perception/,
    # hardware/: those are top-level folders installed into the package) would shadow the
    # installed package. An empty working_dir makes workers import desk-tamp as installed;
    # a trial needs no files (its spec carries the scene text).
    empty_dir = tempfile.TemporaryDirectory(prefix="desk-tamp-ray-")
    if started:
        runtime_env = {"working_dir": empty_dir.name}
        with QuietStdout():
            if local:
                ray.init(
                    num_cpus=cpus,
                    include_dashboard=False,
                    log_to_driver=False,
                    runtime_env=runtime_env,
                )
            else:
                ray.init(address=address, log_to_driver=False, runtime_env=runtime_env)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_ray_trial)
        pending = [task.remote(spec) for spec in specs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        if started:
            ray.shutdown()
        empty_dir.cleanup()


def load_records(out_dir: str | Path, keys: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """The stored records of ``keys`` (all records in the folder when None), skipping missing."""
    folder = Path(out_dir) / TRIALS_DIR
    if keys is None:
        paths = sorted(folder.glob("*.json"))
    else:
        paths = [record_path(Path(out_dir), k) for k in keys]
    records = [load_record(p) for p in paths]
    return [r for r in records if r is not None]
