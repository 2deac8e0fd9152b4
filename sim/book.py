"""Books as rigid bodies with a rounded spine whose bottom edge stands off the support.

The paper's books are old: "the spine angle of these old books created a gap of 5 ± 2 mm
between the spine and the table" (Fig. "Book initial state" (a)). We model the spine side
only: the long edge named by the scene's ``spine`` field (``"+y"`` or ``"-y"`` of the
book's frame; an unknown spine is built at :data:`DEFAULT_SPINE`). Its cross-section,
in the book's (y, z) plane with z up from the support:

- the body of the book: a box of the book's thickness from the fore-edge to
  :data:`SPINE_BAND_M` short of the spine edge;
- the spine: over the last :data:`SPINE_BAND_M` the back cover rises in a straight line
  from the support to the spine's bottom edge at the gap height ``gap_m``, and the
  spine's outer face is a circular arc from there, meeting the rising cover
  tangentially, round to the book's outer edge (its tangent vertical there); from there
  the face goes straight up to the top cover, which it meets at a square shoulder at the
  outer edge (one convex solid). The arc's radius is half the spine's height above the
  gap (the face is the lower half of a round spine of that height). The square top edge
  is the bookbinder's shoulder: backing flares the spine's folds into a ridge along each
  joint against which the cover board sits, so the top board is flat out to the joint.
  It is also where a ruler pushed over the book's edge meets the spine: with the arc
  continued round to the top (tangent horizontal there) the flat top ended 1.3-2.9 mm
  short of the outer edge that the planner's footprint (and Algorithm 1's overhang,
  :mod:`desk_tamp.primitives.push_grasp_poses`) measures from, and a ruler tipped over that
  edge slid down the rounded face instead of leaning on the edge (C331).
  A book thinner than :data:`MIN_SPINE_THICKNESS_M` above its gap keeps that much: the
  spine of a thin booklet is lifted whole, its top rising over the band.

The gap is drawn per book from the world's seeded rng, uniform in :data:`GAP_RANGE_M`.
Mass is the material's density times the solid's volume.

The book bends where a pry acts on it: the spine solid is a link on a hinge along the
book's length at the inner side of the band, mid-height, whose elastic torque is the
book's bending stiffness EI (covers plus pages, :func:`bending_stiffness_nm2`) over the
band's width. A 12 mm book lifted at its spine by half its weight bends there by ~2°;
squeezed by the fingers (~3 N at the band), a 2.5 mm booklet bends by ~6°.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet
from numpy.typing import NDArray
from pybullet_utils.bullet_client import BulletClient

from desk_tamp.scene.model import Kind, SceneObject
from desk_tamp.sim.materials import apply_friction, material_of
from desk_tamp.viz.colours import COLOUR_OF_KIND

GAP_RANGE_M = (0.003, 0.007)
"""Gap under a book's spine edge (the paper: 5 ± 2 mm), drawn uniformly."""
SPINE_BAND_M = 0.0175
"""Width over which the back cover rises to the spine's bottom edge (m): a rounded
spine's shoulder and the cover's joint, 15-20 mm on a hardcover (estimate)."""
MIN_SPINE_THICKNESS_M = 0.0025
"""Thinnest spine above its gap (m): the thinnest book of the paper's study, 2.5 mm."""
DEFAULT_SPINE = "+y"
"""Where the simulator builds the spine of a book whose scene spine is unknown."""
ARC_POINTS = 7
"""Points on the spine's arc (bottom edge to outer edge) in the collision hull."""
HULL_MARGIN_M = 0.001
"""Bullet's collision margin of a convex hull created by pybullet (measured: 1.0 mm; it
cannot be changed on a link with ``changeDynamics``)."""
SEAM_RUN_M = 0.008
"""How far the spine's collision solid runs on under the body's top cover (m) ...
A book's cover is continuous across the joint; our two solids meet there. A hull ending
at the seam (its top corner rounded by the margin) put an edge across the cover: a ruler
pushed over the book met it with a contact impulse (0.1 N, more than its weight), turned
2-7° and was flung farther (C331, seeds 1-4). Here no edge of the hull lies at the top."""
SEAM_DROP_M = 0.0005
"""... sinking below it this much over that run (m, a 3.6° incline): the hull's inner
corner stays below the top by more than a sliding object's contact penetration (< 0.1 mm),
and the hull's top meets the body's at the seam at a 3.6° kink. The overlap carries no
mass (the spine's mass and inertia are the profile's) and the two links do not collide."""
PAGE_THICKNESS_M = 1.0e-4
"""One leaf of 80 g/m² office paper at 800 kg/m³ (``paper_thickness_m(80)``)."""
PAPER_MODULUS_PA = 4.0e9
"""Young's modulus of office paper, 3-5 GPa (Niskanen, *Paper Physics*, 2008)."""
COVER_THICKNESS_M = 3.5e-4
"""A cover of 300 g/m² card stock (~0.35 mm; paperback covers are 250-350 g/m²)."""
COVER_MODULUS_PA = 4.0e9
"""Young's modulus of the cover card: that of paper (same fibre network)."""
HINGE_RANGE_RAD = (-0.05, 0.6)
"""How far the spine may bend down (into a support) and up (rad): a book's spine bends
open by tens of degrees before it creases; the small negative bound lets it lie flat."""
HINGE_HOLD_NM = 0.002
"""The hinge motor's force floor (N m): a hundredth of a stiff book's spring torque at a
degree, so the hinge does not chatter about flat; it acts as a little static friction."""
HINGE_POSITION_GAIN = 0.2
"""The hinge motor's position gain (fraction of the error corrected per step)."""


