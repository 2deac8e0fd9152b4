"""Built-in scenes: the paper's 36 desks plus "demo", their contents and layout features."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from desk_tamp.errors import SceneError
from desk_tamp.geometry import (
    contains_polygon,
    convex_hull,
    foot_on_segment,
    penetration_depth,
    polygon_distance,
    wrap_angle,
)
from desk_tamp.scene import TABLE, Category, Kind, Scene, scene_from_dict, scene_to_dict
from desk_tamp.scene.builtin import (
    BUILTIN_NAMES,
    DEFAULT_SCENE,
    builtin_descriptions,
    builtin_scene,
    builtin_scene_dict,
)

COMBINATIONS = ("C21", "C22", "C31", "C32", "C33", "C34", "C35",
                "C41", "C42", "C43", "C44", "C51")
PAPER_NAMES = tuple(f"{c}{z}" for c in COMBINATIONS for z in (1, 2, 3))
SMALL_EXTRA = {Kind.ERASER, Kind.LEAD_CASE}
RIGID = {Kind.RULER, Kind.TRIANGLE_RULER}

# The paper's table: (kind or set of allowed kinds, count) per combination.
CONTENTS: dict[str, list[tuple[set[Kind], int]]] = {
    "C21": [({Kind.PAPER}, 1), ({Kind.PEN}, 2)],
    "C22": [({Kind.BOOK}, 2), ({Kind.PEN}, 1)],
    "C31": [({Kind.PAPER}, 1), ({Kind.PEN}, 1), (RIGID, 1)],
    "C32": [({Kind.PAPER}, 1), ({Kind.PEN}, 1), (SMALL_EXTRA, 1)],
    "C33": [({Kind.BOOK}, 1), ({Kind.PEN}, 1), (RIGID, 1)],
    "C34": [({Kind.BOOK}, 2), ({Kind.PEN}, 1), (SMALL_EXTRA, 1)],
    "C35": [({Kind.PAPER}, 1), ({Kind.BOOK}, 1), ({Kind.PEN}, 1)],
    "C41": [({Kind.PAPER}, 1), ({Kind.PEN}, 1), (RIGID, 1), (SMALL_EXTRA, 1)],
    "C42": [({Kind.BOOK}, 1), ({Kind.PEN}, 1), (RIGID, 1), ({Kind.LEAD_CASE}, 1)],
    "C43": [({Kind.BOOK}, 1), ({Kind.PAPER}, 1), ({Kind.PEN}, 1), (RIGID, 1)],
    "C44": [({Kind.BOOK}, 1), ({Kind.PAPER}, 1), ({Kind.PEN}, 1), (SMALL_EXTRA, 1)],
    "C51": [({Kind.BOOK}, 1), ({Kind.PAPER}, 1), ({Kind.PEN}, 1), ({Kind.TRIANGLE_RULER}, 1),
            ({Kind.ERASER}, 1)],
}


def _near_pairs(scene: Scene) -> list[tuple[str, str]]:
    """Pairs on the same support closer than the planner's 0.04 m."""
    objs = scene.objects
    return [(a.id, b.id) for i, a in enumerate(objs) for b in objs[i + 1:]
            if a.support == b.support and polygon_distance(a.footprint, b.footprint) < 0.04]


def _sheets_in_push_path(scene: Scene, ruler) -> tuple[str, ...]:
    """Sheets on the table swept by pushing ``ruler`` sideways to its nearest table edge.

    Independent of the planner: edges within 45° of the ruler's long side, nearest foot
    of the perpendicular from its centre, footprint swept until it reaches the edge.
    """
    outline = scene.table.outline_m
    best = None
    for k, yaw in enumerate(scene.table.edge_yaws_rad):
        diff = abs(math.degrees(wrap_angle(ruler.pose.yaw_rad - yaw))) % 180.0
        if diff < 45.0 or diff > 135.0:
            foot = foot_on_segment(ruler.pose.xy, outline[k], outline[(k + 1) % len(outline)])
            distance = float(np.hypot(*(foot - ruler.pose.xy)))
            if best is None or distance < best[0]:
                best = (distance, foot)
    assert best is not None
    distance, foot = best
    swept = convex_hull(np.vstack([ruler.footprint,
                                   ruler.footprint + (foot - ruler.pose.xy)]))
    return tuple(o.id for o in scene.objects
                 if o.support == TABLE and o.category is Category.DEFORMABLE
                 and penetration_depth(swept, o.footprint) > 0.0)


def test_names_are_the_36_paper_scenes_then_demo():
    assert (*PAPER_NAMES, "demo") == BUILTIN_NAMES
    assert PAPER_NAMES[:4] == ("C211", "C212", "C213", "C221")
    assert PAPER_NAMES[-1] == "C513"
    assert DEFAULT_SCENE == "demo" and DEFAULT_SCENE in BUILTIN_NAMES


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_every_builtin_loads_and_is_cached(name):
    scene = builtin_scene(name)
    assert isinstance(scene, Scene)
    assert scene.name == name and scene.description
    assert scene.objects
    assert builtin_scene(name) is scene


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_round_trip_through_the_file_format(name):
    scene = builtin_scene(name)
    assert scene_from_dict(scene_to_dict(scene)) == scene
    assert scene_from_dict(builtin_scene_dict(name)) == scene


def test_scene_dict_is_a_fresh_copy():
    data = builtin_scene_dict("C211")
    data["objects"][0]["pose"]["x_m"] = 99.0
    data["pen_holder"]["x_m"] = 99.0
    assert builtin_scene_dict("C211")["objects"][0]["pose"]["x_m"] != 99.0
    assert builtin_scene_dict("C211")["pen_holder"]["x_m"] != 99.0


