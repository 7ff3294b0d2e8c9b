"""The sequential view of a task written as a grounded classical PDDL domain, with macros.

Paper 002 repairs plans with a classical numeric planner on an *enhanced domain*: the
original actions plus macro actions, "written as parameterless PDDL actions (objects as
constants)". We write every ground action of the sequential view
(:mod:`planexec_env.task.sequential`) that way too, so the planner sees exactly the
sequential semantics our simulator uses (a durative action becomes one instantaneous
action), and so that a plan maps back to ground actions by name alone:
``(pe_12)`` is ground action 12, ``(pe_macro_3)`` the third macro's steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple, cast

from . import sexpr
from .expressions import to_pddl
from .macros import MacroAction, as_macro
from .model import Task, bits_of
from .writer import problem_text

PREFIX = "pe_"


@dataclass
class ClassicalDomain:
    """The domain text and, per action name, the ground actions it expands to."""

    text: str
    expansions: Dict[str, Tuple[int, ...]]

    def expand(self, names: Sequence[str]) -> List[int]:
        """The ground actions of a plan given as action names (KeyError naming an unknown)."""
        out: List[int] = []
        for name in names:
            try:
                out.extend(self.expansions[name.lower()])
            except KeyError:
                raise KeyError(f"plan step {name!r} is not an action of the enhanced "
                               "domain") from None
        return out


def _action(name: str, macro: MacroAction, task: Task) -> str:
    props, fluents = task.propositions, task.fluents
    pre = [props[i] for i in bits_of(macro.pre_pos)]
    pre += [f"(not {props[i]})" for i in bits_of(macro.pre_neg)]
    pre += [to_pddl(c, fluents) for c in macro.num_pre]
    eff = [f"(not {props[i]})" for i in bits_of(macro.delete)]
    eff += [props[i] for i in bits_of(macro.add)]
    eff += [f"({e.kind} {fluents[e.fluent]} {to_pddl(e.expr, fluents)})"
            for e in macro.num_eff]
    return (f"  (:action {name}\n    :parameters ()\n"
            f"    :precondition (and {' '.join(pre)})\n    :effect (and {' '.join(eff)}))")


def classical_domain(task: Task, macros: Sequence[MacroAction] = ()) -> ClassicalDomain:
    """Every ground action of ``task`` (sequential view) and every macro, parameterless."""
    # a compiled task's domain text is a (define ...) list, never a bare atom
    original = cast(List[sexpr.SExpr], sexpr.parse(task.domain_pddl, task.source[0] or "domain"))
    predicates = sexpr.to_text(sexpr.section(original, ":predicates"))
    try:
        functions = sexpr.to_text(sexpr.section(original, ":functions"))
    except KeyError:
        functions = ""
    try:
        types = sexpr.to_text(sexpr.section(original, ":types"))
    except KeyError:
        types = ""
    constants = " ".join(f"{o} - {t}" for o, t in task.objects.items())
    expansions: Dict[str, Tuple[int, ...]] = {}
    actions = []
    for a in task.actions:
        name = f"{PREFIX}{a.index}"
        expansions[name] = (a.index,)
        actions.append(_action(name, as_macro(task, a.index), task))
    for k, macro in enumerate(macros):
        name = f"{PREFIX}macro_{k}"
        expansions[name] = macro.steps
        actions.append(_action(name, macro, task))
    text = (f"(define (domain {task.domain_name}_sequential)\n"
            "  (:requirements :strips :typing :negative-preconditions :numeric-fluents)\n"
            f"  {types}\n  (:constants {constants})\n  {predicates}\n  {functions}\n"
            + "\n".join(actions) + ")\n")
    return ClassicalDomain(text, expansions)


def classical_problem(task: Task, props: int, values, name: str = "") -> str:
    """The problem for :func:`classical_domain`: the state, the task's goal, no TILs."""
    text = problem_text(task, props, values, name=name or f"{task.name}_sequential",
                        constants=task.objects)
    return text.replace(f"(:domain {task.domain_name})",
                        f"(:domain {task.domain_name}_sequential)", 1)
