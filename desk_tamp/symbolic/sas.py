"""A ground task in Fast Downward's SAS+ input format (``output.sas``, version 3).

Every fact an action changes becomes a binary variable (value 0: the atom holds, 1:
it does not); atoms no action changes hold throughout and are left out. Described at
fast-downward.org, "Translator output format". Writing it ourselves skips Fast
Downward's translator (its PDDL parsing and grounding): the search reads the task our
grounding (``desk_tamp.symbolic.instantiate``) already built.
"""

from __future__ import annotations

from desk_tamp.symbolic.pddl import Atom, atom_text
from desk_tamp.symbolic.task import GroundTask


def to_sas(task: GroundTask) -> str:
    """The SAS+ text of ``task`` (unit action costs); operators named ``name arg ...``."""
    changed = sorted({f for a in task.actions for f in (*a.add, *a.delete)})
    var = {f: i for i, f in enumerate(changed)}
    lines = ["begin_version", "3", "end_version", "begin_metric", "0", "end_metric",
             str(len(changed))]
    for i, fact in enumerate(changed):
        text = atom_text(fact)
        lines += ["begin_variable", f"var{i}", "-1", "2", f"Atom {text}",
                  f"NegatedAtom {text}", "end_variable"]
    lines += ["0", "begin_state"]
    lines += ["0" if f in task.init else "1" for f in changed]
    lines += ["end_state", "begin_goal"]
    goal = sorted(f for f in task.goal if f in var)
    lines += [str(len(goal)), *(f"{var[f]} 0" for f in goal), "end_goal"]
    lines.append(str(len(task.actions)))
    for action in task.actions:
        lines += ["begin_operator", " ".join((action.name, *action.args))]
        lines += _operator_body(action.pre, action.add, action.delete, var)
        lines += ["1", "end_operator"]
    lines.append("0")
    return "\n".join(lines) + "\n"


def _operator_body(pre: frozenset[Atom], add: frozenset[Atom], delete: frozenset[Atom],
                   var: dict[Atom, int]) -> list[str]:
    prevail = sorted(var[f] for f in pre if f in var and f not in delete)
    effects = sorted([(var[f], 0 if f in pre else -1, 1) for f in delete]
                     + [(var[f], -1, 0) for f in add if f not in pre])
    return [str(len(prevail)), *(f"{v} 0" for v in prevail), str(len(effects)),
            *(f"0 {v} {p} {q}" for v, p, q in effects)]
