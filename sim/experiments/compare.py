"""Comparing two sweeps' trial records: which trials ended differently, and on what platforms.

A record's *outcome* is the record without what measures the machine rather than the
trial (:data:`MACHINE_KEYS`: wall times, real-time factors, the platform and code
fingerprints). Two runs of one trial on one machine give equal outcomes (the planners'
budgets count work); :func:`compare_records` counts the trials whose outcomes differ and
says whether the platforms (:mod:`.fingerprint`) and the code versions match, so a
difference can be told from a platform change.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from desk_tamp.errors import InputError
from desk_tamp.sim.experiments.fingerprint import platform_differences
from desk_tamp.sim.experiments.report import Table
from desk_tamp.sim.experiments.sweep import TRIALS_DIR, load_records

MACHINE_KEYS = frozenset({"wall_s", "execution_wall_s", "real_time_factor", "trial_wall_s",
                          "time_s", "platform", "code", "traceback"})
"""Record keys (at any depth) that measure the machine or the run, not the trial."""

Record = dict[str, Any]


def outcome(value: Any) -> Any:
    """``value`` (a record, or any JSON data) without the :data:`MACHINE_KEYS`, at any depth."""
    if isinstance(value, dict):
        return {k: outcome(v) for k, v in value.items() if k not in MACHINE_KEYS}
    if isinstance(value, list):
        return [outcome(v) for v in value]
    return value


def first_difference(a: Any, b: Any, path: str = "") -> str | None:
    """The first path (``actions[2].status``) at which two outcomes differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            where = f"{path}.{key}" if path else key
            if key not in a or key not in b:
                return where
            found = first_difference(a[key], b[key], where)
            if found is not None:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list):
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            found = first_difference(x, y, f"{path}[{i}]")
            if found is not None:
                return found
        return f"{path} (length {len(a)} vs {len(b)})" if len(a) != len(b) else None
    return None if a == b else (path or "(record)")


@dataclass(frozen=True)
class Comparison:
    """How the records of a run compare with an earlier run's, trial by trial.

    ``differing`` holds (key, first differing field) per trial whose outcome differs;
    ``platforms`` and ``earlier_platforms`` the platform ids seen on each side;
    ``platform_changes`` the fingerprint fields that differ (first records of each side);
    ``codes`` and ``earlier_codes`` the code fingerprints on each side.
    """

    compared: int
    differing: tuple[tuple[str, str], ...]
    only_here: tuple[str, ...]
    only_earlier: tuple[str, ...]
    platforms: tuple[str, ...]
    earlier_platforms: tuple[str, ...]
    platform_changes: tuple[str, ...]
    codes: tuple[str, ...]
    earlier_codes: tuple[str, ...]

    @property
    def platforms_match(self) -> bool:
        """True when both runs ran on one platform, the same (by platform id)."""
        return len(set(self.platforms) | set(self.earlier_platforms)) == 1

    @property
    def codes_match(self) -> bool:
        """True when both runs ran one version of the code, the same."""
        return len(set(self.codes) | set(self.earlier_codes)) == 1

    def summary(self) -> str:
        """One line: how many trials differ, and whether platforms and code match."""
        same = "the same platform" if self.platforms_match else (
            f"different platforms ({', '.join(self.earlier_platforms) or '?'} earlier, "
            f"{', '.join(self.platforms) or '?'} now)")
        code = "the same code" if self.codes_match else "different code versions"
        return (f"{len(self.differing)} of {self.compared} trials differ from the earlier "
                f"run; {same}; {code}")

    def table(self) -> Table:
        """The comparison as a report table."""
        rows: list[tuple[str, str]] = [("summary", self.summary())]
        rows += [("platform change", c) for c in self.platform_changes]
        rows += [(key, f"differs first at {where}") for key, where in self.differing]
        if self.only_here or self.only_earlier:
            rows.append(("unmatched", f"{len(self.only_here)} trials only in this run, "
                                      f"{len(self.only_earlier)} only in the earlier one"))
        return Table("Comparison with an earlier run", ("trial", "result"), tuple(rows))


def _ids(records: Sequence[Record], field: str) -> tuple[str, ...]:
    values = []
    for r in records:
        value = r.get(field)
        if isinstance(value, dict):
            value = value.get("id")
        values.append(str(value) if value is not None else "unrecorded")
    return tuple(sorted(set(values)))


def compare_records(records: Sequence[Record], earlier: Sequence[Record]) -> Comparison:
    """Compare ``records`` with ``earlier`` ones trial by trial (matched by ``key``)."""
    here = {r["key"]: r for r in records}
    before = {r["key"]: r for r in earlier}
    common = [k for k in here if k in before]
    differing = []
    for key in common:
        where = first_difference(outcome(before[key]), outcome(here[key]))
        if where is not None:
            differing.append((key, where))
    first_here = next((r.get("platform") for r in records if r.get("platform")), None)
    first_before = next((r.get("platform") for r in earlier if r.get("platform")), None)
    changes = (platform_differences(first_before, first_here)
               if first_here and first_before else [])
    return Comparison(
        compared=len(common), differing=tuple(differing),
        only_here=tuple(k for k in here if k not in before),
        only_earlier=tuple(k for k in before if k not in here),
        platforms=_ids(records, "platform"), earlier_platforms=_ids(earlier, "platform"),
        platform_changes=tuple(changes), codes=_ids(records, "code"),
        earlier_codes=_ids(earlier, "code"))


def load_earlier(folder: str | Path, *, field: str = "--compare") -> list[Record]:
    """The trial records of an earlier sweep's output folder (InputError when none)."""
    path = Path(folder)
    if not (path / TRIALS_DIR).is_dir():
        raise InputError(field, f"{str(path)!r} holds no {TRIALS_DIR}/ folder; valid: the "
                                "--out folder of an earlier sweep")
    records = load_records(path)
    if not records:
        raise InputError(field, f"{str(path / TRIALS_DIR)!r} holds no readable trial records")
    return records
