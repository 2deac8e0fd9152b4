"""Building the desk world: fixtures, masses, frictions, the books' gaps, the cup."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from desk_tamp.geometry import right_triangle
from desk_tamp.scene.builtin import builtin_scene
from desk_tamp.scene.model import Kind
from desk_tamp.sim.book import GAP_RANGE_M, MIN_COVER_M
from desk_tamp.sim.compound import PrimitiveShape, collision_shape_count, create_compound_body
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.holder import WALL_THICKNESS_M, holder_shapes
from desk_tamp.sim.materials import MATERIAL_OF_KIND, TABLE_MATERIAL
from desk_tamp.sim.objects import TRIANGLE_STRIP_WIDTH_M, edge_strips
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
    scene = builtin_scene("demo")
    a, b, c = (_build("demo", seed=s) for s in (1, 1, 2))
    assert dict(a.book_gaps_m) == dict(b.book_gaps_m)
    assert dict(a.book_gaps_m) != dict(c.book_gaps_m)
    for world in (a, b, c):
        for oid, gap in world.book_gaps_m.items():
            assert GAP_RANGE_M[0] <= gap <= GAP_RANGE_M[1]
            assert gap <= scene.get(oid).size.height_m - MIN_COVER_M + 1e-12
        world.sim.close()


def test_book_underside_is_raised_along_both_long_edges():
    world = _build("C221", seed=3)
    bc = world.sim.bc
    book = builtin_scene("C221").get("book1")
    body = world.objects["book1"].body_id
    gap = world.book_gaps_m["book1"]
    c, s = math.cos(book.pose.yaw_rad), math.sin(book.pose.yaw_rad)
    for side in (-1.0, 1.0):
        # A ray up from the table, 5 mm inside each long edge, first hits the book at the gap.
        off = side * (book.size.width_m / 2.0 - 0.005)
        x, y = book.pose.x_m - s * off, book.pose.y_m + c * off
        hit = bc.rayTest([x, y, 0.0005], [x, y, 0.05])[0]
        assert hit[0] == body
        assert hit[3][2] == pytest.approx(gap, abs=3e-4)
    # It rests on the table only between the raised bands.
    contacts = bc.getContactPoints(body, world.table_body)
    assert contacts
    for contact in contacts:
        dx, dy = contact[6][0] - book.pose.x_m, contact[6][1] - book.pose.y_m
        assert abs(-s * dx + c * dy) <= book.size.width_m / 2.0 - 0.015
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
    inner = holder.radius_m - WALL_THICKNESS_M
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
        expected = {Kind.BOOK: 3, Kind.PAPER: len(so.link_indices),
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
