"""The whole-task benchmark: the 36 paper scenes x seeds, side by side with the paper's table.

Each trial is one rollout (:func:`desk_tamp.sim.rollout.rollout`, pybullet DIRECT, state
feedback, ground-truth observation) of a built-in scene whose stacks were shifted by
seeded noise (:mod:`.perturb`); trial seed ``base_seed + k`` (k = 0 … seeds-1) seeds
both the perturbation and the rollout, so every trial repeats exactly.

Figures, all from the per-trial records:

- success (the verdict is tidy) per combination, overall, with and without a ruler,
  straight against triangle rulers (C311/C411 excluded, as in the paper), and the two
  ruler-on-paper scenes;
- the OCRTOC-style scene score: per trial, the fraction of objects whose goal atoms
  hold at the end (``verdict.objects[i].goal_met``), averaged;
- rearrangements per hour: objects whose goal atoms hold at the end, summed over
  trials, per hour of *simulated* time (execution only; planning is not robot time);
- rollout wall time per scene (planning, building and executing) and the real-time
  factor (simulated seconds per wall second while executing).
"""

from __future__ import annotations

import json
import statistics
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from desk_tamp.scene.builtin import BUILTIN_NAMES, builtin_scene
from desk_tamp.scene.io import scene_to_dict
from desk_tamp.scene.model import Kind, Scene
from desk_tamp.sim.experiments import reference as ref
from desk_tamp.sim.experiments.perturb import DEFAULT_XY_M, DEFAULT_YAW_RAD, perturb_scene
from desk_tamp.sim.experiments.report import (
    Table,
    bar_chart,
    pct,
    report_preface,
    write_markdown,
)
from desk_tamp.sim.experiments.trial import TrialSpec

STUDY = "scenes"
"""The study name of whole-task trials."""
PAPER_SCENES: tuple[str, ...] = tuple(n for n in BUILTIN_NAMES if n.startswith("C"))
"""The 36 evaluation scenes C211 … C513."""
RTF_TARGET = 10.0
"""The issue's real-time factor target in DIRECT mode."""

Record = dict[str, Any]


def combination_of(scene_name: str) -> str:
    """The paper's combination of scene ``Cxyz``: ``Cxy``."""
    return scene_name[:3]


def ruler_kind(scene: Scene) -> str | None:
    """"straight", "triangle" or None: the kind of ruler in ``scene`` (straight wins)."""
    kinds = {o.kind for o in scene.objects}
    if Kind.RULER in kinds:
        return "straight"
    return "triangle" if Kind.TRIANGLE_RULER in kinds else None


def scene_trials(*, names: Sequence[str] = PAPER_SCENES, seeds: int = 5, base_seed: int = 0,
                 xy_m: float = DEFAULT_XY_M, yaw_rad: float = DEFAULT_YAW_RAD,
                 max_attempts: int = 1) -> list[TrialSpec]:
    """The trial specs: each scene in ``names`` x ``seeds`` perturbed copies (m, rad noise),
    rolled out with ``max_attempts`` tries per ground action (1: the paper's counting)."""
    specs = []
    for name in names:
        base = builtin_scene(name)
        for k in range(seeds):
            seed = base_seed + k
            p = perturb_scene(base, seed=seed, xy_m=xy_m, yaw_rad=yaw_rad)
            specs.append(TrialSpec(
                study=STUDY, key=f"{STUDY}-{name}-s{seed}",
                scene_json=json.dumps(scene_to_dict(p.scene), sort_keys=True), seed=seed,
                labels=(("scene", name), ("combination", combination_of(name)),
                        ("ruler", ruler_kind(base))),
                perturbation=json.dumps(p.record(), sort_keys=True), max_attempts=max_attempts))
    return specs


def _tidy(records: Iterable[Record]) -> tuple[int, int]:
    rs = list(records)
    return sum(bool(r.get("tidy")) for r in rs), len(rs)


def _group(records: Sequence[Record], keep: Callable[[Record], bool]) -> tuple[int, int]:
    return _tidy(r for r in records if keep(r))


def _median(values: Iterable[float]) -> float | None:
    vs = list(values)
    return statistics.median(vs) if vs else None


def _mean(values: Iterable[float]) -> float | None:
    vs = list(values)
    return statistics.fmean(vs) if vs else None


def _ok(r: Record) -> bool:
    return r.get("status") != "error"


def _kinds(record: Record) -> dict[str, str]:
    scene = json.loads(record["spec"]["scene_json"])
    return {o["id"].lower(): o["kind"] for o in scene["objects"]}


def _action_name(record: Record, action: Record) -> str:
    kind = _kinds(record).get(action["objects"][0]) if action["objects"] else None
    return f"{action['action']} ({kind})" if kind else action["action"]


def first_failure(record: Record) -> str:
    """The action (and its object's kind) that stopped a failed trial, or its status.

    "-" for a tidy trial.
    """
    if record.get("tidy"):
        return "-"
    failed = [a for a in record.get("actions", []) if a["status"] == "failed"]
    if failed:
        return _action_name(record, failed[0])
    return str(record.get("status"))


