"""The paper's primitive studies, on small purpose-built scenes through the real rollout.

Every trial is a full rollout (:func:`.trial.run_trial`: plan, refine, execute in
pybullet, judge) of a one- or two-object desk, perturbed by the trial seed
(:mod:`.perturb`). The primitive's parameter under study is set for the trial only
(:class:`.trial.Overrides`).

Studies (names as used by ``--studies``):

- ``contact``: a small block (50 x 20 mm) of each height in :data:`BLOCK_HEIGHTS_M`,
  grasped with the contact grasp (depth 1.5 x height) and the non-contact grasp
  (0.5 x height), centred, and the contact grasp with lateral (across its width) and
  longitudinal (along its length) offsets of +-1/3 of that size. *Grasped* = the block
  rose :data:`.trial.LIFT_DETECT_M` during the action; *success* = it ended in the holder.
- ``paper``: an A4 sheet of each GSM in :data:`PAPER_GSMS` placed on a book, grasped at
  each position in :data:`PAPER_POSITIONS_M` from the long edge; the critical GSM of a
  position is the largest GSM with every trial successful.
- ``pry``: two books of the same thickness (:data:`.reference.PRY_THICKNESSES_M`), one
  pried and pulled onto the other at each angle in :data:`.reference.PRY_ANGLES_DEG`;
  success = the pried book ends on the target book (physics; squareness reported apart).
- ``rulers``: a straight ruler (200 x 30 mm), a 30° and a 45° triangle, on the table and
  on a book; failures split into grasp (never lifted), placement (lifted, not in the
  holder) and planning (no refinement found).
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Sequence
from typing import Any

from desk_tamp.errors import InputError
from desk_tamp.scene.builtin import PEN_HOLDER, TABLE_OUTLINE_M
from desk_tamp.scene.io import FORMAT, VERSION, scene_from_dict, scene_to_dict
from desk_tamp.sim.experiments import reference as ref
from desk_tamp.sim.experiments.perturb import perturb_scene
from desk_tamp.sim.experiments.report import Table, pct
from desk_tamp.sim.experiments.trial import LIFT_DETECT_M, Overrides, TrialSpec, classify

STUDIES = ("contact", "paper", "pry", "rulers")
"""The primitive studies, in report order."""
BLOCK_HEIGHTS_M = (0.005, 0.007, 0.009, 0.012, 0.016, 0.020)
"""Heights of the small blocks of the contact-grasp study (m)."""
BLOCK_LENGTH_M, BLOCK_WIDTH_M = 0.050, 0.020
"""Footprint of the small blocks (m): eraser-sized."""
CONTACT_DEPTH, NON_CONTACT_DEPTH = 1.5, 0.5
"""Grasp depths below the object's top, in object heights (the paper's two grasps)."""
OFFSET_FRACTION = 1.0 / 3.0
"""Grasp offsets as a fraction of the object's size along that axis (the paper's 1/3)."""
OFFSETS = (("centre", 0.0, 0.0), ("lat+", 0.0, 1.0), ("lat-", 0.0, -1.0),
           ("lon+", 1.0, 0.0), ("lon-", -1.0, 0.0))
"""(name, along-length sign, along-width sign) of the grasp offsets."""
PAPER_GSMS = (60.0, 80.0, 100.0, 120.0, 150.0)
"""Sheet grammages of the paper study (g/m²)."""
PAPER_POSITIONS_M = (0.030, 0.050, 0.070, 0.090)
"""Grasp positions of the paper study: from the long edge to where the inner open fingertip
touches down (m; :class:`desk_tamp.primitives.paper_grasp.PaperGraspParams`)."""
RULERS = (("straight", {"kind": "ruler", "size": {"length_m": 0.20, "width_m": 0.030,
                                                  "height_m": 0.002}}),
          ("triangle 30°", {"kind": "triangle_ruler", "angle_deg": 30,
                            "size": {"length_m": 0.18, "height_m": 0.002}}),
          ("triangle 45°", {"kind": "triangle_ruler", "angle_deg": 45,
                            "size": {"length_m": 0.15, "height_m": 0.002}}))
"""The rulers of the ruler study: name and scene-file fields."""
SURFACES = ("table", "book")
"""Where the ruler lies in the ruler study."""

Record = dict[str, Any]


def _scene(name: str, objects: list[dict[str, Any]]) -> dict[str, Any]:
    """A scene-file dict on the built-in desk (same table and holder as C211 … C513)."""
    return {"format": FORMAT, "version": VERSION, "name": name,
            "table": {"top_z_m": 0.0, "outline_m": [list(p) for p in TABLE_OUTLINE_M]},
            "pen_holder": dict(PEN_HOLDER), "objects": objects}


def _obj(oid: str, x: float, y: float, yaw: float, on: str = "table",
         **fields: Any) -> dict[str, Any]:
    return {"id": oid, "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw}, "on": on, **fields}


def block_scene(height_m: float) -> dict[str, Any]:
    """One small block of ``height_m`` (m) alone on the desk."""
    return _scene(f"block-{height_m * 1000:.0f}mm", [_obj(
        "eraser1", 0.50, -0.10, 0.30, kind="eraser",
        size={"length_m": BLOCK_LENGTH_M, "width_m": BLOCK_WIDTH_M, "height_m": height_m})])


def paper_scene(gsm: float) -> dict[str, Any]:
    """An A4 sheet of ``gsm`` g/m² on the table next to a squared B5 book."""
    return _scene(f"paper-{gsm:.0f}gsm", [
        _obj("book1", 0.45, 0.20, 0.0, kind="book",
             size={"length_m": 0.24, "width_m": 0.17, "height_m": 0.009}),
        _obj("paper1", 0.55, -0.20, 0.25, kind="paper", gsm=gsm,
             size={"length_m": 0.297, "width_m": 0.210})])


def pry_scene(thickness_m: float) -> dict[str, Any]:
    """Two books ``thickness_m`` (m) thick, apart, the target squared with the desk."""
    return _scene(f"pry-{thickness_m * 1000:.1f}mm", [
        _obj("book1", 0.45, -0.22, 0.20, kind="book",
             size={"length_m": 0.21, "width_m": 0.148, "height_m": thickness_m}),
        _obj("book2", 0.52, 0.15, 0.0, kind="book",
             size={"length_m": 0.24, "width_m": 0.17, "height_m": thickness_m})])


def ruler_scene(ruler: dict[str, Any], surface: str) -> dict[str, Any]:
    """A ruler alone on the table, or on a squared book (``surface`` "table" or "book")."""
    if surface == "table":
        return _scene("ruler-table", [_obj("ruler1", 0.55, 0.10, 0.30, **ruler)])
    return _scene("ruler-book", [
        _obj("book1", 0.52, 0.0, 0.0, kind="book",
             size={"length_m": 0.26, "width_m": 0.185, "height_m": 0.012}),
        _obj("ruler1", 0.52, 0.0, 0.15, on="book1", **ruler)])


def _spec(study: str, config: str, scene_dict: dict[str, Any], seed: int, *,
          labels: tuple[tuple[str, Any], ...], overrides: Overrides | None = None,
          target: str | None = None, offset_m: tuple[float, float] = (0.0, 0.0)) -> TrialSpec:
    p = perturb_scene(scene_from_dict(scene_dict), seed=seed)
    return TrialSpec(study=study, key=f"{study}-{config}-s{seed}",
                     scene_json=json.dumps(scene_to_dict(p.scene), sort_keys=True), seed=seed,
                     labels=labels, overrides=overrides or Overrides(), target=target,
                     grasp_offset_m=offset_m, perturbation=json.dumps(p.record(), sort_keys=True))


def _tag(value: str) -> str:
    return value.replace("+", "p").replace("-", "m").replace("°", "").replace(" ", "")


def primitive_trials(*, studies: Sequence[str] = STUDIES, trials: int = 10, base_seed: int = 0,
                     heights_m: Sequence[float] = BLOCK_HEIGHTS_M,
                     gsms: Sequence[float] = PAPER_GSMS,
                     positions_m: Sequence[float] = PAPER_POSITIONS_M,
                     thicknesses_m: Sequence[float] = ref.PRY_THICKNESSES_M,
                     angles_deg: Sequence[float] = ref.PRY_ANGLES_DEG,
                     rulers: Sequence[str] = tuple(name for name, _ in RULERS),
                     surfaces: Sequence[str] = SURFACES) -> list[TrialSpec]:
    """The trial specs of ``studies``, ``trials`` seeds (``base_seed`` + k) per condition.

    The other arguments restrict each study's grid (m, g/m², deg; ruler names of
    :data:`RULERS`, surfaces of :data:`SURFACES`).
    """
    unknown = [s for s in studies if s not in STUDIES]
    if unknown:
        raise InputError("studies", f"{unknown[0]!r}; valid: {', '.join(STUDIES)}")
    seeds = [base_seed + k for k in range(trials)]
    specs: list[TrialSpec] = []
    if "contact" in studies:
        for h in heights_m:
            for depth_name, depth in (("contact", CONTACT_DEPTH), ("non-contact",
                                                                   NON_CONTACT_DEPTH)):
                for off_name, along, across in OFFSETS:
                    if depth_name == "non-contact" and off_name != "centre":
                        continue
                    offset = (along * OFFSET_FRACTION * BLOCK_LENGTH_M,
                              across * OFFSET_FRACTION * BLOCK_WIDTH_M)
                    for seed in seeds:
                        specs.append(_spec(
                            "contact", f"h{h * 1000:.0f}-{depth_name}-{_tag(off_name)}",
                            block_scene(h), seed, target="eraser1", offset_m=offset,
                            overrides=Overrides(grasp_depth_factor=depth),
                            labels=(("height_mm", round(h * 1000, 1)), ("grasp", depth_name),
                                    ("offset", off_name))))
    if "paper" in studies:
        for x in positions_m:
            for gsm in gsms:
                for seed in seeds:
                    specs.append(_spec("paper", f"x{x * 1000:.0f}-g{gsm:.0f}", paper_scene(gsm),
                                       seed, target="paper1",
                                       overrides=Overrides(paper_grasp_position_m=x),
                                       labels=(("position_mm", round(x * 1000)), ("gsm", gsm))))
    if "pry" in studies:
        for t in thicknesses_m:
            for a in angles_deg:
                for seed in seeds:
                    specs.append(_spec("pry", f"t{t * 10000:.0f}-a{a:.0f}", pry_scene(t), seed,
                                       overrides=Overrides(pry_angle_deg=a),
                                       labels=(("thickness_mm", round(t * 1000, 1)),
                                               ("angle_deg", a))))
    if "rulers" in studies:
        for name, ruler in RULERS:
            for surface in SURFACES:
                if name not in rulers or surface not in surfaces:
                    continue
                for seed in seeds:
                    specs.append(_spec("rulers", f"{_tag(name)}-{surface}",
                                       ruler_scene(ruler, surface), seed, target="ruler1",
                                       labels=(("ruler", name), ("surface", surface))))
    return specs


def of_study(records: Sequence[Record], study: str, **labels: Any) -> list[Record]:
    """The records of ``study`` whose labels have the given values."""
    return [r for r in records if r["study"] == study
            and all(r["labels"].get(k) == v for k, v in labels.items())]


def lifted(record: Record) -> bool:
    """True when the study's target rose LIFT_DETECT_M during some action."""
    return any((a.get("target_max_rise_m") or 0.0) >= LIFT_DETECT_M
               for a in record.get("actions", []))


