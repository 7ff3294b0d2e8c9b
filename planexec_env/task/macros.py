"""Numeric macro actions (paper 002, "Numeric Macro Actions", Algorithm 1).

A macro stands for a sequence of actions of the sequential view
(:mod:`planexec_env.task.sequential`) executed in one step. It is built by combining pairs:
``compose(a, b)`` is the macro of ``a`` followed by ``b``:

- propositional preconditions are regressed: ``pre(a)`` plus what ``b`` needs that ``a`` does
  not add (the paper's line 3 prints ``pre(b) \\ eff+(b)``; regression through ``a`` is
  ``pre(b) \\ eff+(a)``, as in Botea et al. 2005, which it cites). A sequence in which ``b``
  needs a fact ``a`` deletes (or ``a`` adds a fact ``b`` needs false) is infeasible: None;
- numeric preconditions of ``b`` are regressed by substitution: every fluent ``a`` changes is
  replaced by the expression ``a`` gives it (after ``refuel`` sets ``fuel`` to
  ``capacity``, ``fly``'s ``fuel >= 10`` becomes ``capacity >= 10``);
- effects are progressed: adds ``(add(a) \\ del(b)) | add(b)``, deletes likewise; a numeric
  effect of ``b`` reads the fluents as ``a`` left them, so they are substituted too, and two
  effects on one fluent compose (``(f,-=,g+3)`` then ``(f,+=,5)`` is ``(f,+=,2-g)``).

Expressions stay symbolic: a condition over fluents that are constant in one repair task
(``capacity >= 10``) is only evaluated when the macro is bound to a task's values
(:func:`bind`), which drops the conditions that hold and rejects the macro when one fails
(paper 002: "the simplification and the possible removal should be done only once the macro is
associated to a particular plan repair task").

Linear expressions are kept in a canonical form (:func:`linear`, :func:`from_linear`), so that
compositions read as the paper prints them; non-linear ones are kept as trees.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Dict, Optional, Sequence, Set, Tuple

import numpy as np

from .expressions import (Comparison, Expr, Values, fluents_of, holds, simplify, substitute,
                          to_pddl)
from .model import NumericEffect, Task, bits_of
from .sequential import sequential_view

CONST = -1   # the key of the constant term in a linear form


def linear(expr: Expr) -> Optional[Dict[int, float]]:
    """``expr`` as ``{fluent: coefficient, CONST: constant}``, or None when it is not linear."""
    tag = expr[0]
    if tag == "c":
        return {CONST: float(expr[1])}
    if tag == "f":
        return {int(expr[1]): 1.0}
    if tag == "neg":
        inner = linear(expr[1])
        return None if inner is None else {k: -v for k, v in inner.items()}
    left, right = linear(expr[1]), linear(expr[2])
    if left is None or right is None:
        return None
    if tag in ("+", "-"):
        sign = 1.0 if tag == "+" else -1.0
        out = dict(left)
        for k, v in right.items():
            out[k] = out.get(k, 0.0) + sign * v
        return {k: v for k, v in out.items() if v != 0.0 or k == CONST}
    constant = {CONST}
    if tag == "*":
        if set(left) <= constant:
            factor, other = left.get(CONST, 0.0), right
        elif set(right) <= constant:
            factor, other = right.get(CONST, 0.0), left
        else:
            return None
        return {k: factor * v for k, v in other.items() if factor * v != 0.0 or k == CONST}
    if tag == "/" and set(right) <= constant and right.get(CONST, 0.0) != 0.0:
        d = right[CONST]
        return {k: v / d for k, v in left.items()}
    return None


def from_linear(form: Dict[int, float]) -> Expr:
    """The canonical expression of a linear form: fluent terms by index, then the constant;
    ``2 - g`` is ``("-", ("c", 2), ("f", g))``."""
    terms = [(k, v) for k, v in sorted(form.items()) if k != CONST and v != 0.0]
    constant = form.get(CONST, 0.0)
    expr: Optional[Expr] = None
    if constant != 0.0 or not terms:
        expr = ("c", float(constant))
    for k, v in terms:
        term = ("f", k) if abs(v) == 1.0 else ("*", ("c", float(abs(v))), ("f", k))
        if expr is None:
            expr = term if v > 0 else ("neg", term)
        else:
            expr = ("+" if v > 0 else "-", expr, term)
    assert expr is not None  # the constant when there are no terms
    return expr


def normal(expr: Expr) -> Expr:
    """The canonical form of a linear expression; others with constants folded."""
    form = linear(expr)
    return simplify(expr) if form is None else from_linear(form)


@dataclass(frozen=True, eq=False)
class MacroAction:
    """A sequence of sequential-view actions as one action (bitsets over the task's
    propositions; numeric conditions and effects over the state before the macro).

    ``steps`` are the ground actions it expands to, in order; ``name`` joins their names."""

    name: str
    steps: Tuple[int, ...]
    pre_pos: int
    pre_neg: int
    num_pre: Tuple[Comparison, ...]
    add: int
    delete: int
    num_eff: Tuple[NumericEffect, ...]

    def applicable(self, props: int, values: Values) -> bool:
        return (props & self.pre_pos) == self.pre_pos and not props & self.pre_neg \
            and all(holds(c, values) for c in self.num_pre)

    def apply(self, props: int, values: np.ndarray) -> Tuple[int, np.ndarray]:
        props = (props & ~self.delete) | self.add
        new = values.copy()
        for eff in self.num_eff:
            new[eff.fluent] = eff.apply(values[eff.fluent], values)
        return props, new

    def values_after(self) -> Dict[int, Expr]:
        """Each fluent the macro writes, as an expression over the state before it."""
        out = {}
        for eff in self.num_eff:
            if eff.kind == "assign":
                out[eff.fluent] = eff.expr
            else:
                out[eff.fluent] = ("+" if eff.kind == "increase" else "-", ("f", eff.fluent),
                                   eff.expr)
        return out

    def fluents_read(self) -> frozenset:
        read: Set[int] = set()
        for _, left, right in self.num_pre:
            read |= fluents_of(left) | fluents_of(right)
        for eff in self.num_eff:
            read |= fluents_of(eff.expr)
        return frozenset(read)


def _effect(fluent: int, value: Expr) -> NumericEffect:
    """The effect that gives ``fluent`` the value ``value`` (over the state before): an
    increase (or decrease) when ``value - fluent`` does not read the fluent, else assign."""
    form = linear(value)
    if form is not None and form.get(fluent, 0.0) == 1.0:
        delta = {k: v for k, v in form.items() if k != fluent}
        amount = from_linear(delta)
        if all(v <= 0.0 for k, v in delta.items()) and any(v < 0 for v in delta.values()):
            return NumericEffect(fluent, "decrease", from_linear({k: -v for k, v in
                                                                   delta.items()}))
        return NumericEffect(fluent, "increase", amount)
    return NumericEffect(fluent, "assign", normal(value))


def _comparison(cmp: Comparison, env: Dict[int, Expr]) -> Comparison:
    op, left, right = cmp
    return (op, normal(substitute(left, env)), normal(substitute(right, env)))


def as_macro(task: Task, action: int) -> MacroAction:
    """The one-step macro of a ground action (its sequential view)."""
    s = sequential_view(task)[action]
    return MacroAction(task.actions[action].name, (action,), s.pre_pos_bits, s.pre_neg_bits,
                       tuple(_comparison(c, {}) for c in s.num_pre), s.add_bits,
                       s.delete_bits, tuple(_effect(e.fluent, v) for e, v in
                                            zip(s.num_eff, _values(s.num_eff))))


def _values(effects: Sequence[NumericEffect]):
    for eff in effects:
        if eff.kind == "assign":
            yield eff.expr
        else:
            yield ("+" if eff.kind == "increase" else "-", ("f", eff.fluent), eff.expr)


def compose(a: MacroAction, b: MacroAction) -> Optional[MacroAction]:
    """Algorithm 1: the macro of ``a`` then ``b``; None when ``b`` needs a fact ``a`` deletes
    (or needs false a fact ``a`` adds)."""
    if b.pre_pos & a.delete & ~a.add or b.pre_neg & a.add:
        return None
    pre_pos = a.pre_pos | (b.pre_pos & ~a.add)
    pre_neg = a.pre_neg | (b.pre_neg & ~a.delete)
    if pre_pos & pre_neg:
        return None
    after_a = a.values_after()
    num_pre = a.num_pre + tuple(_comparison(c, after_a) for c in b.num_pre)
    final = dict(after_a)
    for f, value in b.values_after().items():
        final[f] = substitute(value, after_a)
    effects = tuple(_effect(f, final[f]) for f in sorted(final))
    add = (a.add & ~b.delete) | b.add
    delete = ((a.delete & ~b.add) | b.delete) & ~add
    return MacroAction(f"{a.name}{b.name}", a.steps + b.steps, pre_pos, pre_neg,
                       _unique(num_pre), add, delete, effects)


def _unique(conditions: Sequence[Comparison]) -> Tuple[Comparison, ...]:
    seen, out = set(), []
    for c in conditions:
        key = repr(c)
        if key not in seen:
            seen.add(key)
            out.append(c)
    return tuple(out)


def build_macro(task: Task, steps: Sequence[int]) -> Optional[MacroAction]:
    """The macro of a non-empty sequence of ground actions (None when infeasible)."""
    if not steps:
        raise ValueError("a macro needs at least one action")
    macro = as_macro(task, steps[0])
    for a in steps[1:]:
        composed = compose(macro, as_macro(task, a))
        if composed is None:
            return None
        macro = composed
    return macro


def bind(macro: MacroAction, constant: Sequence[int], values: Sequence[float]
         ) -> Optional[MacroAction]:
    """The macro for a repair task in which the fluents ``constant`` keep ``values``: numeric
    conditions over those fluents only are evaluated, dropped when they hold; None when one
    fails (the sequence cannot be executed in this task)."""
    fixed = set(int(f) for f in constant)
    kept = []
    for c in macro.num_pre:
        _, left, right = c
        if (fluents_of(left) | fluents_of(right)) <= fixed:
            if not holds(c, values):
                return None
            continue
        kept.append(c)

    return replace(macro, num_pre=tuple(kept))


def describe(macro: MacroAction, task: Task) -> str:
    """Human-readable summary (for messages and the README's examples)."""
    names = task.fluents
    pre = [task.propositions[i] for i in bits_of(macro.pre_pos)]
    pre += [f"(not {task.propositions[i]})" for i in bits_of(macro.pre_neg)]
    pre += [to_pddl(c, names) for c in macro.num_pre]
    eff = [task.propositions[i] for i in bits_of(macro.add)]
    eff += [f"(not {task.propositions[i]})" for i in bits_of(macro.delete)]
    eff += [f"({e.kind} {names[e.fluent]} {to_pddl(e.expr, names)})" for e in macro.num_eff]
    return f"{macro.name}\n  pre: {' '.join(pre)}\n  eff: {' '.join(eff)}"


__all__ = ["CONST", "MacroAction", "as_macro", "bind", "build_macro", "compose", "describe",
           "from_linear", "linear", "normal", "substitute"]
