"""A small reader for our STRIPS+typing domain, independent of any planner's parser.

It serves three jobs that must not trust the planner: checking goal atoms against
the domain's predicates, and replaying plans step by step (``validate``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from desk_tamp.errors import DeskTampError

Atom = tuple[str, ...]
"""A ground atom: (predicate, arg, ...), all lower case."""


def domain_text() -> str:
    """The text of ``domain/desk.pddl``.

    An installed wheel carries it as ``desk_tamp._domain``; a source checkout (or an
    editable install, which maps only ``desk_tamp``) reads ``domain/`` beside the package.
    """
    try:
        source = resources.files("desk_tamp._domain").joinpath("desk.pddl")
    except ModuleNotFoundError:
        source = Path(__file__).resolve().parents[2] / "domain" / "desk.pddl"
    return source.read_text(encoding="utf-8")


def tokenize(text: str) -> list[str]:
    """Split PDDL text into parentheses and lower-cased words, dropping ``;`` comments."""
    tokens: list[str] = []
    for line in text.splitlines():
        line = line.split(";", 1)[0]
        tokens.extend(line.replace("(", " ( ").replace(")", " ) ").lower().split())
    return tokens


def parse_sexpr(text: str) -> Any:
    """Parse one s-expression into nested lists of strings."""
    stack: list[list[Any]] = [[]]
    for token in tokenize(text):
        if token == "(":
            stack.append([])
        elif token == ")":
            if len(stack) == 1:
                raise DeskTampError("PDDL: unbalanced ')'")
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(token)
    if len(stack) != 1 or len(stack[0]) != 1:
        raise DeskTampError("PDDL: unbalanced parentheses or several top-level forms")
    return stack[0][0]


def _typed_list(items: list[Any]) -> list[tuple[str, tuple[str, ...]]]:
    """``a b - t c - (either u v)`` -> [(a, (t,)), (b, (t,)), (c, (u, v))]."""
    out: list[tuple[str, tuple[str, ...]]] = []
    pending: list[str] = []
    i = 0
    while i < len(items):
        item = items[i]
        if item == "-":
            kind = items[i + 1]
            types = tuple(kind[1:]) if isinstance(kind, list) else (kind,)
            out.extend((name, types) for name in pending)
            pending = []
            i += 2
        else:
            pending.append(item)
            i += 1
    out.extend((name, ("object",)) for name in pending)
    return out


def _atoms(formula: list[Any]) -> tuple[list[list[str]], list[list[str]]]:
    """Positive and negated atoms of a conjunction."""
    parts = formula[1:] if formula and formula[0] == "and" else ([formula] if formula else [])
    pos, neg = [], []
    for part in parts:
        if part[0] == "not":
            neg.append(part[1])
        else:
            pos.append(part)
    return pos, neg


@dataclass(frozen=True)
class ActionSchema:
    """One lifted action: typed parameters, precondition and effect atoms with variables."""

    name: str
    parameters: tuple[tuple[str, tuple[str, ...]], ...]
    precondition: tuple[tuple[str, ...], ...]
    add: tuple[tuple[str, ...], ...]
    delete: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Domain:
    """The parts of a STRIPS+typing domain that validation needs."""

    name: str
    parents: dict[str, str]
    constants: dict[str, str]
    predicates: dict[str, tuple[tuple[str, tuple[str, ...]], ...]]
    actions: dict[str, ActionSchema]

    def is_subtype(self, kind: str, ancestor: str) -> bool:
        """True when type ``kind`` equals ``ancestor`` or derives from it."""
        while True:
            if kind == ancestor:
                return True
            if kind not in self.parents:
                return ancestor == "object"
            kind = self.parents[kind]


def parse_domain(text: str) -> Domain:
    """Parse a STRIPS+typing domain (raises DeskTampError on anything else)."""
    tree = parse_sexpr(text)
    if tree[0] != "define":
        raise DeskTampError("PDDL: a domain starts with (define ...)")
    name = ""
    parents: dict[str, str] = {}
    constants: dict[str, str] = {}
    predicates: dict[str, tuple[tuple[str, tuple[str, ...]], ...]] = {}
    actions: dict[str, ActionSchema] = {}
    for section in tree[1:]:
        head = section[0]
        if head == "domain":
            name = section[1]
        elif head == ":types":
            for child, types in _typed_list(section[1:]):
                parents[child] = types[0]
        elif head == ":constants":
            for const, types in _typed_list(section[1:]):
                constants[const] = types[0]
        elif head == ":predicates":
            for pred in section[1:]:
                predicates[pred[0]] = tuple(_typed_list(pred[1:]))
        elif head == ":action":
            fields = dict(zip(section[2::2], section[3::2], strict=False))
            pre_pos, pre_neg = _atoms(fields.get(":precondition", []))
            add, delete = _atoms(fields.get(":effect", []))
            if pre_neg:
                raise DeskTampError(f"PDDL: action {section[1]} has a negative precondition")
            actions[section[1]] = ActionSchema(
                name=section[1],
                parameters=tuple(_typed_list(fields.get(":parameters", []))),
                precondition=tuple(tuple(a) for a in pre_pos),
                add=tuple(tuple(a) for a in add),
                delete=tuple(tuple(a) for a in delete),
            )
    parents.pop("object", None)
    return Domain(name=name, parents=parents, constants=constants, predicates=predicates,
                  actions=actions)


@cache
def desk_domain() -> Domain:
    """The shipped desk domain, parsed once per process on first use."""
    return parse_domain(domain_text())


def atom_text(atom: Atom) -> str:
    """``("on", "pen1", "table")`` -> ``"(on pen1 table)"``."""
    return "(" + " ".join(atom) + ")"
