"""Scene files: JSON (format ``desk-tamp-scene``, version 1) to and from Scene values.

Loading runs three layers of checks and stops at the first problem with a
``SceneError`` whose message names the field and what would be valid:
structure (the shipped JSON Schema), references (ids, supports, cycles), and
geometry (``desk_tamp.scene.checks``).
"""

from __future__ import annotations

import json
import math
import re
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from desk_tamp.errors import SceneError
from desk_tamp.geometry import Pose2D, as_ccw, contains_point, is_convex
from desk_tamp.scene import checks
from desk_tamp.scene.model import (
    HOLDER,
    TABLE,
    Kind,
    PenHolder,
    Scene,
    SceneObject,
    Size,
    make_table,
    paper_thickness_m,
)
from desk_tamp.userfile import decode_text, parse_json, path_text, read_bytes, short

FORMAT = "desk-tamp-scene"
VERSION = 1
SUPPORT_TOL_M = 0.003
"""How far an object's underside may sit from its support's top (m); the simulator's
read-back (``desk_tamp.sim.readback``) grounds with the same tolerance."""
SUPPORTING_KINDS = (Kind.BOOK, Kind.PAPER)
RESERVED_IDS = frozenset({TABLE, HOLDER, "none", "many", "and", "not", "either", "object",
                          "define", "domain", "problem"})
RESERVED_ID_PATTERN = re.compile(r"^[ld][0-9]+$")
MAX_FILE_BYTES = 256 * 1024
"""Largest scene file read (bytes): an 80-object random desk, the largest any tool here
makes, is ~25 KB; the schema allows at most 200 objects."""
MAX_OBJECTS = 200
"""Most objects a scene may hold (the schema's ``objects.maxItems``), checked first."""


@cache
def schema() -> dict[str, Any]:
    """The scene JSON Schema shipped with the package."""
    text = resources.files("desk_tamp.scene").joinpath("scene.schema.json").read_text()
    return json.loads(text)


def _path(parts: Any) -> str:
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "scene"


def _schema_error(data: Any) -> SceneError | None:
    from jsonschema import Draft202012Validator

    validator = Draft202012Validator(schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: (len(e.absolute_path), e.path))
    if not errors:
        return None
    err = errors[0]
    where = _path(err.absolute_path)
    kind = err.validator
    value = err.instance
    if kind == "required":
        missing = [k for k in err.validator_value if k not in (value or {})]
        return SceneError(f"{where}.{missing[0]}" if where != "scene" else missing[0],
                          "is required")
    if kind == "additionalProperties":
        allowed = ", ".join(sorted(err.schema.get("properties", {})))
        extra = sorted(set(value) - set(err.schema.get("properties", {})))
        return SceneError(f"{where}.{extra[0]}" if where != "scene" else extra[0],
                          f"unknown field; valid fields: {allowed}")
    if kind == "enum":
        valid = ", ".join(dict.fromkeys(str(v).removesuffix(".0") for v in err.validator_value))
        return SceneError(where, f"{short(value)} is not valid; valid: {valid}")
    if kind == "const":
        return SceneError(where, f"must be {err.validator_value!r}, got {short(value)}")
    if kind in ("exclusiveMinimum", "minimum", "maximum") and isinstance(value, int | float):
        if kind == "exclusiveMinimum" or (isinstance(value, float) and math.isnan(value)):
            bounds = err.schema
            return SceneError(where, f"must be a positive finite number of metres "
                                     f"(<= {bounds.get('maximum')}), got {value!r}")
        return SceneError(where, f"must be between {err.schema.get('minimum')} and "
                                 f"{err.schema.get('maximum')}, got {value!r}")
    if kind == "type":
        return SceneError(where, f"must be of type {err.validator_value}, got {short(value)}")
    if kind == "pattern":
        return SceneError(where, f"{short(value)} must start with a letter and use only "
                                 "letters, digits, '_' and '-'")
    if kind in ("minItems", "maxItems"):
        bound = "at least" if kind == "minItems" else "at most"
        return SceneError(where, f"has {len(value)} items; valid: {bound} "
                                 f"{err.validator_value}")
    if kind in ("minLength", "maxLength"):
        bound = "at least" if kind == "minLength" else "at most"
        return SceneError(where, f"is {len(value)} characters long; valid: {bound} "
                                 f"{err.validator_value}")
    return SceneError(where, short(err.message))