def action_table(records: Sequence[Record]) -> Table:
    """Every executed action by primitive and object kind: executed, succeeded."""
    done: Counter[str] = Counter()
    ok: Counter[str] = Counter()
    for r in records:
        if not _ok(r):
            continue
        for a in r["actions"]:
            name = _action_name(r, a)
            done[name] += 1
            ok[name] += a["status"] == "succeeded"
    rows = tuple((name, n, pct(ok[name], n)) for name, n in sorted(done.items()))
    attempts = sorted({r.get("spec", {}).get("max_attempts", 1) for r in records})
    note = ("Trials run one attempt per action, as the paper counts (`--attempts 1`; "
            "`desk-tamp run` recovers by default), so each failure ends a trial."
            if attempts == [1] else
            f"Trials run up to {'/'.join(map(str, attempts))} attempts per action "
            "(`--attempts`): a failed action is recovered from by observing again and "
            "replanning, and every failed attempt is counted here.")
    return Table("Executed actions by primitive and object kind",
                 ("action (object kind)", "executed", "succeeded"), rows, note)


PLACE_TOL_M = 0.005
"""A paper placement is exact within this of the planned centre (m; the issue's 5 mm)."""
PLACE_TOL_DEG = 3.0
"""... and this of the planned yaw (deg)."""


def paper_place_table(records: Sequence[Record]) -> Table:
    """place-paper executions: succeeded (the judge), and exact (the read-back sheet within
    PLACE_TOL_M and PLACE_TOL_DEG of the planned pose, whatever the judge said)."""
    acts = [a for r in records if _ok(r) for a in r["actions"] if a["action"] == "place-paper"]
    measured = [a for a in acts if "placement_error_m" in a]
    exact = [a for a in measured if a["placement_error_m"] <= PLACE_TOL_M
             and a["placement_error_deg"] <= PLACE_TOL_DEG]
    judged = [a for a in acts if a["status"] == "succeeded"]
    both = [a for a in exact if a["status"] == "succeeded"]
    errors = sorted(a["placement_error_m"] * 1000 for a in measured)
    rows = (("executions", len(acts)), ("succeeded (judge)", pct(len(judged), len(acts))),
            (f"within {PLACE_TOL_M * 1000:g} mm and {PLACE_TOL_DEG:g}° of the planned pose",
             pct(len(exact), len(measured))),
            ("both", pct(len(both), len(acts))),
            ("centre error median / p90 (mm)",
             f"{errors[len(errors) // 2]:.1f} / {errors[int(0.9 * (len(errors) - 1))]:.1f}"
             if errors else "-"))
    return Table("Paper placements (place-paper)", ("figure", "simulation"), rows,
                 "Planned pose: centred on the target sheet or book, square with it; "
                 "measured from the simulator right after each place-paper.")


def combination_table(records: Sequence[Record]) -> Table:
    """Success per combination: the paper's /15 against ours."""
    rows = []
    for combo, paper in ref.COMBINATION_SUCCESSES.items():
        ours = [r for r in records if r["labels"]["combination"] == combo]
        tidy, n = _tidy(ours)
        score = _mean(r["scene_score"] for r in ours if _ok(r))
        rows.append((combo, ref.COMBINATION_OBJECTS[combo],
                     pct(paper, ref.PAPER_TRIALS_PER_COMBINATION), pct(tidy, n), score))
    return Table("Success per combination", ("combination", "objects", "paper", "simulation",
                                             "sim scene score"), tuple(rows),
                 "paper: real robot, 3 layouts x 5 trials; simulation: our reconstructed "
                 "layouts x seeds, perturbed.")


def summary_table(records: Sequence[Record]) -> Table:
    """Overall, with/without ruler, straight/triangle, ruler on paper: paper against ours."""
    on_paper = set(ref.RULER_ON_PAPER_SCENES)

    def scene(r: Record) -> str:
        return r["labels"]["scene"]

    groups = [
        ("overall", ref.OVERALL_SUCCESS, lambda r: True),
        ("with a ruler or triangle", ref.WITH_RULER_SUCCESS,
         lambda r: r["labels"]["ruler"] is not None),
        ("without a ruler", ref.WITHOUT_RULER_SUCCESS, lambda r: r["labels"]["ruler"] is None),
        ("straight ruler (excl. C311/C411)", ref.STRAIGHT_RULER_SUCCESS,
         lambda r: r["labels"]["ruler"] == "straight" and scene(r) not in on_paper),
        ("triangle ruler (excl. C311/C411)", ref.TRIANGLE_RULER_SUCCESS,
         lambda r: r["labels"]["ruler"] == "triangle" and scene(r) not in on_paper),
        ("C311 (ruler on paper)", None, lambda r: scene(r) == "C311"),
        ("C411 (ruler on paper)", None, lambda r: scene(r) == "C411"),
    ]
    rows = []
    for name, paper, keep in groups:
        tidy, n = _group(records, keep)
        rows.append((name, f"{100 * paper:.1f} %" if paper is not None else "—", pct(tidy, n)))
    return Table("Success by group", ("group", "paper", "simulation"), tuple(rows),
                 "The paper gives no separate rate for C311/C411 (they count in C31 = 9/15 and "
                 "C41 = 7/15).")