def ended_on(record: Record, object_id: str, support: str) -> bool:
    """True when ``object_id`` ends the trial resting on ``support`` (ids ignoring case)."""
    for o in record.get("objects", []):
        if o["id"].lower() == object_id.lower():
            return (o.get("support") or "").lower() == support.lower()
    return False


def pry_succeeded(record: Record) -> bool:
    """True when the first pry-and-stack's book ends on its target book (physics)."""
    pries = [a for a in record.get("actions", []) if a["action"] == "pry-and-stack"]
    return bool(pries) and ended_on(record, pries[0]["objects"][0], pries[0]["objects"][2])


def pry_strict(record: Record) -> bool:
    """True when the first pry-and-stack action's every effect held (stacked *and* square)."""
    pries = [a for a in record.get("actions", []) if a["action"] == "pry-and-stack"]
    return bool(pries) and pries[0]["status"] == "succeeded"


def paper_succeeded(record: Record) -> bool:
    """True when the sheet ends on the book (the paper study's grasp-and-place worked)."""
    return ended_on(record, "paper1", "book1")


def outcome(record: Record) -> str:
    """The trial's outcome for its target (:func:`.trial.classify`, from the raw record)."""
    if record.get("status") == "error":
        return "error"
    return classify(record, target=record["spec"]["target"])


