"""Built-in scenes: the paper's 36 evaluation desks (C211 … C513) and a busier "demo".

Scene ``Cxyz`` is layout ``z`` of the paper's combination ``Cxy`` (x categories,
combination y). The paper's own layouts are only shown on its project website, so
these are our reconstructions with the listed objects, realistic sizes, and one
feature per layout the planner must handle: objects apart, small objects on a sheet
or a book, two items within 0.04 m (pushed apart first), a ruler on a book, or a
ruler whose push path to the table edge crosses a sheet (so it must wait). C311 and
C411 keep the paper's worst case: a straight ruler lying on the paper. Of the 16
other ruler scenes, 8 hold a straight ruler and 8 a triangle, as in the paper.

All poses are in the UR5e base frame (metres, radians, z up); every scene is built as
a JSON-style dict and validated by :func:`desk_tamp.scene.io.scene_from_dict`.
"""

from __future__ import annotations

from functools import cache
from types import MappingProxyType
from typing import Any

from desk_tamp.errors import SceneError
from desk_tamp.scene.io import FORMAT, VERSION, scene_from_dict
from desk_tamp.scene.model import TABLE, Scene

TABLE_OUTLINE_M = ((0.20, -0.45), (0.80, -0.45), (0.80, 0.45), (0.20, 0.45))
"""The desk top (base frame, m): 0.6 m deep, 0.9 m wide, its near edge 0.2 m from the base."""
PEN_HOLDER = MappingProxyType({"x_m": 0.30, "y_m": 0.36, "radius_m": 0.045, "height_m": 0.10})
"""The pen holder: a cup in the near left corner of the desk (m)."""

# Object catalogue: key -> (kind, length_m, width_m, height_m, extra fields). Paper height
# comes from its grammage and a triangle's width from its angle, so both are None.
_CATALOGUE: MappingProxyType[str, tuple[Any, ...]] = MappingProxyType({
    "pen": ("pen", 0.140, 0.010, 0.010, ()),
    "pen_l": ("pen", 0.148, 0.011, 0.011, ()),
    "pen_s": ("pen", 0.132, 0.009, 0.009, ()),
    "eraser": ("eraser", 0.060, 0.022, 0.011, ()),
    "eraser_s": ("eraser", 0.045, 0.020, 0.010, ()),
    "lead": ("lead_case", 0.080, 0.016, 0.008, ()),
    "lead_l": ("lead_case", 0.090, 0.018, 0.009, ()),
    "ruler15": ("ruler", 0.15, 0.025, 0.002, ()),
    "ruler20": ("ruler", 0.20, 0.030, 0.002, ()),
    "ruler30": ("ruler", 0.30, 0.035, 0.002, ()),
    "tri30": ("triangle_ruler", 0.18, None, 0.002, (("angle_deg", 30),)),
    "tri45": ("triangle_ruler", 0.15, None, 0.002, (("angle_deg", 45),)),
    "a4": ("paper", 0.297, 0.210, None, (("gsm", 80),)),
    "a4_70": ("paper", 0.297, 0.210, None, (("gsm", 70),)),
    "a4_100": ("paper", 0.297, 0.210, None, (("gsm", 100),)),
    "book_a5": ("book", 0.21, 0.148, 0.0065, ()),
    "book_b5": ("book", 0.24, 0.170, 0.009, ()),
    "book_l": ("book", 0.26, 0.185, 0.012, ()),
})

Row = tuple[Any, ...]
"""One object: (id, catalogue key, x_m, y_m, yaw_rad[, support id]); support defaults to table."""