def _size_of(index: int, raw: dict[str, Any]) -> Size:
    kind = Kind(raw["kind"])
    size = raw["size"]
    where = f"objects[{index}].size"
    length = float(size["length_m"])
    width = size.get("width_m")
    height = size.get("height_m")
    if kind is Kind.TRIANGLE_RULER:
        if "angle_deg" not in raw:
            raise SceneError(f"objects[{index}].angle_deg", "is required for a triangle_ruler; "
                                                           "valid: 30, 45")
        derived = length * math.tan(math.radians(float(raw["angle_deg"])))
        if width is not None and abs(width - derived) > 0.02 * derived:
            raise SceneError(f"{where}.width_m", f"a {raw['angle_deg']}° triangle of length "
                                                 f"{length} m is {derived:.4f} m wide; omit it "
                                                 "or give that value")
        width = derived
    elif raw.get("angle_deg") is not None:
        raise SceneError(f"objects[{index}].angle_deg", "only a triangle_ruler has an angle")
    if kind is Kind.PAPER:
        if "gsm" not in raw:
            raise SceneError(f"objects[{index}].gsm", "is required for paper; valid: 30 to 300")
        if height is None:
            height = paper_thickness_m(float(raw["gsm"]))
    elif raw.get("gsm") is not None:
        raise SceneError(f"objects[{index}].gsm", "only paper has a grammage")
    for name, value in (("width_m", width), ("height_m", height)):
        if value is None:
            raise SceneError(f"{where}.{name}", "is required: a positive number of metres")
    if width > length + 1e-12:
        raise SceneError(f"{where}.width_m", f"{width} m exceeds length_m {length} m; the long "
                                             "side lies along the object's x axis")
    return Size(length_m=length, width_m=float(width), height_m=float(height))


def _spine_of(index: int, raw: dict[str, Any]) -> str | None:
    """A book's spine side ("+y", "-y") or None (absent: unknown); only books have one."""
    spine = raw.get("spine")
    if spine is not None and raw["kind"] != Kind.BOOK.value:
        raise SceneError(f"objects[{index}].spine", "only a book has a spine")
    return spine


def _resolve_supports(
    raws: list[dict[str, Any]], sizes: list[Size], table_z: float
) -> tuple[list[str], list[float]]:
    """Support id and underside height for every object, explicit or derived."""
    ids = [r["id"] for r in raws]
    index_of = {oid: i for i, oid in enumerate(ids)}
    n = len(raws)
    support: list[str | None] = [None] * n
    z: list[float | None] = [None] * n
    poses = [Pose2D(r["pose"]["x_m"], r["pose"]["y_m"], r["pose"]["yaw_rad"]) for r in raws]
    probe = [
        SceneObject(id=ids[i], kind=Kind(raws[i]["kind"]), pose=poses[i], size=sizes[i],
                    support=TABLE, z_m=0.0)
        for i in range(n)
    ]
    supporters = [i for i in range(n) if probe[i].kind in SUPPORTING_KINDS]
    valid_supports = ", ".join([TABLE, HOLDER, *(ids[i] for i in supporters)])

    for i, raw in enumerate(raws):
        on = raw.get("on")
        if on is None:
            continue
        if on in (TABLE, HOLDER):
            support[i] = on
        elif on not in index_of:
            raise SceneError(f"objects[{i}].on", f"{on!r} is not an object id; valid: "
                                                 f"{valid_supports}")
        elif on == ids[i]:
            raise SceneError(f"objects[{i}].on", f"{on!r} cannot rest on itself")
        elif probe[index_of[on]].kind not in SUPPORTING_KINDS:
            raise SceneError(f"objects[{i}].on", f"{on!r} is a {probe[index_of[on]].kind} and "
                                                 f"cannot hold objects; valid: {valid_supports}")
        else:
            support[i] = on

    _check_cycles(support, ids)

    def rests_on(j: int, i: int) -> bool:
        """True when j is known (explicitly so far) to rest on i, directly or not."""
        current = support[j]
        while current is not None and current not in (TABLE, HOLDER):
            if current == ids[i]:
                return True
            current = support[index_of[current]]
        return False

    def candidates(i: int) -> list[int]:
        centre = poses[i].xy
        return [j for j in supporters if j != i and not rests_on(j, i)
                and contains_point(probe[j].footprint, centre)]

    progress = True
    while progress:
        progress = False
        for i in range(n):
            if z[i] is not None:
                continue
            if support[i] is not None:
                below = support[i]
                if below in (TABLE, HOLDER):
                    z[i] = table_z
                elif z[index_of[below]] is not None:
                    j = index_of[below]
                    z[i] = z[j] + sizes[j].height_m
                else:
                    continue
                given = raws[i].get("z_m")
                if given is not None and abs(given - z[i]) > SUPPORT_TOL_M:
                    raise SceneError(f"objects[{i}].z_m",
                                     f"{given} m does not match its support {below!r}, "
                                     f"whose top is at {z[i]:.4f} m")
                progress = True
                continue
            cands = candidates(i)
            if any(z[j] is None for j in cands):
                continue
            given = raws[i].get("z_m")
            tops = [(z[j] + sizes[j].height_m, j) for j in cands]
            if given is not None:
                fits = [(top, j) for top, j in tops if abs(given - top) <= SUPPORT_TOL_M]
                if abs(given - table_z) <= SUPPORT_TOL_M:
                    fits.append((table_z, -1))
                if not fits:
                    raise SceneError(f"objects[{i}].z_m", f"{given} m matches no support under "
                                                          f"{ids[i]!r}; give 'on' explicitly")
                _, j = max(fits)
            else:
                j = max(tops)[1] if tops else -1
            support[i] = TABLE if j < 0 else ids[j]
            z[i] = table_z if j < 0 else z[j] + sizes[j].height_m
            progress = True

    unresolved = [i for i in range(n) if z[i] is None]
    if unresolved:
        i = unresolved[0]
        others = ", ".join(ids[j] for j in candidates(i))
        raise SceneError(f"objects[{i}].on", f"cannot tell what {ids[i]!r} rests on (its footprint "
                                             f"overlaps {others} both ways); give 'on' or 'z_m'")
    return [s for s in support if s is not None], [float(v) for v in z if v is not None]