def rate(flags: Sequence[bool]) -> float | None:
    """The fraction of True in ``flags`` (None when empty)."""
    return sum(flags) / len(flags) if flags else None


def contact_table(records: Sequence[Record]) -> Table:
    """Contact against non-contact grasp by height, and contact grasp with offsets."""
    rows = []
    heights = sorted({r["labels"]["height_mm"] for r in of_study(records, "contact")})
    for h in heights:
        row: list[Any] = [h]
        for grasp, offset in (("contact", "centre"), ("non-contact", "centre")):
            rs = of_study(records, "contact", height_mm=h, grasp=grasp, offset=offset)
            row += [pct(sum(map(lifted, rs)), len(rs)),
                    pct(sum(outcome(r) == "success" for r in rs), len(rs))]
        off = [r for r in of_study(records, "contact", height_mm=h, grasp="contact")
               if r["labels"]["offset"] != "centre"]
        row += [pct(sum(map(lifted, off)), len(off)),
                pct(sum(outcome(r) == "success" for r in off), len(off))]
        row.append("~1.0 / <=0.6" if h <= ref.SMALL_THIN_HEIGHT_M * 1000 else "~1.0 / —")
        rows.append(tuple(row))
    return Table("Contact vs non-contact grasp of small blocks (by height)",
                 ("height mm", "contact: grasped", "contact: in holder", "non-contact: grasped",
                  "non-contact: in holder", "contact ±1/3 offsets: grasped",
                  "contact ±1/3 offsets: in holder", "paper contact / non-contact"),
                 tuple(rows),
                 f"grasped = the block rose {LIFT_DETECT_M * 100:.0f} cm during the action; "
                 "in holder = it ended in the pen holder. Paper: contact ~100 % for all sizes; "
                 "non-contact <= 6/10 at <= 9 mm; contact with 1/3 offsets >= 27/30.")


