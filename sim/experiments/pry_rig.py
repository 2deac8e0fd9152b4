"""The pry test rig: one pry of the pry study's desk, traced phase by phase.

The desk is the pry study's (:func:`.primitives_bench.pry_scene`: the pried book on the
table, its spine toward a target book), perturbed by the seed as a study trial is. The
rig plans and refines the first action (the pry-and-stack) as a rollout does and
executes it in pybullet; a step hook samples, every :data:`SAMPLE_PERIOD_S` of
simulated time and read only:

- every finger link's contacts with the pried book, the table and the target: the total
  normal and friction force and their force-weighted point, in the pried book's
  cross-section (y outward toward the spine, z up from the table; m, N);
- the pried book's tilt about its spine axis (rad, spine up positive), the height of its
  spine's bottom edge above the table and the rise of its centre (m);
- the outer fingers' tips: how far inside the spine's bottom edge they reach (m,
  positive = under the book) and their height above the table (m).

Each sample is labelled with the trajectory segment (sketch step) it falls in, so the
trace reads as the primitive's phases: contact, close, pry, pull, release. Nothing here
moves a body; the result's verdict is the same action check a rollout makes.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from desk_tamp.execution.judge import check_action
from desk_tamp.refine.plan import HOME_Q_RAD
from desk_tamp.refine.tamp import TampStatus, plan_and_refine
from desk_tamp.robot.gripper import PADDED_GRIPPER
from desk_tamp.scene.io import scene_from_dict
from desk_tamp.scene.model import Scene
from desk_tamp.sim.book import book_geometry, spine_sign
from desk_tamp.sim.config import SimConfig
from desk_tamp.sim.executor import PybulletExecutor
from desk_tamp.sim.experiments.perturb import perturb_scene
from desk_tamp.sim.experiments.primitives_bench import pry_scene
from desk_tamp.sim.experiments.trial import Overrides
from desk_tamp.sim.readback import read_state
from desk_tamp.sim.robot import SimRobot
from desk_tamp.sim.simulation import Simulation, connect
from desk_tamp.sim.world import SimWorld, build_world

SAMPLE_PERIOD_S = 0.02
"""Simulated time between trace samples (s)."""
PRIED, TARGET = "book1", "book2"
"""The pry study desk's pried and target books."""


@dataclass(frozen=True)
class ContactForce:
    """One finger link's contact with one body, summed over its contact points.

    ``link`` is the robot link's name, ``other`` "book", "table" or "target";
    ``point_yz_m`` the force-weighted contact point in the pried book's cross-section;
    ``normal_n`` the total normal force (N); ``force_yz_n`` the total force on the finger
    (normal plus friction) in the cross-section (N); ``friction_n`` the friction's
    magnitude (N); ``mu`` the pair's friction coefficient (Bullet's product).
    """

    link: str
    other: str
    point_yz_m: tuple[float, float]
    normal_n: float
    force_yz_n: tuple[float, float]
    friction_n: float
    mu: float

    @property
    def sliding(self) -> bool:
        """True when the force lies on the friction cone's boundary (the contact slips)."""
        return self.friction_n >= 0.95 * self.mu * self.normal_n


@dataclass(frozen=True)
class RigSample:
    """The state at one sample time (see the module docstring for frames and units)."""

    t_s: float
    phase: str
    tilt_rad: float
    spine_edge_z_m: float
    rise_m: float
    book_xy_m: tuple[float, float]
    table_normal_n: float
    table_friction_n: float
    tip_depth_m: tuple[float, ...]
    tip_z_m: tuple[float, ...]
    pad_curl_rad: tuple[float, ...]
    bend_rad: tuple[float, ...]
    slide_m: tuple[float, ...]
    contacts: tuple[ContactForce, ...]
    outlines: tuple[tuple[str, tuple[tuple[float, float], ...]], ...] = ()