# name -> (one-line description, objects). Layout notes: "near" means within 0.04 m.
_LAYOUTS: tuple[tuple[str, str, tuple[Row, ...]], ...] = (
    ("C211", "paper + 2 pens; all apart", (
        ("paper1", "a4", 0.56, -0.20, 0.30), ("pen1", "pen", 0.40, 0.12, 1.10),
        ("pen2", "pen_l", 0.62, 0.20, -0.45))),
    ("C212", "paper + 2 pens; a pen on the paper", (
        ("paper1", "a4_70", 0.52, 0.06, -0.25), ("pen1", "pen", 0.53, 0.05, 0.50, "paper1"),
        ("pen2", "pen_s", 0.42, -0.30, 0.15))),
    ("C213", "paper + 2 pens; the two pens lie near each other", (
        ("paper1", "a4_100", 0.57, 0.17, 0.45), ("pen1", "pen", 0.42, -0.22, 0.20),
        ("pen2", "pen_l", 0.44, -0.19, 0.30))),
    ("C221", "2 books + pen; books apart", (
        ("book1", "book_b5", 0.45, -0.25, 0.20), ("book2", "book_a5", 0.60, 0.15, -0.35),
        ("pen1", "pen", 0.36, 0.05, 0.90))),
    ("C222", "2 books + pen; books side by side, pen on a book", (
        ("book1", "book_l", 0.45, -0.12, 0.10), ("book2", "book_b5", 0.46, 0.08, 0.10),
        ("pen1", "pen", 0.46, -0.13, -0.50, "book1"))),
    ("C223", "2 books + pen; pen near a book", (
        ("book1", "book_a5", 0.62, -0.18, -0.40), ("book2", "book_l", 0.43, 0.12, 0.55),
        ("pen1", "pen_s", 0.58, -0.271, -0.40))),
    ("C311", "paper + pen + ruler; straight ruler on the paper (the paper's worst case)", (
        ("paper1", "a4", 0.55, -0.05, 0.20), ("ruler1", "ruler20", 0.56, -0.04, 0.45, "paper1"),
        ("pen1", "pen", 0.45, 0.28, -0.30))),
    ("C312", "paper + pen + triangle; triangle's push path crosses the paper, pen on it", (
        ("paper1", "a4", 0.55, 0.27, 0.12), ("pen1", "pen", 0.58, 0.28, -0.60, "paper1"),
        ("triangle1", "tri30", 0.50, 0.02, 0.25))),
    ("C313", "paper + pen + ruler; pen near the ruler", (
        ("paper1", "a4_70", 0.58, 0.18, -0.35), ("ruler1", "ruler30", 0.42, -0.20, 1.45),
        ("pen1", "pen", 0.465, -0.21, 1.50))),
    ("C321", "paper + pen + eraser; all apart", (
        ("paper1", "a4", 0.55, 0.10, -0.20), ("pen1", "pen", 0.40, -0.28, 0.35),
        ("eraser1", "eraser", 0.62, -0.25, 1.00))),
    ("C322", "paper + pen + lead case; lead case on the paper", (
        ("paper1", "a4_100", 0.50, -0.15, 0.40),
        ("lead_case1", "lead", 0.52, -0.12, -0.30, "paper1"),
        ("pen1", "pen_l", 0.55, 0.22, 1.20))),
    ("C323", "paper + pen + eraser; eraser near the pen", (
        ("paper1", "a4_70", 0.56, 0.20, 0.15), ("pen1", "pen", 0.45, -0.20, -0.30),
        ("eraser1", "eraser", 0.469, -0.173, -0.30))),
    ("C331", "book + pen + ruler; ruler on the book", (
        ("book1", "book_b5", 0.52, -0.10, 0.30), ("ruler1", "ruler15", 0.52, -0.09, 0.35, "book1"),
        ("pen1", "pen", 0.42, 0.25, 0.80))),
    ("C332", "book + pen + triangle; triangle's push path crosses the book", (
        ("book1", "book_a5", 0.29, -0.05, 1.52), ("triangle1", "tri30", 0.475, -0.05, 1.45),
        ("pen1", "pen", 0.62, 0.20, 0.30))),
    ("C333", "book + pen + ruler; ruler on the book, pen near the book", (
        ("book1", "book_l", 0.55, 0.05, -0.30), ("ruler1", "ruler20", 0.55, 0.05, -0.25, "book1"),
        ("pen1", "pen", 0.515, -0.062, -0.30))),
    ("C341", "2 books + pen + eraser; all apart", (
        ("book1", "book_b5", 0.48, -0.25, -0.25), ("book2", "book_l", 0.58, 0.14, 0.40),
        ("pen1", "pen", 0.33, 0.05, 1.30), ("eraser1", "eraser", 0.70, -0.07, 0.60))),
    ("C342", "2 books + pen + lead case; books end to end, lead case on a book", (
        ("book1", "book_a5", 0.40, -0.20, 0.15), ("book2", "book_b5", 0.647, -0.163, 0.15),
        ("lead_case1", "lead_l", 0.64, -0.16, 1.00, "book2"), ("pen1", "pen", 0.48, 0.20, -0.50))),
    ("C343", "2 books + pen + eraser; eraser near the pen", (
        ("book1", "book_b5", 0.64, -0.10, 0.50), ("book2", "book_a5", 0.36, -0.28, -0.20),
        ("pen1", "pen", 0.45, 0.15, 0.20), ("eraser1", "eraser_s", 0.464, 0.181, 0.20))),
    ("C351", "paper + book + pen; all apart", (
        ("paper1", "a4", 0.56, -0.20, -0.20), ("book1", "book_b5", 0.50, 0.17, 0.35),
        ("pen1", "pen", 0.30, -0.05, 1.40))),
    ("C352", "paper + book + pen; pen on the book, paper near the book", (
        ("book1", "book_l", 0.45, 0.10, -0.15), ("paper1", "a4_70", 0.477, -0.124, -0.15),
        ("pen1", "pen", 0.47, 0.11, 0.60, "book1"))),
    ("C353", "paper + book + pen; pen on the paper", (
        ("paper1", "a4_100", 0.60, 0.12, 0.55), ("book1", "book_a5", 0.42, -0.28, -0.45),
        ("pen1", "pen_l", 0.60, 0.10, -0.20, "paper1"))),
    ("C411", "paper + pen + ruler + eraser; straight ruler on the paper (worst case)", (
        ("paper1", "a4", 0.52, 0.02, -0.25), ("ruler1", "ruler15", 0.53, 0.03, 1.35, "paper1"),
        ("pen1", "pen", 0.40, -0.30, 0.25), ("eraser1", "eraser", 0.45, 0.30, -0.50))),
    ("C412", "paper + pen + triangle + lead case; triangle's push path crosses the paper, "
             "lead case on the paper", (
        ("paper1", "a4_70", 0.50, -0.27, 0.10), ("triangle1", "tri30", 0.48, -0.02, -0.35),
        ("lead_case1", "lead", 0.52, -0.29, 0.90, "paper1"), ("pen1", "pen", 0.60, 0.25, -0.80))),
    ("C413", "paper + pen + ruler + eraser; eraser near the pen", (
        ("paper1", "a4", 0.60, 0.16, 0.35), ("ruler1", "ruler15", 0.45, -0.22, 0.55),
        ("pen1", "pen", 0.30, 0.05, 1.20), ("eraser1", "eraser", 0.273, 0.06, 1.20))),
    ("C421", "book + pen + ruler + lead case; ruler on the book", (
        ("book1", "book_l", 0.55, -0.12, 0.20), ("ruler1", "ruler20", 0.55, -0.115, 0.25, "book1"),
        ("pen1", "pen", 0.40, 0.18, -0.70), ("lead_case1", "lead", 0.65, 0.22, 0.30))),
    ("C422", "book + pen + triangle + lead case; triangle's push path crosses the book, "
             "lead case on the book", (
        ("book1", "book_a5", 0.50, -0.314, 0.10), ("triangle1", "tri45", 0.50, -0.10, 0.15),
        ("lead_case1", "lead", 0.49, -0.31, -0.50, "book1"), ("pen1", "pen", 0.55, 0.22, 0.40))),
    ("C423", "book + pen + ruler + lead case; ruler on the book, lead case near the pen", (
        ("book1", "book_b5", 0.46, -0.15, -0.45),
        ("ruler1", "ruler15", 0.46, -0.15, -0.40, "book1"),
        ("pen1", "pen", 0.60, 0.20, 0.10), ("lead_case1", "lead", 0.597, 0.228, 0.10))),
    ("C431", "book + paper + pen + ruler; ruler on the book, pen on the paper", (
        ("book1", "book_b5", 0.42, 0.14, 0.40), ("ruler1", "ruler15", 0.43, 0.14, 0.45, "book1"),
        ("paper1", "a4", 0.56, -0.20, 0.10), ("pen1", "pen", 0.55, -0.21, 1.10, "paper1"))),
    ("C432", "book + paper + pen + triangle; triangle's push path crosses the paper and "
             "the book", (
        ("paper1", "a4", 0.335, -0.28, 1.50), ("book1", "book_a5", 0.60, -0.27, 1.65),
        ("triangle1", "tri30", 0.48, -0.02, 0.12), ("pen1", "pen", 0.55, 0.25, 0.70))),
    ("C433", "book + paper + pen + ruler; paper near the book, ruler apart", (
        ("book1", "book_l", 0.62, -0.10, 1.45), ("paper1", "a4_70", 0.404, -0.074, 1.45),
        ("ruler1", "ruler30", 0.50, 0.28, 0.60), ("pen1", "pen", 0.35, -0.33, 0.30))),
    ("C441", "book + paper + pen + eraser; all apart", (
        ("book1", "book_a5", 0.42, -0.26, 0.50), ("paper1", "a4", 0.60, 0.10, -0.40),
        ("pen1", "pen", 0.36, 0.10, 1.00), ("eraser1", "eraser", 0.66, -0.25, -0.30))),
    ("C442", "book + paper + pen + lead case; lead case on the book, pen on the paper", (
        ("book1", "book_b5", 0.62, -0.18, 0.25), ("paper1", "a4_70", 0.45, 0.16, 0.30),
        ("lead_case1", "lead", 0.63, -0.17, -0.60, "book1"),
        ("pen1", "pen", 0.44, 0.15, -0.20, "paper1"))),
    ("C443", "book + paper + pen + eraser; eraser near the pen, paper near the book", (
        ("book1", "book_l", 0.45, -0.22, -0.10), ("paper1", "a4", 0.522, -0.004, -0.10),
        ("pen1", "pen", 0.52, 0.28, 0.45), ("eraser1", "eraser", 0.525, 0.316, 0.45))),
    ("C511", "book + paper + pen + triangle + eraser; triangle on the book, eraser on the "
             "paper", (
        ("book1", "book_l", 0.45, 0.12, 0.30), ("triangle1", "tri45", 0.46, 0.12, 0.35, "book1"),
        ("paper1", "a4", 0.56, -0.24, -0.15), ("eraser1", "eraser", 0.58, -0.25, 0.80, "paper1"),
        ("pen1", "pen", 0.70, 0.06, 1.30))),
    ("C512", "book + paper + pen + triangle + eraser; triangle's push path crosses the "
             "paper, pen on the book", (
        ("paper1", "a4_70", 0.55, 0.28, -0.10), ("triangle1", "tri30", 0.52, 0.03, 0.20),
        ("book1", "book_a5", 0.46, -0.28, 0.45), ("pen1", "pen", 0.47, -0.27, -0.30, "book1"),
        ("eraser1", "eraser", 0.68, -0.10, 0.90))),
    ("C513", "book + paper + pen + triangle + eraser; eraser near the pen, paper near the "
             "book", (
        ("book1", "book_b5", 0.60, 0.16, -0.25), ("paper1", "a4_100", 0.517, -0.046, -0.25),
        ("triangle1", "tri45", 0.40, -0.34, 1.00), ("pen1", "pen", 0.70, -0.28, 0.60),
        ("eraser1", "eraser_s", 0.684, -0.256, 0.60))),
    ("demo", "busy desk: 2 books, paper, 2 pens 3.5 cm apart, eraser and ruler on books, "
             "ruler on paper, triangle on table", (
        ("book1", "book_a5", 0.35, -0.30, 0.25), ("eraser1", "eraser", 0.35, -0.29, -0.50, "book1"),
        ("book2", "book_l", 0.64, -0.22, -0.30),
        ("ruler1", "ruler20", 0.64, -0.215, -0.25, "book2"),
        ("paper1", "a4", 0.55, 0.08, 0.15), ("ruler2", "ruler15", 0.56, 0.09, 1.30, "paper1"),
        ("triangle1", "tri30", 0.55, 0.33, 0.10), ("pen1", "pen", 0.27, 0.02, 1.35),
        ("pen2", "pen_l", 0.315, 0.03, 1.45))),
)

