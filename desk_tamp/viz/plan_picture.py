"""A top-down picture of a desk and its plan (``desk-tamp plan SCENE --show FILE.png``).

Drawn in the UR5e base frame seen from above with the robot at the bottom, as the desk
camera sees it: picture right is world -y, picture up is world +x (m). It shows the
table outline, the pen holder (and what stands in it), every object's footprint with
its id and support, and the plan's actions numbered in order: a refined action's
pushes as arrows along the TCP's contact moves, its grasps as crosses at the TCP where
the fingers close, its placement as the dashed footprint the sketch intends to leave;
an action without a sketch (``--symbolic-only``, or refinement stopped before it) is
numbered at its first object. The goal (holder, stack bottom to top, neat) is listed.
"""

from __future__ import annotations

import fnmatch
import os
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import numpy as np

from desk_tamp.errors import InputError
from desk_tamp.primitives.base import Grip, MoveLinear, MoveTo, MoveToJoints, Sketch
from desk_tamp.scene.model import HOLDER, Scene
from desk_tamp.symbolic.names import object_of
from desk_tamp.symbolic.planner import PlanStep
from desk_tamp.viz.colours import COLOUR_OF_KIND, HOLDER_RGBA, TABLE_RGBA

PUSH_MIN_TRAVEL_M = 0.005
"""A contact move whose TCP travels less than this in the plane is drawn as no push (m):
the fingers pressing down or lifting, not pushing."""
PICTURE_DPI = 120
PICTURE_SIZE_IN = (10.0, 5.6)


class MarkKind(StrEnum):
    """Where an action's number sits."""

    GRASP = "grasp"  # the TCP where the fingers close
    PUSH = "push"  # the start of the first pushing move
    OBJECT = "object"  # the action's first object (no sketch)


@dataclass(frozen=True)
class PlanMark:
    """One numbered action on the picture: number (from 1), action name, where (m)."""

    number: int
    action: str
    kind: MarkKind
    xy_m: tuple[float, float]


@dataclass(frozen=True)
class PlanPicture:
    """The file written and one mark per action, in plan order."""

    path: Path
    marks: tuple[PlanMark, ...]


@dataclass(frozen=True)
class PlannedAction:
    """An action to draw: its ground step and, when refined, the sketch chosen for it."""

    step: PlanStep
    sketch: Sketch | None = None


def check_show_path(path: Path, *, field: str = "path") -> None:
    """Raise :class:`InputError` on ``field`` unless ``path`` is a ``.png`` in a writable
    folder."""
    if path.suffix.lower() != ".png":
        raise InputError(field, f"{str(path)!r} has extension {path.suffix!r}; valid: .png")
    if path.is_dir():
        raise InputError(field, f"{str(path)!r} is a folder; valid: a file path")
    folder = path.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(field, f"folder {str(folder)!r} does not exist or is not "
                                "writable")


def _touches(step: MoveLinear, object_ids: Sequence[str]) -> bool:
    """Whether a straight move may touch one of ``object_ids`` (its allowed contacts)."""
    patterns = [env for _, env in step.allowed.pairs if env != "*"]
    return any(fnmatch.fnmatchcase(oid, p) for oid in object_ids for p in patterns)


def _sketch_geometry(sketch: Sketch, object_ids: Sequence[str]
                     ) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[np.ndarray]]:
    """The pushes (start, end TCP xy, m) and grasp points (TCP xy at "close") of a sketch:
    a push is a straight move, with nothing held, that may touch one of ``object_ids``
    and travels at least :data:`PUSH_MIN_TRAVEL_M` in the plane."""
    pushes: list[tuple[np.ndarray, np.ndarray]] = []
    grasps: list[np.ndarray] = []
    here: np.ndarray | None = None
    holding = False
    for step in sketch.steps:
        if isinstance(step, Grip):
            if step.command == "close" and here is not None:
                grasps.append(here)
                holding = sketch.carried is not None
            elif step.command == "open":
                holding = False
            continue
        if isinstance(step, MoveToJoints):  # ends at a joint goal: no TCP pose to draw from
            here = None
            continue
        xy = np.asarray(step.T_base_tcp[:2, 3], dtype=float)
        if (isinstance(step, MoveLinear) and here is not None and not holding
                and float(np.hypot(*(xy - here))) >= PUSH_MIN_TRAVEL_M
                and _touches(step, object_ids)):
            pushes.append((here, xy))
        if isinstance(step, MoveTo | MoveLinear):
            here = xy
    return pushes, grasps


def _goal_lines(goal: frozenset[tuple[str, ...]], stack_order: Sequence[str]) -> list[str]:
    """The goal as short lines: what goes in the holder, the stack bottom to top, neat."""
    holder = sorted(a[1] for a in goal if a[0] == "in-holder")
    stacked = {a[1] for a in goal if a[0] == "in-stack"}
    neat = sorted(a[1] for a in goal if a[0] == "neat")
    lines = []
    if holder:
        lines.append("in the holder: " + ", ".join(holder))
    if stacked:
        order = [s for s in stack_order if s in stacked]
        order += sorted(stacked - set(order))
        lines.append("stack (bottom to top): " + " < ".join(order))
    if neat:
        lines.append("neat (squared with the desk): " + ", ".join(neat))
    return lines