@dataclass(frozen=True)
class RigResult:
    """One rig run: what ran, the drawn gap, the trace, and how the action ended."""

    thickness_m: float
    angle_deg: float | None
    seed: int
    gap_m: float
    variant: str
    outer_fingers: tuple[str, ...]
    samples: tuple[RigSample, ...]
    problems: tuple[str, ...]
    wall_s: float
    resting_on: str | None = None


    @property
    def succeeded(self) -> bool:
        """True when every effect of the pry-and-stack held in physics."""
        return not self.problems

    @property
    def stacked(self) -> bool:
        """True when the pried book ends resting on the target (squareness aside)."""
        return self.resting_on == TARGET


def rig_scene(thickness_m: float, *, seed: int) -> Scene:
    """The pry study's desk for ``thickness_m`` (m), perturbed by ``seed`` as a trial is."""
    return perturb_scene(scene_from_dict(pry_scene(thickness_m)), seed=seed).scene


class _Tracer:
    """Step hook: samples the rig's state every SAMPLE_PERIOD_S (reads only)."""

    def __init__(self, world: SimWorld, robot: SimRobot, *, t0_s: float,
                 segments: Sequence[tuple[float, float, str]]) -> None:
        self.world, self.robot, self.t0_s = world, robot, t0_s
        self.segments = list(segments)
        self.samples: list[RigSample] = []
        self._next_s = 0.0
        bc = world.sim.bc
        self._book = world.objects[PRIED]
        self._sign = spine_sign(world.book_spines[PRIED])
        template = world.scene.get(PRIED)
        self._half_w = template.size.width_m / 2.0
        self._half_h = template.size.height_m / 2.0
        geo = book_geometry(template, world.book_gaps_m[PRIED])
        self._edge_yz = geo.bottom_edge_yz_m
        hinge_y = template.size.width_m / 2.0 - geo.band_m
        self._spine_local = np.array([[0.0, self._sign * (y - hinge_y), z - self._half_h]
                                      for y, z in geo.profile_yz_m])
        self._links = {bc.getJointInfo(robot.body_id, j)[12].decode(): j
                       for j in range(bc.getNumJoints(robot.body_id))}
        self._finger_links = {j: name for name, j in self._links.items()
                              if name.startswith("finger_")}
        self._mu_finger = {j: bc.getDynamicsInfo(robot.body_id, j)[1]
                           for j in self._finger_links}
        self._others = {"book": (self._book.body_id, (-1, 0)),
                        "table": (world.table_body, (-1,)),
                        "target": (world.objects[TARGET].body_id, (-1, 0))}
        self.outer: tuple[str, ...] = ()

    def phase(self, t_s: float) -> str:
        for start, end, label in self.segments:
            if start <= t_s < end:
                return label
        before = [s for s in self.segments if s[1] <= t_s]
        return f"after: {before[-1][2]}" if before else "start"

    def _book_frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Origin (world, m) and rotation of the pried book's frame, y toward the spine."""
        bc = self.world.sim.bc
        com, quat = bc.getBasePositionAndOrientation(self._book.body_id)
        R = np.array(bc.getMatrixFromQuaternion(quat)).reshape(3, 3)
        origin = np.asarray(com) + R @ np.asarray(self._book.origin_in_body_m)
        R = R @ np.diag([self._sign, self._sign, 1.0])
        return origin, R

    def _to_book(self, p_world, origin, R) -> NDArray[np.float64]:
        """World point -> (x, y, z) with y outward to the spine, z up from the table."""
        local = R.T @ (np.asarray(p_world) - origin)
        return np.array([local[0], local[1], local[2] + self._half_h])

    def _tips(self, origin, R) -> list[NDArray[np.float64]]:
        """The distal end of every finger (its last link's far end), in the book frame."""
        out = []
        for k in range(1, 5):
            name, reach = distal_link(f"finger_{k}", self._links)
            T = self.robot.link_pose(self._links[name])
            out.append(self._to_book(T[:3, 3] + reach * T[:3, 2], origin, R))
        return out

    def __call__(self) -> None:
        t = self.world.sim.time_s - self.t0_s
        if t + 1e-9 < self._next_s:
            return
        self._next_s = t + SAMPLE_PERIOD_S
        bc = self.world.sim.bc
        origin, R = self._book_frame()
        tips = self._tips(origin, R)
        if not self.outer and sample_phase_is_contact(self.phase(t)):
            plus = tips[0][1] + tips[1][1] > tips[2][1] + tips[3][1]
            self.outer = ("finger_1", "finger_2") if plus else ("finger_3", "finger_4")
        outer_idx = [int(name[-1]) - 1 for name in self.outer or ("finger_1", "finger_2")]
        edge_y, edge_z = self._edge_yz
        edge_world = origin + R @ np.array([0.0, edge_y, edge_z - self._half_h])
        table = bc.getContactPoints(self._book.body_id, self.world.table_body)
        contacts = []
        for other, (body, links) in self._others.items():
            for c in bc.getContactPoints(self.robot.body_id, body):
                if c[3] not in self._finger_links or c[4] not in links:
                    continue
                contacts.append((self._finger_links[c[3]], other, c))
        sample = RigSample(
            t_s=t, phase=self.phase(t),
            tilt_rad=float(math.atan2(R[2, 1], R[2, 2])),
            spine_edge_z_m=float(edge_world[2]),
            rise_m=float(origin[2] - self._half_h),
            book_xy_m=(float(origin[0]), float(origin[1])),
            table_normal_n=float(sum(c[9] for c in table)),
            table_friction_n=float(sum(math.hypot(c[10], c[12]) for c in table)),
            tip_depth_m=tuple(float(edge_y - tips[k][1]) for k in outer_idx),
            tip_z_m=tuple(float((origin + R @ (tips[k] - [0, 0, self._half_h]))[2])
                          for k in outer_idx),
            pad_curl_rad=tuple(float(v) for v in self.robot.pad_curl_rad()),
            bend_rad=tuple(float(v) for v in self.robot.finger_bend_rad()),
            slide_m=tuple(float(v) for v in self.robot.finger_slide_m()),
            contacts=tuple(self._summed(contacts, origin, R)),
            outlines=self._outlines(origin, R))
        self.samples.append(sample)

    def _outlines(self, origin, R) -> tuple[tuple[str, tuple[tuple[float, float], ...]], ...]:
        """Cross-section outlines (y, z in the book frame, m) of the finger links and the
        pried book's two solids: each shape's bounding box projected, convex hull."""
        bc = self.world.sim.bc
        out = []
        for link, name in sorted(self._finger_links.items(), key=lambda kv: kv[1]):
            T = self.robot.link_pose(link)
            world = _finger_link_corners(name) @ T[:3, :3].T + T[:3, 3]
            out.append((name, _hull_yz([self._to_book(p, origin, R) for p in world])))
        body = self._book.body_id
        pos, orn = bc.getBasePositionAndOrientation(body)
        for shape in bc.getCollisionShapeData(body, -1):
            p2, o2 = bc.multiplyTransforms(pos, orn, shape[5], shape[6])
            Rs = np.array(bc.getMatrixFromQuaternion(o2)).reshape(3, 3)
            world = _shape_corners(shape) @ Rs.T + np.asarray(p2)
            out.append((PRIED, _hull_yz([self._to_book(p, origin, R) for p in world])))
        st = bc.getLinkState(body, 0)
        Rl = np.array(bc.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        world = self._spine_local @ Rl.T + np.asarray(st[4])
        out.append((PRIED, _hull_yz([self._to_book(p, origin, R) for p in world])))
        return tuple(out)

    def _summed(self, contacts, origin, R) -> list[ContactForce]:
        bc = self.world.sim.bc
        groups: dict[tuple[str, str], list] = {}
        for link, other, c in contacts:
            groups.setdefault((link, other), []).append(c)
        out = []
        for (link, other), cs in sorted(groups.items()):
            force = np.zeros(3)
            weighted = np.zeros(3)
            normal = friction = 0.0
            for c in cs:
                n = np.asarray(c[7])  # on B (the other body), pointing toward A (finger)
                f = (c[9] * n + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13]))
                force += f
                normal += c[9]
                friction += math.hypot(c[10], c[12])
                weighted += c[9] * np.asarray(c[5])
            point = weighted / normal if normal > 0 else np.asarray(cs[0][5])
            p = self._to_book(point, origin, R)
            f_book = R.T @ force
            mu_other = bc.getDynamicsInfo(cs[0][2], cs[0][4])[1]
            out.append(ContactForce(
                link=link, other=other, point_yz_m=(float(p[1]), float(p[2])),
                normal_n=float(normal), force_yz_n=(float(f_book[1]), float(f_book[2])),
                friction_n=float(friction), mu=float(self._mu_finger[cs[0][3]] * mu_other)))
        return out