_SPINES: MappingProxyType[tuple[str, str], str] = MappingProxyType({
    ("C221", "book2"): "-y", ("C222", "book2"): "-y", ("C223", "book1"): "+y",
    ("C341", "book1"): "+y", ("C342", "book1"): "+y", ("C343", "book2"): "+y",
    ("demo", "book1"): "+y",
})
"""(scene, book) -> spine side of the book the plan pries in the two-book desks: its
spine faces the book it is pulled onto (in C342, end to end, neither long edge does; +y).
Every other book's spine is left unknown."""

BUILTIN_NAMES: tuple[str, ...] = tuple(name for name, _, _ in _LAYOUTS)
"""Built-in scene names: C211 … C513 in the paper's order, then "demo"."""
DEFAULT_SCENE = "demo"
"""The scene the CLI uses when none is named."""


def _object_dict(row: Row) -> dict[str, Any]:
    """One scene-file object from a layout row (base frame, m, rad)."""
    oid, key, x, y, yaw = row[:5]
    support = row[5] if len(row) > 5 else TABLE
    kind, length, width, height, extra = _CATALOGUE[key]
    size = {name: value for name, value in (("length_m", length), ("width_m", width),
                                             ("height_m", height)) if value is not None}
    return {"id": oid, "kind": kind, "pose": {"x_m": x, "y_m": y, "yaw_rad": yaw},
            "size": size, "on": support, **dict(extra)}