def test_descriptions_are_one_line_each_in_name_order():
    described = builtin_descriptions()
    assert [name for name, _ in described] == list(BUILTIN_NAMES)
    for name, text in described:
        assert text and "\n" not in text and len(text) < 120, name
        assert text == builtin_scene(name).description


@pytest.mark.parametrize("name", PAPER_NAMES)
def test_each_combination_has_the_papers_objects(name):
    kinds = Counter(o.kind for o in builtin_scene(name).objects)
    expected = CONTENTS[name[:3]]
    assert sum(kinds.values()) == sum(count for _, count in expected)
    for allowed, count in expected:
        assert sum(kinds[k] for k in allowed) >= count, (name, allowed, kinds)
    # x = number of the paper's categories (pen, eraser/lead case, ruler/triangle, paper, book)
    groups = {"pen" if k is Kind.PEN else "small" if k in SMALL_EXTRA
              else "rigid" if k in RIGID else k.value for k in kinds}
    assert len(groups) == int(name[1])


@pytest.mark.parametrize("name", ["C311", "C411"])
def test_worst_case_straight_ruler_lies_on_the_paper(name):
    scene = builtin_scene(name)
    rulers = [o for o in scene.objects if o.kind is Kind.RULER and o.support != TABLE]
    assert rulers and all(scene.get(r.support).kind is Kind.PAPER for r in rulers)


def test_straight_and_triangle_rulers_split_evenly_outside_the_worst_cases():
    kinds = Counter(o.kind for name in PAPER_NAMES if name not in ("C311", "C411")
                    for o in builtin_scene(name).objects if o.kind in RIGID)
    assert kinds[Kind.RULER] == kinds[Kind.TRIANGLE_RULER] == 8


@pytest.mark.parametrize("combination", ["C33", "C42", "C43"])
def test_some_layout_has_a_ruler_on_a_book(combination):
    def ruler_on_book(scene):
        return any(o.kind in RIGID and o.support != TABLE
                   and scene.get(o.support).kind is Kind.BOOK for o in scene.objects)
    assert any(ruler_on_book(builtin_scene(f"{combination}{z}")) for z in (1, 2, 3))


@pytest.mark.parametrize("name", ["C312", "C332", "C412", "C422", "C432", "C512"])
def test_ruler_on_the_table_waits_for_a_sheet_in_its_push_path(name):
    scene = builtin_scene(name)
    rulers = [o for o in scene.objects if o.kind in RIGID and o.support == TABLE]
    assert rulers and all(_sheets_in_push_path(scene, r) for r in rulers)


def test_c432_ruler_waits_for_both_sheets():
    scene = builtin_scene("C432")
    assert sorted(_sheets_in_push_path(scene, scene.get("triangle1"))) == ["book1", "paper1"]


@pytest.mark.parametrize("combination", COMBINATIONS)
def test_layouts_vary_between_apart_and_near(combination):
    scenes = [builtin_scene(f"{combination}{z}") for z in (1, 2, 3)]
    assert not _near_pairs(scenes[0]), "layout 1 keeps everything apart"
    assert any(_near_pairs(s) for s in scenes), "some layout has two items within 0.04 m"
    layouts = {tuple((o.id, o.pose, o.support) for o in s.objects) for s in scenes}
    assert len(layouts) == 3


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_yaws_are_varied_and_sizes_realistic(name):
    scene = builtin_scene(name)
    yaws = {round(o.pose.yaw_rad % (math.pi / 2), 3) for o in scene.objects}
    assert len(yaws) >= 2
    for o in scene.objects:
        length, width, height = o.size.length_m, o.size.width_m, o.size.height_m
        if o.kind is Kind.PEN:
            assert 0.13 <= length <= 0.15 and 0.009 <= width == height <= 0.011
        elif o.kind is Kind.BOOK:
            assert 0.0025 <= height <= 0.024 and 0.2 <= length <= 0.27
        elif o.kind is Kind.PAPER:
            assert 60 <= o.gsm <= 120
        elif o.kind is Kind.RULER:
            assert 0.15 <= length <= 0.30 and height == pytest.approx(0.002)
        elif o.kind is Kind.TRIANGLE_RULER:
            assert o.angle_deg in (30.0, 45.0) and 0.15 <= length <= 0.20


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_objects_on_a_sheet_lie_wholly_on_it(name):
    scene = builtin_scene(name)
    for o in scene.objects:
        if o.support != TABLE:
            below = scene.get(o.support)
            assert below.kind in (Kind.PAPER, Kind.BOOK)
            assert below.support == TABLE
            assert contains_polygon(below.footprint, o.footprint), (o.id, below.id)


def test_demo_exercises_many_primitives():
    scene = builtin_scene("demo")
    kinds = Counter(o.kind for o in scene.objects)
    assert kinds[Kind.BOOK] == 2 and 1 <= kinds[Kind.PAPER] <= 2 and kinds[Kind.PEN] == 2

    def on(kind, support_kind):
        return [o for o in scene.objects if o.kind is kind and o.support != TABLE
                and scene.get(o.support).kind is support_kind]
    assert on(Kind.ERASER, Kind.BOOK)
    assert on(Kind.RULER, Kind.BOOK)
    assert on(Kind.RULER, Kind.PAPER)
    assert any(o.kind is Kind.TRIANGLE_RULER and o.support == TABLE for o in scene.objects)
    assert ("pen1", "pen2") in _near_pairs(scene)


def test_unknown_builtin_names_the_valid_ones():
    with pytest.raises(SceneError) as info:
        builtin_scene("C999")
    err = info.value
    assert err.field == "scene"
    assert "'C999'" in str(err) and "valid:" in str(err)
    assert "C211" in str(err) and "demo" in str(err) and "desk-tamp scenes" in str(err)