def _finger_link_corners(name: str) -> NDArray[np.float64]:
    """Bounding-box corners of a finger link's solid in its URDF frame (m)."""
    g = PADDED_GRIPPER
    if name.endswith("_pad"):
        hx, hy, z0, z1 = g.pad_width_m / 2, g.pad_thickness_m / 2, 0.0, g.pad_length_m
    else:
        hx = hy = g.finger_radius_m
        z0, z1 = 0.0, g.finger_length_m / 2.0
    return np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (z0, z1)])


def _shape_corners(shape) -> NDArray[np.float64]:
    """The 8 corners of a box or cylinder collision shape's bounding box (shape frame, m)."""
    geometry, dims = shape[2], shape[3]
    if geometry == 3:  # box: full extents
        hx, hy, hz = (d / 2.0 for d in dims)
    else:  # cylinder: (length, radius)
        hx = hy = dims[1]
        hz = dims[0] / 2.0
    return np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])


def _hull_yz(points) -> tuple[tuple[float, float], ...]:
    """Convex hull (counter-clockwise) of points' (y, z)."""
    from scipy.spatial import ConvexHull

    yz = np.array([[p[1], p[2]] for p in points])
    try:
        hull = ConvexHull(yz)
    except Exception:  # degenerate (flat) shape seen edge-on
        return tuple((float(a), float(b)) for a, b in yz)
    return tuple((float(yz[i, 0]), float(yz[i, 1])) for i in hull.vertices)


