"""Random desks: valid for every N from 1 to 200, deterministic per seed, a realistic mix;
the coverage desks (variety) and the dense desks round the arm."""

from __future__ import annotations

import math
from collections import Counter
from functools import cache

import numpy as np
import pytest

from desk_tamp.errors import SceneError
from desk_tamp.geometry import contains_polygon, foot_on_segment, polygon_distance
from desk_tamp.scene import TABLE, Category, Kind, Scene, scene_from_dict, scene_to_dict
from desk_tamp.scene.model import HOLDER
from desk_tamp.scene.random_desk import MAX_RULERS, MAX_SHEETS, random_desk

SIZES = (1, 5, 10, 20, 40, 80)
SEEDS = (0, 1, 2)


@cache
def _desk(n: int, seed: int) -> Scene:
    """A random desk, built once per test session (scenes are immutable)."""
    return random_desk(n, seed=seed)


def _near_share(scene: Scene) -> float:
    """Share of objects with a neighbour on the same support closer than 0.04 m."""
    near: set[str] = set()
    objs = scene.objects
    for i, a in enumerate(objs):
        for b in objs[i + 1:]:
            if a.support == b.support and polygon_distance(a.footprint, b.footprint) < 0.04:
                near |= {a.id, b.id}
    return len(near) / len(objs)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("seed", SEEDS)
def test_random_desk_loads_with_exactly_n_objects(n, seed):
    scene = _desk(n, seed)
    assert len(scene.objects) == n
    assert len({o.id.lower() for o in scene.objects}) == n
    assert scene_from_dict(scene_to_dict(scene)) == scene
    for o in scene.objects:
        if o.support != TABLE:  # items on a sheet lie wholly on it; sheets lie on the table
            below = scene.get(o.support)
            assert below.kind in (Kind.PAPER, Kind.BOOK) and below.support == TABLE
            assert o.category is not Category.DEFORMABLE
            assert contains_polygon(below.footprint, o.footprint)


@pytest.mark.parametrize("n", [1, 5, 20, 80])
def test_same_seed_same_desk(n):
    assert scene_to_dict(random_desk(n, seed=1)) == scene_to_dict(_desk(n, 1))


def test_different_seeds_differ():
    desks = {repr(scene_to_dict(random_desk(10, seed=s))["objects"]) for s in range(5)}
    assert len(desks) == 5


def test_mix_is_mostly_small_items_with_capped_sheets_and_rulers():
    for n in (20, 40, 80):
        for seed in SEEDS:
            cats = Counter(o.category for o in _desk(n, seed).objects)
            assert cats[Category.DEFORMABLE] <= MAX_SHEETS
            assert cats[Category.RIGID] <= MAX_RULERS
            assert cats[Category.SMALL] >= n // 2
    cats = Counter(o.category for s in range(10) for o in random_desk(12, seed=s).objects)
    assert 0.5 <= cats[Category.SMALL] / 120 <= 0.75
    assert cats[Category.RIGID] >= 10 and cats[Category.DEFORMABLE] >= 20


def test_clutter_is_modest_on_ordinary_desks():
    shares = [_near_share(random_desk(n, seed=s)) for n in (5, 10, 15) for s in range(8)]
    mean = sum(shares) / len(shares)
    assert 0.05 <= mean <= 0.45


def test_busy_desks_use_a_wider_table_within_reach():
    small, big = _desk(10, 0), _desk(80, 0)
    assert small.table.outline_m[:, 1].max() == pytest.approx(0.45)
    assert big.table.outline_m[:, 1].max() > 0.45


def test_custom_table_outline():
    outline = [[0.25, -0.3], [0.7, -0.3], [0.7, 0.3], [0.25, 0.3]]
    scene = random_desk(6, seed=3, table_outline_m=outline)
    assert len(scene.objects) == 6
    assert sorted(map(tuple, scene.table.outline_m.tolist())) == sorted(map(tuple, outline))


@pytest.mark.parametrize("outline", [[[0.3, 0.0], [0.6, 0.0]],
                                     [[0.3, 0.0], [0.6, 0.0], [0.3, 0.3], [0.6, 0.3]],
                                     "table"])