def critical_gsm(records: Sequence[Record], position_mm: float) -> float | None:
    """The largest GSM whose trials at ``position_mm`` all succeeded (None if none did)."""
    best = None
    for gsm in sorted({r["labels"]["gsm"] for r in of_study(records, "paper")}):
        rs = of_study(records, "paper", position_mm=position_mm, gsm=gsm)
        if rs and all(map(paper_succeeded, rs)):
            best = gsm
    return best


def paper_table(records: Sequence[Record]) -> Table:
    """Paper grasp success by position and GSM, with the critical GSM per position."""
    gsms = sorted({r["labels"]["gsm"] for r in of_study(records, "paper")})
    rows = []
    for x in sorted({r["labels"]["position_mm"] for r in of_study(records, "paper")}):
        cells = []
        for g in gsms:
            rs = of_study(records, "paper", position_mm=x, gsm=g)
            cells.append(pct(sum(map(paper_succeeded, rs)), len(rs)))
        paper = "peak 120 GSM" if x == 90 else ("chosen (60-80 GSM)" if x == 70 else "—")
        rows.append((x, *cells, critical_gsm(records, x), paper))
    return Table("Paper grasp: success by grasp position and GSM",
                 ("position mm", *(f"{g:g} GSM" for g in gsms), "critical GSM (sim)", "paper"),
                 tuple(rows), "Success = the sheet ends on the book. "
                              "Critical GSM = the largest GSM with every trial successful "
                              "(the paper: 10/10). Paper: grows with the position, peaks at "
                              "120 GSM at 90 mm.")