def sample_phase_is_contact(phase: str) -> bool:
    """True for the pry's contact segment (its sketch step label starts "contact")."""
    return phase.startswith("contact")


def distal_link(finger: str, links: dict[str, int]) -> tuple[str, float]:
    """The finger's most distal link and how far its far end lies along its +z (m)."""
    pad = f"{finger}_pad"
    if pad in links:
        return pad, PADDED_GRIPPER.pad_length_m
    return finger, PADDED_GRIPPER.finger_length_m / 2.0


def run_rig(*, thickness_m: float, angle_deg: float | None = None, seed: int = 0,
            pads: bool = True, config: SimConfig | None = None) -> RigResult:
    """Plan, refine and execute one pry of the pry desk; return the trace (module docstring).

    ``angle_deg`` replaces the prying angle asin(thickness / 0.095 m) when given, as the
    pry study does; ``pads`` simulates the gripper with fingertip pads (PADDED_GRIPPER).
    """
    start = time.perf_counter()
    scene = rig_scene(thickness_m, seed=seed)
    sim = Simulation(connect(), config or SimConfig())
    try:
        world = build_world(scene, sim=sim, seed=seed)
        overrides = Overrides(pry_angle_deg=angle_deg, pads=pads)
        robot = SimRobot.load(sim, q_rad=HOME_Q_RAD, gripper=overrides.gripper())
        observed = read_state(world).scene
        tamp = plan_and_refine(observed, seed=seed, q_start_rad=robot.arm_q_rad(), horizon=1,
                               params=overrides.primitive_params())
        if tamp.status is not TampStatus.SOLVED or not tamp.actions:
            return RigResult(thickness_m, angle_deg, seed, world.book_gaps_m[PRIED], "",
                             (), (), (f"no plan: {tamp.reason}",), time.perf_counter() - start)
        action = tamp.actions[0]
        segments = [(s.start_s, s.end_s, s.label) for s in action.trajectory.segments]
        events = [(e.time_s, e.time_s + 1e-9, f"gripper {e.command}")
                  for e in action.trajectory.gripper_events]
        tracer = _Tracer(world, robot, t0_s=sim.time_s, segments=segments + events)
        sim.add_hook(tracer)
        report = PybulletExecutor(sim, robot).execute(action.trajectory)
        after = read_state(world)
        problems = list(check_action(action.step, before=observed, after=after.scene,
                                     off_table=after.off_table,
                                     unsupported=after.unsupported))
        if report.status.value != "completed":
            problems.append(f"execution stopped: {report.detail}")
        readout = after.get(PRIED)
        resting = readout.support if readout.placement.value in ("on_object", "table") else None
        return RigResult(thickness_m, angle_deg, seed, world.book_gaps_m[PRIED],
                         action.variant, tracer.outer, tuple(tracer.samples),
                         tuple(problems), time.perf_counter() - start, resting)
    finally:
        sim.close()