@dataclass(frozen=True)
class BookGeometry:
    """A book's cross-section on its spine side (m, book frame, z up from the support).

    ``spine_sign`` is +1 for a spine at +y, -1 at -y; ``band_m`` the spine band's width;
    ``gap_m`` the height of the spine's bottom edge; ``spine_top_m`` the top of the spine
    (the book's thickness, or more for a thin book); ``profile_yz_m`` the spine solid's
    convex cross-section for a spine at +y, counter-clockwise, y from the band's inner side.
    """

    spine_sign: float
    band_m: float
    gap_m: float
    spine_top_m: float
    profile_yz_m: tuple[tuple[float, float], ...]

    @property
    def bottom_edge_yz_m(self) -> tuple[float, float]:
        """The spine's bottom edge (y, z) for a spine at +y (m): where the arc meets the cover."""
        return self.profile_yz_m[1]


def draw_gap_m(obj: SceneObject, rng: np.random.Generator) -> float:
    """One book's spine gap (m): uniform in GAP_RANGE_M (one draw per book, scene order)."""
    del obj
    return float(rng.uniform(*GAP_RANGE_M))


def spine_sign(spine: str | None) -> float:
    """+1.0 for a spine at the book's +y edge, -1.0 at -y (unknown: DEFAULT_SPINE)."""
    return 1.0 if (spine or DEFAULT_SPINE) == "+y" else -1.0


def book_geometry(obj: SceneObject, gap_m: float) -> BookGeometry:
    """The spine's cross-section of ``obj`` with the given gap (module docstring)."""
    s = obj.size
    band = min(SPINE_BAND_M, s.width_m / 4.0)
    gap = max(0.0, gap_m)
    top = max(s.height_m, gap + MIN_SPINE_THICKNESS_M)
    y_in, y_out = s.width_m / 2.0 - band, s.width_m / 2.0
    # Arc: from the bottom edge (tangent to the rising cover, angle delta above the
    # horizontal) round to the outer edge (tangent vertical), then straight up to the
    # square shoulder at the top. Radius rho: that of a round spine spanning the height
    # top - gap = rho * (1 + cos(delta)); delta from the cover's slope
    # gap / (y_bottom - y_in), with y_bottom = y_out - rho * (1 - sin(delta)).
    delta = 0.0
    for _ in range(50):
        rho = (top - gap) / (1.0 + math.cos(delta))
        y_bottom = y_out - rho * (1.0 - math.sin(delta))
        delta = math.atan2(gap, max(1e-6, y_bottom - y_in))
    rho = (top - gap) / (1.0 + math.cos(delta))
    centre = (y_out - rho, top - rho)
    start = -math.pi / 2.0 + delta
    arc = [(centre[0] + rho * math.cos(a), centre[1] + rho * math.sin(a))
           for a in np.linspace(start, 0.0, ARC_POINTS)]
    profile = ((y_in, 0.0), *arc, (y_out, top), (y_in, s.height_m))
    return BookGeometry(spine_sign=spine_sign(obj.spine), band_m=band, gap_m=gap,
                        spine_top_m=top, profile_yz_m=tuple((float(y), float(z))
                                                            for y, z in profile))


