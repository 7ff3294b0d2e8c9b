"""Ground numeric expressions as plain tuples, so that a compiled Task pickles and hashes.

An expression is one of

- ``("c", value)``: a constant;
- ``("f", index)``: the current value of numeric fluent ``index``;
- ``(op, left, right)`` with ``op`` in ``+ - * /``;
- ``("neg", operand)``.

A numeric condition is ``(cmp, left, right)`` with ``cmp`` in ``<= < == >= >``.
Undefined fluent values are NaN: every comparison with NaN is false, as PDDL2.1 asks.
"""

from __future__ import annotations

import math
from typing import Sequence, Tuple, Union

import numpy as np

Expr = Tuple
Comparison = Tuple[str, Expr, Expr]
#: fluent values by fluent index: a float64 array on the hot paths, any float sequence else
Values = Union[Sequence[float], np.ndarray]


def const(value: float) -> Expr:
    return ("c", float(value))


def is_const(expr: Expr) -> bool:
    return expr[0] == "c"


def fluents_of(expr: Expr) -> frozenset:
    """Indices of the fluents an expression reads."""
    tag = expr[0]
    if tag == "c":
        return frozenset()
    if tag == "f":
        return frozenset((expr[1],))
    if tag == "neg":
        return fluents_of(expr[1])
    return fluents_of(expr[1]) | fluents_of(expr[2])


def evaluate(expr: Expr, values: Values) -> float:
    """The value of ``expr`` given the fluent values (NaN when a fluent is undefined)."""
    tag = expr[0]
    if tag == "c":
        return expr[1]
    if tag == "f":
        return float(values[expr[1]])
    if tag == "neg":
        return -evaluate(expr[1], values)
    a = evaluate(expr[1], values)
    b = evaluate(expr[2], values)
    if tag == "+":
        return a + b
    if tag == "-":
        return a - b
    if tag == "*":
        return a * b
    if tag == "/":
        return a / b if b != 0 else math.nan
    raise ValueError(f"unknown expression tag {tag!r}")


_COMPARE = {
    "<=": lambda a, b: a <= b,
    "<": lambda a, b: a < b,
    "==": lambda a, b: a == b,
    ">=": lambda a, b: a >= b,
    ">": lambda a, b: a > b,
}


def holds(condition: Comparison, values: Values) -> bool:
    cmp, left, right = condition
    return bool(_COMPARE[cmp](evaluate(left, values), evaluate(right, values)))


def substitute(expr: Expr, env) -> Expr:
    """``expr`` with every fluent ``f`` in ``env`` (a mapping) replaced by ``env[f]``."""
    tag = expr[0]
    if tag == "c":
        return expr
    if tag == "f":
        return env.get(expr[1], expr)
    return (tag,) + tuple(substitute(e, env) for e in expr[1:])


def simplify(expr: Expr) -> Expr:
    """Folds constant subexpressions."""
    tag = expr[0]
    if tag in ("c", "f"):
        return expr
    if tag == "neg":
        inner = simplify(expr[1])
        return const(-inner[1]) if is_const(inner) else ("neg", inner)
    left, right = simplify(expr[1]), simplify(expr[2])
    if is_const(left) and is_const(right):
        return const(evaluate((tag, left, right), ()))
    return (tag, left, right)


def to_pddl(expr: Expr, fluent_names: Sequence[str]) -> str:
    """The expression (or a Comparison) in PDDL prefix syntax (fluent names as ``(f a b)``)."""
    tag = expr[0]
    if tag == "c":
        value = expr[1]
        return repr(int(value)) if float(value).is_integer() else repr(value)
    if tag == "f":
        return fluent_names[expr[1]]
    if tag == "neg":
        return f"(- 0 {to_pddl(expr[1], fluent_names)})"
    op = "=" if tag == "==" else tag
    return f"({op} {to_pddl(expr[1], fluent_names)} {to_pddl(expr[2], fluent_names)})"