def phase_summaries(result: RigResult) -> list[tuple[str, RigSample, RigSample]]:
    """(phase, its first sample, its last sample) in order, gripper pauses included."""
    out: list[tuple[str, RigSample, RigSample]] = []
    for s in result.samples:
        if out and out[-1][0] == s.phase:
            out[-1] = (s.phase, out[-1][1], s)
        else:
            out.append((s.phase, s, s))
    return out


def format_trace(result: RigResult) -> str:
    """The per-phase trace as text (mm, N, degrees)."""
    lines = [f"pry rig: {result.thickness_m * 1000:.1f} mm book, angle "
             + ("asin(t / 0.095 m)" if result.angle_deg is None else f"{result.angle_deg:g}°")
             + f", seed {result.seed}, spine gap {result.gap_m * 1000:.2f} mm",
             f"  {result.variant}; outer fingers {', '.join(result.outer_fingers)}"]
    for phase, first, last in phase_summaries(result):
        lines.append(f"[{first.t_s:5.2f}-{last.t_s:5.2f} s] {phase}")
        top = max(s.tilt_rad for s in _between(result, first, last))
        lines.append(f"    book: tilt {math.degrees(last.tilt_rad):+5.1f}° (max "
                     f"{math.degrees(top):+5.1f}°), spine edge z "
                     f"{last.spine_edge_z_m * 1000:5.1f} mm, rise {last.rise_m * 1000:5.1f} mm")
        depth = ", ".join(f"{d * 1000:+5.1f}" for d in last.tip_depth_m)
        tipz = ", ".join(f"{z * 1000:4.1f}" for z in last.tip_z_m)
        lines.append(f"    outer tips: depth under the spine edge {depth} mm, z {tipz} mm")
        lines.append("    fingers 1-4: bend " + " ".join(f"{math.degrees(v):+5.1f}"
                                                    for v in last.bend_rad)
                     + "°, slide " + " ".join(f"{v * 1000:+5.1f}" for v in last.slide_m)
                     + " mm, pad curl " + " ".join(f"{math.degrees(v):4.0f}"
                                                  for v in last.pad_curl_rad) + "°")
        for c in last.contacts:
            ratio = c.friction_n / (c.mu * c.normal_n) if c.normal_n > 1e-9 else float("nan")
            y_mm, z_mm = (v * 1000 for v in c.point_yz_m)
            fy, fz = c.force_yz_n
            lines.append(
                f"    {c.link:>14} on {c.other:<6} at (y {y_mm:+6.1f}, z {z_mm:5.1f}) mm: "
                f"N {c.normal_n:5.2f} N, F ({fy:+5.2f}, {fz:+5.2f}) N, |T|/μN {ratio:4.2f}"
                + (" slips" if c.sliding else " sticks"))
    if result.stacked:
        verdict = (f"stacked: {PRIED} rests on {TARGET}"
                   + ("" if result.succeeded else f", but {'; '.join(result.problems)}"))
    else:
        rest = result.resting_on or "nothing (held or in the air)"
        verdict = f"not stacked: {PRIED} rests on {rest}"
    lines.append(f"result: {verdict} ({result.wall_s:.1f} s wall)")
    return "\n".join(lines)