def _polygon_area_centroid(points: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """Area (m²) and centroid of a simple counter-clockwise polygon."""
    x, y = points[:, 0], points[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * float(cross.sum())
    cx = float(((x + xn) * cross).sum()) / (6.0 * area)
    cy = float(((y + yn) * cross).sum()) / (6.0 * area)
    return area, np.array([cx, cy])


def bending_stiffness_nm2(obj: SceneObject) -> float:
    """Bending stiffness EI (N m²) of the book about an axis along its spine.

    Two covers of :data:`COVER_THICKNESS_M` board and the pages between them, each sheet
    :data:`PAGE_THICKNESS_M` thick; the sheets slide on one another, so their stiffnesses
    add (``n E t³ / 12`` per metre of spine, not ``E (n t)³ / 12``).
    """
    length = obj.size.length_m
    pages = max(0.0, obj.size.height_m - 2.0 * COVER_THICKNESS_M) / PAGE_THICKNESS_M
    covers = 2.0 * COVER_MODULUS_PA * COVER_THICKNESS_M ** 3
    return length / 12.0 * (covers + pages * PAPER_MODULUS_PA * PAGE_THICKNESS_M ** 3)


def hinge_stiffness_nm_rad(obj: SceneObject, geo: BookGeometry) -> float:
    """Stiffness of the spine's hinge (N m/rad): the book's EI bent over the spine band."""
    return bending_stiffness_nm2(obj) / geo.band_m


@dataclass(frozen=True)
class BuiltBook:
    """A book in pybullet: the body (base = the book's body, link 0 = its spine on the
    hinge joint 0), the object frame's origin in the base's centre-of-mass frame (m), the
    hinge's stiffness (N m/rad) and its geometry."""

    body_id: int
    origin_in_body_m: tuple[float, float, float]
    hinge_stiffness_nm_rad: float
    geometry: BookGeometry


class BookHinges:
    """Step hook: the spine hinges' elastic torques, as pybullet joint motors.

    An explicit spring on the light spine link is unstable at 240 Hz (omega dt > 2), so
    each hinge is a position motor aiming at the flat book whose force is capped at the
    spring's torque ``K |angle|`` plus :data:`HINGE_HOLD_NM`: the motor is stiff while
    the load is below that, and yields like the spring when it is above.
    """

    def __init__(self, bc: BulletClient, books: list[BuiltBook]) -> None:
        self._bc = bc
        self._books = list(books)

    def apply(self) -> None:
        """Set every hinge motor's force cap from its current angle."""
        for book in self._books:
            angle = self._bc.getJointState(book.body_id, 0)[0]
            self._bc.setJointMotorControl2(
                book.body_id, 0, pybullet.POSITION_CONTROL, targetPosition=0.0,
                targetVelocity=0.0, force=book.hinge_stiffness_nm_rad * abs(angle)
                + HINGE_HOLD_NM, positionGain=HINGE_POSITION_GAIN, velocityGain=1.0)


def build_book(bc: BulletClient, obj: SceneObject, *, position_m: tuple[float, float, float],
               orientation: tuple[float, float, float, float], gap_m: float,
               friction_scale: float) -> BuiltBook:
    """Create a book with its object frame (footprint centre, mid-height) at ``position_m``.

    ``orientation`` is the world quaternion (x, y, z, w); ``gap_m`` the height of the
    spine's bottom edge above the support. The base is the book's body (a box), link 0
    its spine (a convex hull) on a revolute hinge along the book's length at the band's
    inner side, mid-height; its motor is driven by :class:`BookHinges`.
    """
    if obj.kind is not Kind.BOOK:
        raise ValueError(f"{obj.id}: a {obj.kind} is not a book")
    s = obj.size
    geo = book_geometry(obj, gap_m)
    sign = geo.spine_sign
    h = s.height_m
    material = material_of(obj)
    # Object frame: footprint centre, z = 0 at mid-height; profile z is up from the support.
    body_w = s.width_m - geo.band_m
    body_y = -sign * geo.band_m / 2.0
    body_half = [s.length_m / 2.0, body_w / 2.0, h / 2.0]
    body_mass = material.density_kg_m3 * s.length_m * body_w * h
    profile = np.array(geo.profile_yz_m)
    spine_area, centroid = _polygon_area_centroid(profile)
    hinge_obj = np.array([0.0, sign * (s.width_m / 2.0 - geo.band_m), 0.0])
    # Bullet rounds a convex hull out by its collision margin; the hull is built that much
    # smaller so that the solid it collides as is the profile (corners rounded by it).
    inner = _shrunk(collision_profile_yz_m(profile), HULL_MARGIN_M)
    half_len = s.length_m / 2.0 - HULL_MARGIN_M
    vertices = [[x, sign * y - hinge_obj[1], z - h / 2.0]
                for x in (-half_len, half_len) for y, z in inner]
    spine_col = bc.createCollisionShape(pybullet.GEOM_MESH, vertices=vertices)
    # Seen as the solid it collides as (the profile itself): the shrunk hull would show a
    # 1 mm step and seam along the band, which a camera sees as a separate object.
    seen = [[x, sign * y - hinge_obj[1], z - h / 2.0]
            for x in (-s.length_m / 2.0, s.length_m / 2.0) for y, z in profile]
    spine_vis = bc.createVisualShape(pybullet.GEOM_MESH, vertices=seen,
                                     indices=_hull_indices(len(profile), mirrored=sign < 0),
                                     rgbaColor=COLOUR_OF_KIND[Kind.BOOK])
    body_col = bc.createCollisionShape(pybullet.GEOM_BOX, halfExtents=body_half)
    body_vis = bc.createVisualShape(pybullet.GEOM_BOX, halfExtents=body_half,
                                    rgbaColor=COLOUR_OF_KIND[Kind.BOOK])
    base_world, _ = bc.multiplyTransforms(position_m, orientation, (0.0, body_y, 0.0),
                                          (0.0, 0.0, 0.0, 1.0))
    spine_com = [0.0, sign * centroid[0] - hinge_obj[1], centroid[1] - h / 2.0]
    body = bc.createMultiBody(
        baseMass=body_mass,
        baseCollisionShapeIndex=body_col,
        baseVisualShapeIndex=body_vis,
        basePosition=base_world,
        baseOrientation=orientation,
        linkMasses=[material.density_kg_m3 * s.length_m * spine_area],
        linkCollisionShapeIndices=[spine_col],
        linkVisualShapeIndices=[spine_vis],
        linkPositions=[[0.0, hinge_obj[1] - body_y, 0.0]],
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]],
        linkInertialFramePositions=[spine_com],
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]],
        linkParentIndices=[0],
        linkJointTypes=[pybullet.JOINT_REVOLUTE],
        linkJointAxis=[[sign, 0.0, 0.0]],
    )
    bc.changeDynamics(body, 0, jointLowerLimit=HINGE_RANGE_RAD[0],
                      jointUpperLimit=HINGE_RANGE_RAD[1])
    for link in (-1, 0):
        apply_friction(bc, body, link, material, scale=friction_scale)
    return BuiltBook(body_id=body, origin_in_body_m=(0.0, float(-body_y), 0.0),
                     hinge_stiffness_nm_rad=hinge_stiffness_nm_rad(obj, geo), geometry=geo)