def _with_spine(obj: dict[str, Any], spine: str | None) -> dict[str, Any]:
    return obj if spine is None else {**obj, "spine": spine}


def builtin_scene_dict(name: str) -> dict[str, Any]:
    """The scene-file form (a fresh JSON-style dict) of the built-in scene ``name``.

    Raises SceneError for an unknown name, listing the valid ones.
    """
    for layout_name, description, rows in _LAYOUTS:
        if layout_name == name:
            return {
                "format": FORMAT,
                "version": VERSION,
                "name": name,
                "description": description,
                "table": {"top_z_m": 0.0, "outline_m": [list(p) for p in TABLE_OUTLINE_M]},
                "pen_holder": dict(PEN_HOLDER),
                "objects": [_with_spine(_object_dict(row), _SPINES.get((name, row[0])))
                            for row in rows],
            }
    raise SceneError("scene", f"unknown built-in {name!r}; valid: {', '.join(BUILTIN_NAMES)} "
                              "(see 'desk-tamp scenes'), or give a scene file")


@cache
def builtin_scene(name: str) -> Scene:
    """The validated built-in scene ``name`` (e.g. "C311" or "demo"), built once and cached.

    Poses are in the UR5e base frame (m, rad). Raises SceneError for an unknown name.
    """
    return scene_from_dict(builtin_scene_dict(name), source=f"built-in {name}")


def builtin_descriptions() -> list[tuple[str, str]]:
    """(name, one-line description) of every built-in scene, in BUILTIN_NAMES order."""
    return [(name, description) for name, description, _ in _LAYOUTS]
