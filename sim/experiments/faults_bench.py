"""The fault-injection benchmark: scenes under each fault alone and all together, with and
without recovery, every verdict cross-checked by an independent read of the simulator.

Trials are the whole-task trials of :mod:`.scenes_bench` (the same stack-preserving
perturbation, seed ``base_seed + k`` for both the perturbation and the rollout) with
:class:`~.faults.Faults` injected (:mod:`.faults`) and ``max_attempts`` 1 (no
recovery: the paper's counting) or 3 (``desk-tamp run``'s recovery). Figures per
condition, from the per-trial records:

- success (tidy) without and with recovery;
- recoveries used: failed actions in the trials that ended tidy with recovery;
- false "tidy" verdicts: trials the verdict calls tidy while the independent check
  (:mod:`.crosscheck`) finds a goal atom unmet (0 is the only acceptable number), and
  the disagreements the other way;
- how often the fault actually happened (a vent needs a carry, a nudge a second action).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from desk_tamp.sim.experiments.faults import CONDITIONS, Faults
from desk_tamp.sim.experiments.report import Table, bar_chart, pct, report_preface, write_markdown
from desk_tamp.sim.experiments.scenes_bench import PAPER_SCENES, scene_trials
from desk_tamp.sim.experiments.trial import TrialSpec

STUDY = "faults"
"""The study name of fault trials."""
ATTEMPTS = (1, 3)
"""Tries per ground action: without recovery, and with ``desk-tamp run``'s recovery."""

Record = dict[str, Any]


def fault_trials(*, names: Sequence[str] = PAPER_SCENES, seeds: int = 1, base_seed: int = 0,
                 conditions: Sequence[str] = CONDITIONS,
                 attempts: Sequence[int] = ATTEMPTS) -> list[TrialSpec]:
    """Specs: each scene x seed (perturbed as in the whole-task benchmark) x condition x
    attempts."""
    specs = []
    for base in scene_trials(names=names, seeds=seeds, base_seed=base_seed):
        scene = dict(base.labels)["scene"]
        for condition in conditions:
            for tries in attempts:
                specs.append(dataclasses.replace(
                    base, study=STUDY, key=f"{STUDY}-{scene}-s{base.seed}-{condition}-a{tries}",
                    labels=(*base.labels, ("condition", condition), ("attempts", tries)),
                    max_attempts=tries, faults=Faults.condition(condition)))
    return specs


def _crosscheck(record: Record) -> dict[str, Any] | None:
    return (record.get("injected") or {}).get("crosscheck")


def false_tidy(record: Record) -> bool:
    """The verdict says tidy, the independent check finds an unmet goal atom."""
    check = _crosscheck(record)
    return bool(record.get("tidy")) and check is not None and not check["tidy"]


def false_untidy(record: Record) -> bool:
    """The verdict says not tidy, the independent check finds every goal atom met."""
    check = _crosscheck(record)
    return (not record.get("tidy") and record.get("status") != "error" and check is not None
            and check["tidy"])


def happened(record: Record) -> bool | None:
    """Whether every injected fault actually happened (None for the baseline)."""
    injected = record.get("injected") or {}
    faults = injected.get("faults", [])
    if not faults:
        return None
    ok = True
    if "drop" in faults:
        ok &= bool(injected.get("vent_happened"))
    if "nudge" in faults:
        ok &= bool(injected.get("nudge_happened"))
    return ok


def _of(records: Sequence[Record], condition: str, tries: int | None = None) -> list[Record]:
    return [r for r in records if r["labels"]["condition"] == condition
            and (tries is None or r["labels"]["attempts"] == tries)]


def fault_table(records: Sequence[Record]) -> Table:
    """Per condition: success without and with recovery, recoveries, false verdicts."""
    rows = []
    for condition in [c for c in CONDITIONS if _of(records, c)]:
        once, recovering = _of(records, condition, 1), _of(records, condition, 3)
        tidy_once = sum(bool(r.get("tidy")) for r in once)
        tidy_rec = [r for r in recovering if r.get("tidy")]
        every = _of(records, condition)
        seen = [happened(r) for r in every]
        rows.append((condition, pct(tidy_once, len(once)), pct(len(tidy_rec), len(recovering)),
                     sum(r.get("failed_actions", 0) for r in tidy_rec),
                     sum(map(false_tidy, every)), sum(map(false_untidy, every)),
                     "—" if seen and seen[0] is None else f"{sum(map(bool, seen))}/{len(seen)}",
                     sum(r.get("status") == "error" for r in every)))
    return Table("Faults: success without and with recovery, and false verdicts",
                 ("condition", "tidy, --attempts 1", "tidy, --attempts 3",
                  "recoveries in tidy trials", "false tidy", "false not-tidy",
                  "fault happened", "errors"), tuple(rows),
                 "false tidy: the verdict says tidy while the independent read of the "
                 "simulator (sim/experiments/crosscheck.py) finds a goal atom unmet; 0 is the "
                 "only acceptable number. false not-tidy: the other way round.")


def scene_fault_table(records: Sequence[Record]) -> Table:
    """Per scene and condition: tidy without / with recovery, and what stopped them."""
    rows = []
    scenes = list(dict.fromkeys(r["labels"]["scene"] for r in records))
    for scene in scenes:
        mine = [r for r in records if r["labels"]["scene"] == scene]
        for condition in [c for c in CONDITIONS if _of(mine, c)]:
            cells = []
            for tries in ATTEMPTS:
                rs = _of(mine, condition, tries)
                cells.append(pct(sum(bool(r.get("tidy")) for r in rs), len(rs)) if rs else "—")
            reasons = sorted({r.get("reason", "")[:70] for r in _of(mine, condition)
                              if not r.get("tidy")})
            rows.append((scene, condition, *cells, "; ".join(reasons) or "-"))
    return Table("Per scene", ("scene", "condition", "attempts 1", "attempts 3", "why not tidy"),
                 tuple(rows))


def fault_tables(records: Sequence[Record]) -> list[Table]:
    """Every table of the fault benchmark."""
    return [fault_table(records), scene_fault_table(records)]


def write_fault_report(records: Sequence[Record], out_dir: str | Path, *,
                       command: str = "") -> Path:
    """Write ``faults.md`` and ``faults.png`` into ``out_dir``; return the .md."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    conditions = [c for c in CONDITIONS if _of(records, c)]

    def rate(condition: str, tries: int) -> float | None:
        rs = _of(records, condition, tries)
        return sum(bool(r.get("tidy")) for r in rs) / len(rs) if rs else None

    chart = bar_chart(out / "faults.png", categories=conditions,
                      series=[(f"--attempts {t}", [rate(c, t) for c in conditions])
                              for t in ATTEMPTS],
                      ylabel="tidy rate", title="Success under injected faults")
    preface = report_preface(
        "Scenes in pybullet under injected faults (each alone and all together), without "
        "recovery (--attempts 1) and with it (--attempts 3); every verdict cross-checked "
        "by an independent read of the simulator.", command=command, records=records)
    return write_markdown(out / "faults.md", title="Fault-injection benchmark",
                          preface=preface, tables=fault_tables(records),
                          figures=[str(chart)])