def collision_profile_yz_m(profile: NDArray[np.float64]) -> NDArray[np.float64]:
    """The spine's collision profile (m, as ``BookGeometry.profile_yz_m``): ``profile``
    with its top run on under the body's top cover (SEAM_RUN_M, sinking SEAM_DROP_M),
    where that keeps it convex: a spine whose top rises more than ~1 mm over the body's
    (a booklet's) already meets it at a step."""
    top_in, top_out = profile[-1], profile[-2]
    seam = np.array([top_in[0] - SEAM_RUN_M, top_in[1] - SEAM_DROP_M])
    a, b = top_in - top_out, seam - top_in
    if a[0] * b[1] - a[1] * b[0] <= 0.0:
        return profile
    return np.vstack([profile, seam])


def _shrunk(polygon: NDArray[np.float64], offset_m: float) -> NDArray[np.float64]:
    """A convex counter-clockwise polygon with every edge moved inward by ``offset_m``."""
    p = np.asarray(polygon, dtype=np.float64)
    d = np.roll(p, -1, axis=0) - p
    d /= np.linalg.norm(d, axis=1)[:, None]
    normals = np.column_stack([-d[:, 1], d[:, 0]])  # inward for CCW
    points = p + offset_m * normals
    out = []
    for k in range(len(p)):
        # Intersect edge k-1 (through points[k-1], direction d[k-1]) with edge k.
        a, da, b, db = points[k - 1], d[k - 1], points[k], d[k]
        denom = da[0] * db[1] - da[1] * db[0]
        if abs(denom) < 1e-12:
            out.append(b)
            continue
        t = ((b[0] - a[0]) * db[1] - (b[1] - a[1]) * db[0]) / denom
        out.append(a + t * da)
    return np.array(out)


def _hull_indices(n: int, *, mirrored: bool = False) -> list[int]:
    """Triangles of a prism over an n-gon (front face at vertices 0..n-1, back at n..2n-1),
    wound outward; ``mirrored`` when the n-gon was mirrored (a -y spine), which reverses
    its winding (the renderer culls faces wound inward: the spine would not be seen)."""
    tris: list[int] = []
    for k in range(1, n - 1):
        tris += [0, k + 1, k, n, n + k, n + k + 1]
    for k in range(n):
        j = (k + 1) % n
        tris += [k, j, n + j, k, n + j, n + k]
    if mirrored:
        tris = [v for t in range(0, len(tris), 3) for v in (tris[t], tris[t + 2], tris[t + 1])]
    return tris