def pry_grid(records: Sequence[Record]) -> tuple[list[float], list[float],
                                                 list[list[float | None]]]:
    """(thicknesses mm, angles deg, success rate per thickness row and angle column)."""
    rs = of_study(records, "pry")
    ts = sorted({r["labels"]["thickness_mm"] for r in rs})
    angles = sorted({r["labels"]["angle_deg"] for r in rs})
    grid = [[rate([pry_succeeded(r) for r in of_study(records, "pry", thickness_mm=t,
                                                  angle_deg=a)]) for a in angles] for t in ts]
    return ts, angles, grid


def paper_pry(t_mm: float, a_deg: float) -> float | None:
    """The paper's pry success at thickness ``t_mm`` (mm) and angle ``a_deg`` (deg), if given."""
    for t_m, row in ref.PRY_SUCCESS.items():
        if abs(t_m * 1000 - t_mm) < 1e-6 and a_deg in ref.PRY_ANGLES_DEG:
            return row[ref.PRY_ANGLES_DEG.index(a_deg)]
    return None


def pry_table(records: Sequence[Record]) -> Table:
    """Pry success by thickness x angle: simulation (paper) per cell."""
    ts, angles, grid = pry_grid(records)
    rows = []
    for t, row in zip(ts, grid, strict=True):
        cells = []
        for a, v in zip(angles, row, strict=True):
            paper = paper_pry(t, a)
            cells.append("—" if v is None else f"{v:.2f}" + (f" ({paper:.1f})" if paper is not None
                                                            else ""))
        rows.append((t, *cells))
    n = {len(of_study(records, "pry", thickness_mm=t, angle_deg=a)) for t in ts for a in angles}
    strict = [r for r in of_study(records, "pry") if pry_strict(r)]
    return Table("Book pry: success by thickness and prying angle — simulation (paper)",
                 ("thickness mm", *(f"{a:g}°" for a in angles)), tuple(rows),
                 f"Trials per cell: {', '.join(map(str, sorted(n)))}. "
                 "Success = the pried book ends on the target book in physics (stacked and "
                 f"also square: {len(strict)}/{len(of_study(records, 'pry'))} trials). Paper: "
                 "spine gap 5 ± 2 mm (the simulated books draw a 3-7 mm gap per seed).")


def ruler_table(records: Sequence[Record]) -> Table:
    """Ruler push-grasp: success and failures split by grasp / placement / planning."""
    rows = []
    for name, _ in RULERS:
        for surface in SURFACES:
            rs = of_study(records, "rulers", ruler=name, surface=surface)
            if not rs:
                continue
            count = {k: sum(outcome(r) == k for r in rs)
                     for k in ("success", "grasp", "placement", "planning", "other")}
            if name == "straight":
                paper = "100 %"
            else:
                place, grasp = ref.TRIANGLE_PLACE_TO_GRASP_FAILURES[surface]
                paper = f"placement:grasp failures {place}:{grasp}"
            rows.append((name, surface, pct(count["success"], len(rs)), count["grasp"],
                         count["placement"], count["planning"], count["other"], paper))
    return Table("Rulers: push-grasp into the holder",
                 ("ruler", "on", "success", "grasp fail", "placement fail", "planning fail",
                  "other", "paper"), tuple(rows),
                 f"grasp fail = the push-grasp failed before the ruler rose "
                 f"{LIFT_DETECT_M * 100:.0f} cm; placement fail = lifted, not in the holder; "
                 "planning fail = no refinement.")


def timing_table(records: Sequence[Record]) -> Table:
    """Per study: trials, errors, median rollout wall time, median real-time factor."""
    rows = []
    for study in STUDIES:
        rs = of_study(records, study)
        if not rs:
            continue
        ok = [r for r in rs if r.get("status") != "error"]
        rows.append((study, len(rs), len(rs) - len(ok),
                     statistics.median(r["wall_s"] for r in ok) if ok else None,
                     statistics.median(r["real_time_factor"] for r in ok) if ok else None))
    return Table("Trials and timing", ("study", "trials", "errors", "median wall s",
                                       "median RTF"), tuple(rows))


def primitive_tables(records: Sequence[Record]) -> list[Table]:
    """The tables of every study present in ``records``."""
    builders = {"contact": contact_table, "paper": paper_table, "pry": pry_table,
                "rulers": ruler_table}
    tables = [builders[s](records) for s in STUDIES if of_study(records, s)]
    return [*tables, timing_table(records)]