def _check_cycles(support: list[str | None], ids: list[str]) -> None:
    index_of = {oid: i for i, oid in enumerate(ids)}
    for start in range(len(ids)):
        seen = [ids[start]]
        current = support[start]
        while current is not None and current not in (TABLE, HOLDER):
            if current == ids[start]:
                raise SceneError(f"objects[{start}].on",
                                 "support cycle " + " -> ".join([*seen, current]))
            if current in seen:
                break
            seen.append(current)
            current = support[index_of[current]]


def scene_from_dict(data: Any, *, source: str | None = None) -> Scene:
    """Build and fully validate a Scene from parsed JSON (raises SceneError)."""
    try:
        return _scene_from_dict(data)
    except SceneError as err:
        if source:
            raise err.with_source(source) from None
        raise


def _non_finite(data: Any, parts: tuple[Any, ...] = ()) -> SceneError | None:
    """JSON Schema cannot reject NaN or infinity (Python's json reads both); this does."""
    if isinstance(data, float) and not math.isfinite(data):
        return SceneError(_path(parts), f"must be a finite number, got {data!r}")
    items = data.items() if isinstance(data, dict) else (
        enumerate(data) if isinstance(data, list) else ())
    for key, value in items:
        err = _non_finite(value, (*parts, key))
        if err is not None:
            return err
    return None


