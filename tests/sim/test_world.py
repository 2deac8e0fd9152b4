"""Building the desk world: fixtures, masses, frictions, the books' gaps, the cup."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pybullet
import pytest

from desk_tamp.geometry import right_triangle
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.io import scene_from_dict, scene_to_dict
from desk_tamp.scene.model import CUP_WALL_M, Kind
from desk_tamp.sim.book import (
    GAP_RANGE_M,
    book_geometry,
    collision_profile_yz_m,
    hinge_stiffness_nm_rad,
)
from desk_tamp.sim.compound import PrimitiveShape, collision_shape_count, create_compound_body
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.holder import holder_shapes
from desk_tamp.sim.materials import MATERIAL_OF_KIND, TABLE_MATERIAL
from desk_tamp.sim.objects import TRIANGLE_STRIP_WIDTH_M, edge_strips
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import FLOOR_DROP_M, build_world


def _build(name: str = "demo", *, seed: int = 0, friction_scale: float = 1.0):
    sim = Simulation(connect(), SimConfig(object_friction_scale=friction_scale))
    return build_world(builtin_scene(name), sim=sim, seed=seed)


def _mass_kg(bc, body: int) -> float:
    total = bc.getDynamicsInfo(body, -1)[0]
    return total + sum(bc.getDynamicsInfo(body, j)[0] for j in range(bc.getNumJoints(body)))


def test_every_object_is_built_with_a_physical_mass():
    world = _build("demo")
    bc = world.sim.bc
    masses = {oid: _mass_kg(bc, so.body_id) for oid, so in world.objects.items()}
    assert masses["pen1"] == pytest.approx(0.0099, abs=0.001)          # ~10 g ballpoint
    assert 0.015 < masses["eraser1"] < 0.025                            # PVC, 60x22x11 mm
    assert masses["ruler1"] == pytest.approx(1190 * 0.2 * 0.03 * 0.002)  # acrylic
    assert masses["paper1"] == pytest.approx(0.080 * 0.297 * 0.21)      # 80 GSM A4: 5 g
    assert 0.10 < masses["book1"] < 0.21                                # A5, 700 kg/m³
    world.sim.close()


def test_frictions_follow_the_materials_and_the_scale():
    world = _build("demo")
    bc = world.sim.bc
    assert bc.getDynamicsInfo(world.table_body, -1)[1] == pytest.approx(
        TABLE_MATERIAL.lateral_friction)
    eraser = bc.getDynamicsInfo(world.objects["eraser1"].body_id, -1)[1]
    assert eraser == pytest.approx(MATERIAL_OF_KIND[Kind.ERASER].lateral_friction)
    world.sim.close()
    frictionless = _build("demo", friction_scale=0.0)
    bc = frictionless.sim.bc
    for so in frictionless.objects.values():
        for link in so.link_indices:
            assert bc.getDynamicsInfo(so.body_id, link)[1] == 0.0
    frictionless.sim.close()


def test_book_gaps_are_seeded_and_in_range():
    a, b, c = (_build("demo", seed=s) for s in (1, 1, 2))
    assert dict(a.book_gaps_m) == dict(b.book_gaps_m)
    assert dict(a.book_gaps_m) != dict(c.book_gaps_m)
    for world in (a, b, c):
        for gap in world.book_gaps_m.values():
            assert GAP_RANGE_M[0] <= gap <= GAP_RANGE_M[1]
        world.sim.close()


def _up_ray_z(bc, body: int, book, offset_y_m: float) -> float | None:
    """Height (m) where a ray up from just above the table, ``offset_y_m`` across the book
    (its +y), first meets the book; None if it misses."""
    c, s = math.cos(book.pose.yaw_rad), math.sin(book.pose.yaw_rad)
    x, y = book.pose.x_m - s * offset_y_m, book.pose.y_m + c * offset_y_m
    hit = bc.rayTest([x, y, 0.0004], [x, y, 0.05])[0]
    return hit[3][2] if hit[0] == body else None


@pytest.mark.parametrize("spine", ["+y", "-y"])
def test_book_spine_stands_off_the_table_on_its_side_only(spine):
    scene = builtin_scene("C221")
    book = next(o for o in scene.objects if o.kind is Kind.BOOK)
    raw = scene_to_dict(scene)
    for o in raw["objects"]:
        if o["id"] == book.id:
            o["spine"] = spine
    scene = scene_from_dict(raw)
    book = scene.get(book.id)
    world = build_world(scene, sim=Simulation(connect(), SimConfig()), seed=3)
    bc = world.sim.bc
    body = world.objects[book.id].body_id
    gap = world.book_gaps_m[book.id]
    assert world.book_spines[book.id] == spine
    assert read_state(world).scene.get(book.id).spine == spine  # ground truth sees it
    sign = 1.0 if spine == "+y" else -1.0
    geo = book_geometry(book, gap)
    half = book.size.width_m / 2.0
    # Just inside the spine's bottom edge the underside is at the gap height, and it
    # falls toward the table over the spine band; the fore-edge lies on the table.
    edge_y = geo.bottom_edge_yz_m[0]
    assert _up_ray_z(bc, body, book, sign * (edge_y - 0.0005)) == pytest.approx(gap, abs=4e-4)
    mid_band = _up_ray_z(bc, body, book, sign * (half - geo.band_m / 2.0))
    assert 0.2 * gap < mid_band < 0.8 * gap
    fore = _up_ray_z(bc, body, book, -sign * (half - 0.005))
    assert fore == pytest.approx(0.0004, abs=1e-4)  # the ray starts inside: on the table
    # It rests on the table with its body and the spine band's inner edge only.
    for contact in bc.getContactPoints(body, world.table_body):
        c, s = math.cos(book.pose.yaw_rad), math.sin(book.pose.yaw_rad)
        dx, dy = contact[6][0] - book.pose.x_m, contact[6][1] - book.pose.y_m
        assert sign * (-s * dx + c * dy) <= half - geo.band_m + 1e-3
    world.sim.close()


def test_book_spine_hinge_is_the_books_bending_stiffness():
    world = _build("C221", seed=3)
    bc = world.sim.bc
    scene = builtin_scene("C221")
    for oid, so in world.objects.items():
        if so.kind is not Kind.BOOK:
            continue
        book = scene.get(oid)
        assert bc.getNumJoints(so.body_id) == 1
        assert abs(bc.getJointState(so.body_id, 0)[0]) < 1e-3  # lies flat after settling
        k = hinge_stiffness_nm_rad(book, book_geometry(book, world.book_gaps_m[oid]))
        # Covers of card and ~100 leaves per 10 mm: 0.1-10 N m/rad over a ~17 mm band.
        assert 0.1 < k < 10.0
        mass = bc.getDynamicsInfo(so.body_id, -1)[0] + bc.getDynamicsInfo(so.body_id, 0)[0]
        volume = book.size.length_m * book.size.width_m * book.size.height_m
        assert 0.8 * 700.0 * volume < mass < 1.05 * 700.0 * volume
    world.sim.close()


def test_table_top_covers_exactly_the_outline_and_the_floor_lies_below():
    world = _build("C211")
    bc = world.sim.bc
    inside = bc.rayTest([0.79, 0.44, 0.5], [0.79, 0.44, -1.0])[0]
    assert inside[0] == world.table_body and inside[3][2] == pytest.approx(0.0, abs=1e-6)
    outside = bc.rayTest([0.81, 0.0, 0.5], [0.81, 0.0, -1.0])[0]
    assert outside[0] == world.floor_body
    assert outside[3][2] == pytest.approx(-FLOOR_DROP_M, abs=1e-6)
    world.sim.close()


def test_pen_holder_is_a_hollow_cup():
    world = _build("C211")
    bc = world.sim.bc
    holder = builtin_scene("C211").holder
    # Down the axis: the cup's floor, 3 mm above the table, not a solid top.
    hit = bc.rayTest([holder.x_m, holder.y_m, 0.5], [holder.x_m, holder.y_m, -0.1])[0]
    assert hit[0] == world.holder_body and hit[3][2] == pytest.approx(0.003, abs=1e-4)
    # Sideways at half height: the wall, within 3 mm inside the outer radius.
    z = holder.height_m / 2.0
    hit = bc.rayTest([holder.x_m + 0.2, holder.y_m, z], [holder.x_m, holder.y_m, z])[0]
    assert hit[0] == world.holder_body
    assert holder.radius_m - 0.0005 <= hit[3][0] - holder.x_m <= holder.radius_m + 0.0005
    world.sim.close()


def test_pen_holder_wall_is_closed_all_round_and_at_every_height():
    world = _build("C211")
    bc = world.sim.bc
    holder = builtin_scene("C211").holder
    inner = holder.radius_m - CUP_WALL_M
    for z in (0.01, 0.03, 0.05, 0.07, holder.height_m - 0.005):
        for k in range(72):
            a = 2.0 * math.pi * k / 72
            d = np.array([math.cos(a), math.sin(a)])
            start = [holder.x_m, holder.y_m, z]
            end = [holder.x_m + 0.2 * d[0], holder.y_m + 0.2 * d[1], z]
            hit = bc.rayTest(start, end)[0]
            assert hit[0] == world.holder_body, f"no wall at {math.degrees(a):.0f}°, z {z} m"
            r = math.hypot(hit[3][0] - holder.x_m, hit[3][1] - holder.y_m)
            assert inner - 0.0005 <= r <= inner + 0.0005
    world.sim.close()


def test_every_compound_body_holds_every_shape_it_was_built_with():
    world = _build("demo")
    bc = world.sim.bc
    assert collision_shape_count(bc, world.holder_body) == len(holder_shapes(world.scene.holder))
    for so in world.objects.values():
        obj = world.scene.get(so.id)
        strips = len(edge_strips(np.asarray(right_triangle(obj.size.length_m, obj.size.width_m)),
                                 width_m=TRIANGLE_STRIP_WIDTH_M))
        expected = {Kind.BOOK: 2, Kind.PAPER: len(so.link_indices),
                    Kind.TRIANGLE_RULER: 1 + strips}.get(obj.kind, 1)
        assert collision_shape_count(bc, so.body_id) == expected, so.id
    world.sim.close()


def test_a_compound_body_of_more_than_sixteen_shapes_keeps_them_all():
    bc = connect()
    shapes = [PrimitiveShape(pybullet.GEOM_BOX, (0.02 * i, 0.0, 0.0),
                             half_extents_m=(0.005, 0.005, 0.005)) for i in range(40)]
    body = create_compound_body(bc, shapes, base_position_m=(0.0, 0.0, 1.0))
    assert collision_shape_count(bc, body) == 40
    for i in (0, 15, 16, 39):  # the last box of the base, the first of a link, the last
        hit = bc.rayTest([0.02 * i, 0.0, 2.0], [0.02 * i, 0.0, 0.0])[0]
        assert hit[0] == body and hit[3][2] == pytest.approx(1.005, abs=1e-4)
    bc.disconnect()


def test_objects_rest_still_after_the_build():
    world = _build("demo")
    bc = world.sim.bc
    for so in world.objects.values():
        v, w = bc.getBaseVelocity(so.body_id)
        assert np.linalg.norm(v) < 2e-3 and np.linalg.norm(w) < 0.05
    assert bc.getNumBodies() == 3 + len(world.objects)
    world.sim.close()


def test_objects_keep_pybullet_contact_with_their_supports():
    world = _build("C331")
    bc = world.sim.bc
    ruler, book = world.objects["ruler1"].body_id, world.objects["book1"].body_id
    assert bc.getContactPoints(ruler, book)
    assert not bc.getContactPoints(ruler, world.table_body)
    assert bc.getCollisionShapeData(ruler, -1)[0][2] == pybullet.GEOM_BOX
    world.sim.close()


@pytest.mark.parametrize("angle_deg", [30, 45])
def test_a_sliding_triangle_ruler_stays_on_the_table(angle_deg):
    """Driven across the table at 0.3 m/s for 1 s, a 2 mm triangle keeps its height."""
    scene = builtin_scene("C211")
    objects = [{"id": "tri1", "kind": "triangle_ruler", "angle_deg": angle_deg,
                "pose": {"x_m": 0.5, "y_m": -0.15, "yaw_rad": 0.3},
                "size": {"length_m": 0.15, "height_m": 0.002}}]
    from desk_tamp.scene.io import scene_from_dict, scene_to_dict
    data = scene_to_dict(scene)
    data["objects"] = objects
    sim = Simulation(connect(), SimConfig())
    world = build_world(scene_from_dict(data), sim=sim, seed=0)
    bc = sim.bc
    body = world.objects["tri1"].body_id
    z0 = bc.getBasePositionAndOrientation(body)[0][2]
    lowest = z0
    for _ in range(240):
        v, w = bc.getBaseVelocity(body)
        bc.resetBaseVelocity(body, [0.0, 0.3, v[2]], w)
        sim.step()
        lowest = min(lowest, bc.getBasePositionAndOrientation(body)[0][2])
    assert z0 == pytest.approx(0.001, abs=2e-4)
    assert lowest > z0 - 3e-4
    sim.close()



@pytest.mark.parametrize("thickness_m", [0.0065, 0.009, 0.012, 0.024])
@pytest.mark.parametrize("gap_m", GAP_RANGE_M)
def test_book_top_cover_is_flat_out_to_the_spine_edge(thickness_m, gap_m):
    """What a ruler pushed over the spine meets: the top cover reaches the footprint's outer
    edge at full height (a square shoulder), and the spine's collision solid runs on under
    the body's top, below it, so that no edge of it lies across the cover at the seam."""
    book = builtin_scene("C331").get("book1")
    book = replace(book, size=replace(book.size, height_m=thickness_m))
    geo = book_geometry(book, gap_m)
    half, y_in = book.size.width_m / 2.0, book.size.width_m / 2.0 - geo.band_m
    profile = np.array(geo.profile_yz_m)
    assert profile[-2] == pytest.approx([half, geo.spine_top_m])  # the shoulder
    assert profile[:, 0].max() == pytest.approx(half)  # nothing bulges past the footprint
    collision = collision_profile_yz_m(profile)
    if geo.spine_top_m > thickness_m + 1e-3:
        return  # a spine rising over the body meets it at a step anyway
    inner = collision[-1]
    assert inner[0] < y_in - 0.005 and thickness_m - 1e-3 < inner[1] < thickness_m - 2e-4