def metrics_table(records: Sequence[Record]) -> Table:
    """OCRTOC score, rearrangements per hour, wall time, real-time factor, targets."""
    ok = [r for r in records if _ok(r)]
    tidy, n = _tidy(records)
    sim_h = sum(r["sim_time_s"] for r in ok) / 3600.0
    placements = sum(r["placements"] for r in ok)
    rtf = [r["real_time_factor"] for r in ok if r["execution_wall_s"] > 0]
    rate = tidy / n if n else 0.0
    rows = (
        ("trials (errors)", f"{n} ({n - len(ok)})"),
        ("success", pct(tidy, n)),
        ("OCRTOC-style scene score (mean fraction of objects at goal)",
         _mean(r["scene_score"] for r in ok)),
        ("rearrangements per hour of simulated time", placements / sim_h if sim_h else None),
        ("simulated time per trial, mean (s)", _mean(r["sim_time_s"] for r in ok)),
        ("rollout wall time per trial, median (s)", _median(r["wall_s"] for r in ok)),
        ("real-time factor while executing, median (min)",
         f"{_median(rtf) or 0:.1f}x ({min(rtf, default=0.0):.1f}x)"),
        (f"target: real-time factor >= {RTF_TARGET:g}x (median)",
         "met" if rtf and _median(rtf) >= RTF_TARGET else "not met"),
        (f"target: success >= paper's {100 * ref.OVERALL_SUCCESS:.1f} %",
         "met" if rate >= ref.OVERALL_SUCCESS else "not met"),
    )
    return Table("Whole-task metrics", ("metric", "simulation"), rows)


def scene_table(records: Sequence[Record]) -> Table:
    """Per scene: successes, score, wall and simulated time, real-time factor, failures."""
    rows = []
    names = list(dict.fromkeys(r["labels"]["scene"] for r in records))
    for name in names:
        rs = [r for r in records if r["labels"]["scene"] == name]
        ok = [r for r in rs if _ok(r)]
        tidy, n = _tidy(rs)
        failures = Counter(first_failure(r) for r in rs if not r.get("tidy"))
        rows.append((name, f"{tidy}/{n}", _mean(r["scene_score"] for r in ok),
                     _mean(r["wall_s"] for r in ok), _mean(r["sim_time_s"] for r in ok),
                     _mean(r["real_time_factor"] for r in ok),
                     ", ".join(f"{k} x{v}" for k, v in failures.most_common()) or "-"))
    return Table("Per scene", ("scene", "tidy", "score", "wall s", "sim s", "RTF",
                               "failed at"), tuple(rows))


def failure_table(records: Sequence[Record]) -> Table:
    """How failed trials stopped: the first failed action (or status), counted."""
    counts = Counter(first_failure(r) for r in records if not r.get("tidy"))
    return Table("Where failed trials stopped", ("first failed action / status", "trials"),
                 tuple(counts.most_common()))


def scene_tables(records: Sequence[Record]) -> list[Table]:
    """Every table of the whole-task benchmark, from its records."""
    return [combination_table(records), summary_table(records), metrics_table(records),
            failure_table(records), action_table(records), paper_place_table(records),
            scene_table(records)]


def write_scene_report(records: Sequence[Record], out_dir: str | Path, *,
                       command: str = "") -> Path:
    """Write ``scenes.md`` and ``scenes_combinations.png`` into ``out_dir``; return the .md."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    combos = list(ref.COMBINATION_SUCCESSES)
    ours, scores = [], []
    for combo in combos:
        rs = [r for r in records if r["labels"]["combination"] == combo]
        tidy, n = _tidy(rs)
        ours.append(tidy / n if n else None)
        scores.append(_mean(r["scene_score"] for r in rs if _ok(r)))
    paper = [ref.COMBINATION_SUCCESSES[c] / ref.PAPER_TRIALS_PER_COMBINATION for c in combos]
    chart = bar_chart(out / "scenes_combinations.png", categories=combos,
                      series=[("paper (real robot)", paper), ("simulation", ours),
                              ("simulation: scene score", scores)],
                      ylabel="success rate", title="Whole-task success per combination")
    preface = report_preface(
        "Whole-task benchmark in pybullet (DIRECT, state feedback, ground-truth observation), "
        "side by side with the paper's real-robot table.", command=command, records=records)
    return write_markdown(out / "scenes.md", title="Whole-task benchmark", preface=preface,
                          tables=scene_tables(records), figures=[str(chart)])