def _scene_from_dict(data: Any) -> Scene:
    if isinstance(data, dict) and isinstance(data.get("objects"), list) and len(
            data["objects"]) > MAX_OBJECTS:
        raise SceneError("objects", f"has {len(data['objects'])} items; valid: at most "
                                    f"{MAX_OBJECTS}")
    err = _non_finite(data) or _schema_error(data)
    if err is not None:
        raise err
    table_raw = data["table"]
    outline = as_ccw(table_raw["outline_m"])
    if not is_convex(outline):
        raise SceneError("table.outline_m", "must be a convex polygon with non-zero area")
    table = make_table(float(table_raw["top_z_m"]), outline)
    h = data["pen_holder"]
    holder = PenHolder(x_m=float(h["x_m"]), y_m=float(h["y_m"]), radius_m=float(h["radius_m"]),
                       height_m=float(h["height_m"]))
    raws = data["objects"]
    seen: dict[str, int] = {}
    for i, raw in enumerate(raws):
        key = raw["id"].lower()
        if key in RESERVED_IDS or RESERVED_ID_PATTERN.match(key):
            raise SceneError(f"objects[{i}].id", f"{raw['id']!r} is reserved by the planner "
                                                 "(table, holder, none, many, l<N>, d<N>, PDDL "
                                                 "keywords); choose another id")
        if key in seen:
            raise SceneError(f"objects[{i}].id", f"{raw['id']!r} is already used by "
                                                 f"objects[{seen[key]}]; ids must be unique "
                                                 "(ignoring case: PDDL names are case-blind)")
        seen[key] = i
    sizes = [_size_of(i, raw) for i, raw in enumerate(raws)]
    supports, zs = _resolve_supports(raws, sizes, table.top_z_m)
    objects = tuple(
        SceneObject(
            id=raw["id"],
            kind=Kind(raw["kind"]),
            pose=Pose2D(float(raw["pose"]["x_m"]), float(raw["pose"]["y_m"]),
                        float(raw["pose"]["yaw_rad"])),
            size=sizes[i],
            support=supports[i],
            z_m=zs[i],
            gsm=float(raw["gsm"]) if raw.get("gsm") is not None else None,
            angle_deg=float(raw["angle_deg"]) if raw.get("angle_deg") is not None else None,
            spine=_spine_of(i, raw),
        )
        for i, raw in enumerate(raws)
    )
    goal = tuple(tuple(atom) for atom in data["goal"]) if "goal" in data else None
    scene = Scene(name=data.get("name", "scene"), table=table, holder=holder, objects=objects,
                  goal=goal, description=data.get("description", ""))
    checks.check_scene(scene)
    return scene


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The JSON form of a Scene; ``scene_from_dict`` of it gives the same Scene."""
    objects = []
    for o in scene.objects:
        raw: dict[str, Any] = {
            "id": o.id,
            "kind": o.kind.value,
            "pose": {"x_m": o.pose.x_m, "y_m": o.pose.y_m, "yaw_rad": o.pose.yaw_rad},
            "size": {"length_m": o.size.length_m, "width_m": o.size.width_m,
                     "height_m": o.size.height_m},
            "on": o.support,
        }
        if o.gsm is not None:
            raw["gsm"] = o.gsm
        if o.angle_deg is not None:
            raw["angle_deg"] = o.angle_deg
        if o.spine is not None:
            raw["spine"] = o.spine
        objects.append(raw)
    data: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "name": scene.name,
        "table": {"top_z_m": scene.table.top_z_m,
                  "outline_m": [[float(x), float(y)] for x, y in scene.table.outline_m]},
        "pen_holder": {"x_m": scene.holder.x_m, "y_m": scene.holder.y_m,
                       "radius_m": scene.holder.radius_m, "height_m": scene.holder.height_m},
        "objects": objects,
    }
    if scene.description:
        data["description"] = scene.description
    if scene.goal is not None:
        data["goal"] = [list(atom) for atom in scene.goal]
    return data


def loads(text: str, *, source: str | None = None) -> Scene:
    """Parse a scene from JSON text (duplicate keys and deep nesting rejected)."""
    try:
        data = parse_json(text, field="json", error=SceneError)
    except SceneError as err:
        raise (err.with_source(source) if source else err) from None
    return scene_from_dict(data, source=source)


def load(path: str | Path) -> Scene:
    """Read and validate a scene file (a regular file of at most MAX_FILE_BYTES)."""
    p = Path(path)
    if not p.exists() and not p.is_symlink():
        raise SceneError("scene", f"no such file {path_text(p)!r}; give a scene file or a "
                                  "built-in name (see 'desk-tamp scenes')")
    raw = read_bytes(p, field="scene", max_bytes=MAX_FILE_BYTES, error=SceneError)
    return loads(decode_text(raw, field="scene", error=SceneError),
                 source=path_text(p))


def dumps(scene: Scene) -> str:
    """The scene as indented JSON text."""
    return json.dumps(scene_to_dict(scene), indent=2) + "\n"


def save(scene: Scene, path: str | Path) -> None:
    """Write a scene file atomically (a temporary file renamed into place)."""
    p = Path(path)
    text = dumps(scene)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(p)
