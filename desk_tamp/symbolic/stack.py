"""The stack of books and papers: which sheet is its base, what goes on it, what is laid aside.

Rules (the paper's, generalized to any desk the scene format allows):

- Books go below papers; a sheet goes only onto one it fits on (:func:`fits`): no side
  more than one ISO 216 size step (√2) longer than the sheet below, the paper's own
  letter-on-A5 placement. A book is only ever put onto a book; a paper onto a book or
  a paper.
- Sheets already stacked stay stacked: the base keeps the well-formed chain resting on
  it (each sheet fitting the one below, papers above every book), and a paper at the
  bottom may carry books that already lie on it.
- The base is the sheet on the table that lets the most sheets join the stack, then
  blocks the fewest rulers' push paths (it stays where it is), then carries the
  tallest chain, then is a book, then is the largest.
- A sheet that fits on nothing in the stack is laid aside square with the desk
  (``aside``): a paper too large for every book, with no paper of its size to go on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from desk_tamp.geometry import signed_area
from desk_tamp.scene.model import TABLE, Category, Kind, Scene, SceneObject

SIZE_STEP = math.sqrt(2.0)
"""A sheet fits on another when no side is more than this factor longer: one ISO 216
size step (A4 on A5), the paper's own letter sheet on its smallest book."""
SIZE_TOL_M = 0.005
"""Slack on that comparison (m): a letter sheet's 0.21 m side is 0.7 mm over √2 × the
0.148 m of an A5 book, and perception measures sides to a few millimetres."""


@dataclass(frozen=True)
class StackPlan:
    """How the sheets will be stacked: the base, the sheets already stacked on it, the
    sheets still to go on it (``movers``) and those laid aside instead (``aside``)."""

    base: str | None
    stacked: tuple[str, ...]
    movers: frozenset[str]
    aside: frozenset[str] = frozenset()

    @property
    def top(self) -> str | None:
        """The current top of the stack."""
        return self.stacked[-1] if self.stacked else None

    @property
    def members(self) -> frozenset[str]:
        """Every sheet that is, or will be, on the stack."""
        return frozenset(self.stacked) | self.movers


def fits(upper: SceneObject, lower: SceneObject) -> bool:
    """True when sheet ``upper`` may lie on sheet ``lower`` (sides within one size step)."""
    return (upper.size.length_m <= SIZE_STEP * lower.size.length_m + SIZE_TOL_M
            and upper.size.width_m <= SIZE_STEP * lower.size.width_m + SIZE_TOL_M)


def may_stack(upper: SceneObject, lower: SceneObject) -> bool:
    """True when a primitive may put ``upper`` onto ``lower``: a book onto a book, a
    paper onto a book or paper, each fitting."""
    if upper.id == lower.id or not fits(upper, lower):
        return False
    return lower.kind is Kind.BOOK or upper.kind is Kind.PAPER


def _chain(scene: Scene, base: SceneObject, books_total: int) -> list[SceneObject]:
    """The well-formed stack already resting on ``base``, base first."""
    members = [base]
    while True:
        above = [o for o in scene.resting_on(members[-1].id) if o.category is Category.DEFORMABLE]
        if len(above) != 1:
            return members
        nxt, below = above[0], members[-1]
        books_in = sum(m.kind is Kind.BOOK for m in members)
        if not fits(nxt, below):
            return members
        # A paper joins only once every book is in; a book goes on a paper only at the
        # bottom (a paper base that already carries it).
        if nxt.kind is Kind.PAPER and books_in < books_total:
            return members
        if nxt.kind is Kind.BOOK and below.kind is Kind.PAPER and len(members) > 1:
            return members
        members.append(nxt)


def _joining(sheets: Sequence[SceneObject], chain: list[SceneObject]) -> tuple[set[str], set[str]]:
    """(sheets that can go onto the stack, sheets that fit nowhere on it): a sheet joins
    when it may go onto the chain's top or onto a sheet that joins (everything joining
    goes above the top); found by growing the set to a fixpoint."""
    in_chain = {s.id for s in chain}
    members = {chain[-1].id: chain[-1]}
    rest = [s for s in sheets if s.id not in in_chain]
    grew = True
    while grew:
        grew = False
        for s in list(rest):
            if any(may_stack(s, m) for m in members.values()):
                members[s.id] = s
                rest.remove(s)
                grew = True
    return set(members) - in_chain, {s.id for s in rest}


def plan_stack(scene: Scene, *,
               blocked: Callable[[frozenset[str]], int] | None = None) -> StackPlan:
    """Choose the stack's base, the sheets still to go onto it, and those laid aside.

    ``blocked(movers)`` counts the rulers left without a usable push path when only
    ``movers`` will move away (see the module rules); without it, no base is ruled out
    for blocking.
    """
    sheets = list(scene.of_category(Category.DEFORMABLE))
    if not sheets:
        return StackPlan(base=None, stacked=(), movers=frozenset())
    if len(sheets) == 1:
        return StackPlan(base=sheets[0].id, stacked=(sheets[0].id,), movers=frozenset())
    order = {o.id: i for i, o in enumerate(scene.objects)}
    best: tuple | None = None
    books_total = sum(s.kind is Kind.BOOK for s in sheets)
    for base in [s for s in sheets if s.support == TABLE] or sheets:
        chain = _chain(scene, base, books_total=books_total)
        movers, aside = _joining(sheets, chain)
        n_blocked = blocked(frozenset(movers)) if blocked is not None else 0
        key = (len(movers) + len(chain), -n_blocked, len(chain), base.kind is Kind.BOOK,
               signed_area(base.footprint), -order[base.id])
        if best is None or key > best[0]:
            best = (key, StackPlan(base=base.id, stacked=tuple(m.id for m in chain),
                                   movers=frozenset(movers), aside=frozenset(aside)))
    assert best is not None
    return best[1]


def may_stack_pairs(scene: Scene, stack: StackPlan) -> list[tuple[str, str]]:
    """Every (upper, lower) id pair where ``upper`` is still to move onto the stack and may
    go onto ``lower``, the stack's current top or another sheet still to move."""
    lowers = set(stack.movers) | ({stack.top} if stack.top is not None else set())
    sheets: Mapping[str, SceneObject] = {s: scene.get(s) for s in lowers}
    return [(u, v) for u in sorted(stack.movers) for v in sorted(lowers)
            if may_stack(sheets[u], sheets[v])]