def draw_plan(
    scene: Scene,
    actions: Sequence[PlannedAction],
    *,
    path: Path,
    goal: frozenset[tuple[str, ...]] = frozenset(),
    stack_order: Sequence[str] = (),
    title: str = "",
) -> PlanPicture:
    """Draw ``scene`` and ``actions`` (in order) to the PNG ``path``; returns the marks.

    ``goal`` holds the goal atoms (``("in-holder", "pen1")``, ``("in-stack", "book1")``,
    ``("neat", "paper1")``); ``stack_order`` the stack's sheets bottom first as planned.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyArrowPatch, Polygon

    check_show_path(path)

    def uv(xy: np.ndarray) -> np.ndarray:  # world xy -> picture (right = -y, up = +x)
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        return np.c_[-xy[:, 1], xy[:, 0]]

    fig, (ax, side) = plt.subplots(1, 2, figsize=PICTURE_SIZE_IN, dpi=PICTURE_DPI,
                                   gridspec_kw={"width_ratios": [3, 1.3]})
    try:
        ax.add_patch(Polygon(uv(scene.table.outline_m), closed=True, fc=TABLE_RGBA, ec="k",
                             lw=1.5, zorder=0))
        h = scene.holder
        ax.add_patch(Circle(tuple(uv((h.x_m, h.y_m))[0]), h.radius_m, fc=HOLDER_RGBA, ec="k",
                            zorder=1))
        held = [o.id for o in scene.objects if o.support == HOLDER]
        ax.annotate("holder" + (f"\n({', '.join(held)})" if held else ""),
                    uv((h.x_m, h.y_m))[0], ha="center", va="center", fontsize=7, color="w",
                    zorder=6)
        by_height = sorted((o for o in scene.objects if o.support != HOLDER),
                           key=lambda o: o.z_m)
        for obj in by_height:
            colour = COLOUR_OF_KIND[obj.kind]
            ax.add_patch(Polygon(uv(obj.footprint), closed=True, fc=colour[:3], ec="k",
                                 lw=0.8, alpha=0.9, zorder=2))
            centre = uv((obj.pose.x_m, obj.pose.y_m))[0]
            ax.annotate(f"{obj.id}\non {obj.support}", centre, ha="center", va="center",
                        fontsize=6.5, zorder=7,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "w", "alpha": 0.6,
                              "lw": 0})
        marks: list[PlanMark] = []
        listing: list[str] = []
        cmap = plt.get_cmap("tab10")
        current = scene
        for number, action in enumerate(actions, start=1):
            colour = cmap((number - 1) % 10)
            step = action.step
            objects = [o for o in (object_of(current, a) for a in step.args) if o]
            listing.append(f"{number}. {step.action} {' '.join(o.id for o in objects)}")
            mark: tuple[MarkKind, np.ndarray] | None = None
            if action.sketch is not None:
                pushes, grasps = _sketch_geometry(action.sketch, [o.id for o in objects])
                for start, end in pushes:
                    ax.add_patch(FancyArrowPatch(tuple(uv(start)[0]), tuple(uv(end)[0]),
                                                 arrowstyle="-|>", mutation_scale=14,
                                                 color=colour, lw=2, zorder=4))
                for g in grasps:
                    ax.plot(*uv(g)[0], marker="X", ms=11, mec="k", mfc=colour, zorder=5)
                moved = action.sketch.result_scene
                for obj in objects:
                    after = object_of(moved, obj.id)
                    if after is None or after.support == HOLDER or after.pose == obj.pose:
                        continue
                    ax.add_patch(Polygon(uv(after.footprint), closed=True, fill=False,
                                         ec=colour, ls="--", lw=1.6, zorder=3))
                current = moved
                if grasps:
                    mark = (MarkKind.GRASP, grasps[0])
                elif pushes:
                    mark = (MarkKind.PUSH, pushes[0][0])
            if mark is None:
                first = objects[0] if objects else None
                xy = (np.array([first.pose.x_m, first.pose.y_m]) if first is not None
                      else np.array([h.x_m, h.y_m]))  # an action on no desk object
                mark = (MarkKind.OBJECT, xy)
            kind, xy = mark
            marks.append(PlanMark(number, step.action, kind, (float(xy[0]), float(xy[1]))))
            ax.annotate(str(number), uv(xy)[0], xytext=(7, 7), textcoords="offset points",
                        fontsize=11, fontweight="bold", color="w", zorder=8,
                        bbox={"boxstyle": "circle,pad=0.2", "fc": colour, "ec": "k"})
        corners = uv(scene.table.outline_m)
        pad = 0.05
        ax.set_xlim(corners[:, 0].min() - pad, corners[:, 0].max() + pad)
        ax.set_ylim(corners[:, 1].min() - pad, corners[:, 1].max() + pad)
        ax.set_aspect("equal")
        ticks = ax.get_xticks()
        ax.set_xticks(ticks, [f"{-t:.1f}" for t in ticks])
        ax.set_xlim(corners[:, 0].min() - pad, corners[:, 0].max() + pad)
        ax.set_xlabel("y (m, base frame)")
        ax.set_ylabel("x (m, base frame; robot below)")
        ax.set_title(title or f"scene {scene.name}: {len(actions)} actions", fontsize=10)
        side.axis("off")
        legend = (["plan:"] + (listing or ["(no actions)"]) + ["", "goal:"]
                  + (_goal_lines(goal, stack_order) or ["(none)"])
                  + ["", "X grasp point, arrow push,", "dashed: where it is placed"])
        side.text(0.0, 1.0, "\n".join(legend), va="top", ha="left", fontsize=8, wrap=True,
                  family="monospace", transform=side.transAxes)
        fig.tight_layout()
        tmp = path.with_name(f".{path.stem}.part.png")
        fig.savefig(tmp, dpi=PICTURE_DPI)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
    return PlanPicture(path=path, marks=tuple(marks))
