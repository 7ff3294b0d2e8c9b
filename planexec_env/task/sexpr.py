"""PDDL as s-expressions: parse, print, and the small domain edits the replanners need.

The situated replanning task (paper 001, Figure 1) adds predicates and conditions to a
domain's action schemas and new actions beside them; doing it on the s-expression keeps the
lifted domain (the planner grounds it as it always does) and every name as it was, so the
planner's plan maps back onto the compiled Task unchanged.
"""

from __future__ import annotations

import re
from typing import Iterator, List, Union

SExpr = Union[str, List["SExpr"]]

_TOKEN = re.compile(r"[()]|[^\s()]+")


class PddlSyntaxError(ValueError):
    """Unbalanced parentheses, naming the source and the line."""


def parse(text: str, source: str = "pddl") -> SExpr:
    """The first s-expression of ``text`` (comments after ``;`` dropped, atoms lower-cased)."""
    stack: List[List[SExpr]] = [[]]
    lines: List[int] = []
    for number, line in enumerate(text.splitlines(), start=1):
        for token in _TOKEN.findall(line.split(";", 1)[0]):
            if token == "(":
                stack.append([])
                lines.append(number)
            elif token == ")":
                if len(stack) == 1:
                    raise PddlSyntaxError(f"{source}, line {number}: unexpected ')'")
                done = stack.pop()
                lines.pop()
                stack[-1].append(done)
            else:
                stack[-1].append(token.lower())
    if len(stack) > 1:
        raise PddlSyntaxError(f"{source}, line {lines[-1]}: '(' is never closed")
    if not stack[0]:
        raise PddlSyntaxError(f"{source}: no s-expression")
    return stack[0][0]


def to_text(expr: SExpr, indent: int = 0) -> str:
    """PDDL text of an s-expression: short lists on one line, long ones one item per line."""
    if isinstance(expr, str):
        return expr
    flat = "(" + " ".join(to_text(e) for e in expr) + ")"
    if len(flat) + indent <= 96 or not expr:
        return flat
    pad = " " * (indent + 2)
    head = to_text(expr[0])
    rest = [to_text(e, indent + 2) for e in expr[1:]]
    return "(" + head + "\n" + "\n".join(pad + r for r in rest) + ")"


def section(expr: List[SExpr], key: str) -> List[SExpr]:
    """The ``(key ...)`` child list of a ``define`` (KeyError when absent)."""
    for child in expr:
        if isinstance(child, list) and child and child[0] == key:
            return child
    raise KeyError(key)


def field_value(action: List[SExpr], key: str):
    """The value after ``:key`` in an action definition (None when absent)."""
    for k in range(1, len(action) - 1):
        if action[k] == key:
            return action[k + 1]
    return None


def set_field(action: List[SExpr], key: str, value: SExpr) -> None:
    for k in range(1, len(action) - 1):
        if action[k] == key:
            action[k + 1] = value
            return
    action.extend([key, value])


def conjuncts(expr) -> List[SExpr]:
    """The conjuncts of a condition or effect (``(and a b)`` -> ``[a, b]``; empty for ``()``)."""
    if expr is None or expr == []:
        return []
    if isinstance(expr, list) and expr and expr[0] == "and":
        return list(expr[1:])
    return [expr]


def actions(domain: List[SExpr]) -> Iterator[List[SExpr]]:
    """The ``(:action ...)`` and ``(:durative-action ...)`` definitions of a domain."""
    for child in domain:
        if isinstance(child, list) and child and child[0] in (":action", ":durative-action"):
            yield child


def predicates(domain: List[SExpr]) -> List[str]:
    """The predicate names a domain's ``(:predicates ...)`` section declares (KeyError when it
    has none)."""
    return [str(p[0]) for p in section(domain, ":predicates")[1:] if isinstance(p, list) and p]


def add_condition(action: List[SExpr], timing: str, condition: SExpr) -> None:
    """Adds a condition to an action: ``timing`` is ``start``/``end``/``all`` for a durative
    action and ignored for an instantaneous one."""
    durative = action[0] == ":durative-action"
    key = ":condition" if durative else ":precondition"
    wrapped = (["at", timing, condition] if timing in ("start", "end") else
               ["over", "all", condition]) if durative else condition
    set_field(action, key, ["and", *conjuncts(field_value(action, key)), wrapped])