def test_bad_table_outline(outline):
    with pytest.raises(SceneError) as info:
        random_desk(3, seed=0, table_outline_m=outline)
    assert info.value.field == "table_outline_m"


def test_too_many_objects_for_a_small_table():
    tiny = [[0.3, -0.15], [0.6, -0.15], [0.6, 0.15], [0.3, 0.15]]
    with pytest.raises(SceneError) as info:
        random_desk(80, seed=0, table_outline_m=tiny)
    assert info.value.field == "n_objects" and "do not fit" in str(info.value)


@pytest.mark.parametrize("n", [0, 201, -3, 2.5, "5", True, None])
def test_bad_n_objects(n):
    with pytest.raises(SceneError) as info:
        random_desk(n, seed=0)
    assert info.value.field == "n_objects" and "valid: 1 to 200" in str(info.value)


@pytest.mark.parametrize("seed", [-1, 1.5, None])
def test_bad_seed(seed):
    with pytest.raises(SceneError) as info:
        random_desk(3, seed=seed)
    assert info.value.field == "seed"


def test_the_original_seeds_give_the_original_desks():
    # Fingerprints of desks from before the coverage features (variety, dense desks):
    # the shared sampler must draw exactly as it did.
    fingerprints = {(5, 0): (0.3589, 0.0538), (20, 1): (0.5161, -0.2566),
                    (80, 2): (0.3228, -0.3381)}
    for (n, seed), xy in fingerprints.items():
        scene = _desk(n, seed)
        first = scene.objects[0]
        assert (round(first.pose.x_m, 4), round(first.pose.y_m, 4)) == xy


@cache
def _varied(seed: int) -> Scene:
    return random_desk(4 + seed % 17, seed=seed, variety=True)


def test_variety_desks_have_what_coverage_needs():
    scenes = [_varied(s) for s in range(30)]
    shapes = {len(s.table.outline_m) for s in scenes}
    turned = {round(math.degrees(s.table.axis_yaw_rad)) % 90 for s in scenes}
    assert shapes >= {4, 5, 6} and len(turned) > 3  # rotated and non-rectangular tops
    levels = [len(s.supports_chain(o.id)) for s in scenes for o in s.objects]
    assert max(levels) == 3  # stacks three high: book, sheet, item (or three sheets)
    sheet_on_sheet = [o for s in scenes for o in s.objects if o.category is Category.DEFORMABLE
                      and o.support not in (TABLE, HOLDER)]
    assert {o.kind for o in sheet_on_sheet} == {Kind.PAPER, Kind.BOOK}
    assert any(o.support == HOLDER for s in scenes for o in s.objects)
    assert any(o.kind is Kind.PAPER and o.size.length_m > 0.4 for s in scenes for o in s.objects)

    def near(s: Scene, shape) -> int:
        return sum(polygon_distance(o.footprint, shape) < 0.02 for o in s.objects
                   if o.support == TABLE)

    assert sum(near(s, s.holder.footprint) for s in scenes) >= 5
    edges = sum(1 for s in scenes for o in s.objects if o.support == TABLE
                and min(_edge_distance(s, v) for v in o.footprint) < 0.02)
    assert edges >= 10


def _edge_distance(scene: Scene, point) -> float:
    outline = scene.table.outline_m
    return min(float(np.hypot(*(point - foot_on_segment(point, outline[k],
                                                        outline[(k + 1) % len(outline)]))))
               for k in range(len(outline)))


def test_variety_desks_are_deterministic_and_valid():
    a = random_desk(12, seed=7, variety=True)
    assert scene_to_dict(a) == scene_to_dict(random_desk(12, seed=7, variety=True))
    assert scene_from_dict(scene_to_dict(a)) == a
    assert scene_to_dict(a) != scene_to_dict(random_desk(12, seed=7))


@pytest.mark.slow
def test_dense_desks_of_200_objects_surround_the_arm_within_reach():
    scene = random_desk(200, seed=0)
    assert len(scene.objects) == 200
    outline = scene.table.outline_m
    assert len(outline) == 8 and outline[:, 0].min() < 0.0  # the table goes round the arm
    assert all(np.hypot(o.pose.x_m, o.pose.y_m) <= 0.85 for o in scene.objects)