def _between(result: RigResult, first: RigSample, last: RigSample) -> list[RigSample]:
    return [s for s in result.samples if first.t_s <= s.t_s <= last.t_s]


def trace_json(result: RigResult) -> str:
    """The whole result as JSON text (every sample)."""
    from dataclasses import asdict

    return json.dumps(asdict(result), indent=1)


def write_side_view(result: RigResult, path, *, phases: Sequence[str] = (),
                    xlim: tuple[float, float] = (-60.0, 120.0)) -> None:
    """A side view (the pried book's cross-section, looking along its spine) at the end of
    the contact, close and pry phases (or ``phases``): the book, the table, every finger
    link, and each contact's force on the finger with its friction cone."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summaries = phase_summaries(result)
    wanted = list(phases) or [p for p, _, _ in summaries
                              if p.startswith(("contact", "after: gripper close", "pry"))]
    picks = [(p, last) for p, _, last in summaries if p in wanted][:6]
    picks += [(f"{p} (+{k * 0.06:.2f} s)", s) for p, first, _ in summaries
              if p.startswith("pull to") for k in (1, 2, 3)
              for s in result.samples if abs(s.t_s - first.t_s - k * 0.06) < 0.011][:3]
    fig, axes = plt.subplots(len(picks), 1, figsize=(8, 2.6 * len(picks)), squeeze=False)
    for ax, (phase, sample) in zip(axes[:, 0], picks, strict=True):
        ax.axhspan(-8, 0, color="#c8a27a", alpha=0.5)
        for name, poly in sample.outlines:
            pts = np.array(poly) * 1000
            colour = "#6b8fbf" if name == PRIED else (
                "#d9534f" if any(name.startswith(f) for f in result.outer_fingers) else "#555")
            ax.fill(pts[:, 0], pts[:, 1], fc=colour, alpha=0.35 if name == PRIED else 0.5,
                    lw=0.5, ec="k")
        for c in sample.contacts:
            if c.normal_n < 0.05:
                continue
            y, z = (v * 1000 for v in c.point_yz_m)
            fy, fz = c.force_yz_n
            scale = 3.0  # mm per N
            ax.annotate("", xy=(y + scale * fy, z + scale * fz), xytext=(y, z),
                        arrowprops={"arrowstyle": "->", "color": "g" if not c.sliding else "m"})
        ax.set_xlim(*xlim)
        ax.set_ylim(-8, 8 + 0.55 * (xlim[1] - xlim[0]) * 0.5)
        ax.set_aspect("equal")
        ax.set_title(f"{phase} (t = {sample.t_s:.2f} s; tilt "
                     f"{math.degrees(sample.tilt_rad):+.1f}°)", fontsize=8)
        ax.set_xlabel("y across the book, toward the spine (mm)", fontsize=7)
        ax.set_ylabel("z (mm)", fontsize=7)
        ax.tick_params(labelsize=6)
    fig.suptitle(f"pry rig: {result.thickness_m * 1000:.1f} mm book, gap "
                 f"{result.gap_m * 1000:.1f} mm; arrows: force on the finger (green sticks, "
                 "magenta slips), 3 mm/N", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
