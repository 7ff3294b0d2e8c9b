"""The sequential (classical) view of a temporal task.

Each durative action becomes one instantaneous action whose conditions and effects merge its
snap actions (paper 002 and 003 repair sequential plans):

- conditions: at-start, plus over-all and at-end conditions not achieved by the start effects;
- effects: the start effects, then the end effects (an end add wins over a start delete);
- numeric effects composed by substitution: an end effect reads the fluents as the start
  effects left them, e.g. ``decrease f 3`` at start then ``increase f (f * 2)`` at end gives
  ``assign f ((f - 3) + ((f - 3) * 2))``.

Over-all and at-end *numeric* conditions are checked in the state before the action: exact
unless the action's own start effects change the fluents they read (not the case in the shipped
domains).

Re-timing an action sequence back into a time-triggered plan is one layer up, in
:func:`planexec_env.plans.retiming.retime` (the plan type lives in ``plans/``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Dict, Sequence, Set, Tuple

import numpy as np

from .expressions import Comparison, Expr, Values, fluents_of, holds, simplify, substitute
from .model import NumericEffect, Task, bitset, derived, index_array


@dataclass(frozen=True, eq=False)
class SequentialAction:
    """A durative action seen as one instantaneous action (fields as :class:`SnapAction`)."""

    index: int  # the GroundAction it stands for
    name: str
    pre_pos: np.ndarray
    pre_neg: np.ndarray
    add: np.ndarray
    delete: np.ndarray
    num_pre: Tuple[Comparison, ...]
    num_eff: Tuple[NumericEffect, ...]
    if TYPE_CHECKING:  # set by __post_init__, not dataclass fields (declared for mypy only)
        pre_pos_bits: int = field(init=False)
        pre_neg_bits: int = field(init=False)
        add_bits: int = field(init=False)
        delete_bits: int = field(init=False)
        fluents_read: frozenset = field(init=False)
        fluents_written: frozenset = field(init=False)

    def __post_init__(self) -> None:
        for name in ("pre_pos", "pre_neg", "add", "delete"):
            object.__setattr__(self, f"{name}_bits", bitset(getattr(self, name)))
        read: Set[int] = set()
        for _, left, right in self.num_pre:
            read |= fluents_of(left) | fluents_of(right)
        for eff in self.num_eff:
            read |= fluents_of(eff.expr)
        object.__setattr__(self, "fluents_read", frozenset(read))
        object.__setattr__(self, "fluents_written", frozenset(e.fluent for e in self.num_eff))

    def applicable(self, props: int, values: Values) -> bool:
        return (props & self.pre_pos_bits) == self.pre_pos_bits \
            and not (props & self.pre_neg_bits) and all(holds(c, values) for c in self.num_pre)

    def apply(self, props: int, values: np.ndarray) -> Tuple[int, np.ndarray]:
        props = (props & ~self.delete_bits) | self.add_bits
        if self.num_eff:
            new = values.copy()
            for eff in self.num_eff:
                new[eff.fluent] = eff.apply(values[eff.fluent], values)
            values = new
        return props, values

    def depends_on(self, other: "SequentialAction") -> bool:
        """Whether the two actions touch a common proposition or fluent (so cannot commute)."""
        mine = self.pre_pos_bits | self.pre_neg_bits | self.add_bits | self.delete_bits
        theirs = other.pre_pos_bits | other.pre_neg_bits | other.add_bits | other.delete_bits
        if (self.add_bits | self.delete_bits) & theirs or \
                (other.add_bits | other.delete_bits) & mine:
            return True
        return bool(self.fluents_written & (other.fluents_read | other.fluents_written)
                    or other.fluents_written & self.fluents_read)


def _effect_value(eff: NumericEffect, current: Expr, env: Dict[int, Expr]) -> Expr:
    amount = substitute(eff.expr, env)
    if eff.kind == "assign":
        return amount
    return simplify(("+" if eff.kind == "increase" else "-", current, amount))


def _merge(task: Task, action) -> SequentialAction:
    start, end = action.start, action.end
    if end is None:
        return SequentialAction(action.index, action.name, start.pre_pos, start.pre_neg,
                                start.add, start.delete, start.num_pre, start.num_eff)
    s_add, s_del = set(start.add.tolist()), set(start.delete.tolist())
    e_add, e_del = set(end.add.tolist()), set(end.delete.tolist())
    later_pos = set(action.inv_pos.tolist()) | set(end.pre_pos.tolist())
    later_neg = set(action.inv_neg.tolist()) | set(end.pre_neg.tolist())
    pre_pos = set(start.pre_pos.tolist()) | (later_pos - s_add)
    pre_neg = set(start.pre_neg.tolist()) | (later_neg - s_del)
    add = (s_add - e_del) | e_add
    delete = ((s_del - e_add) | e_del) - add
    after_start: Dict[int, Expr] = {}
    for eff in start.num_eff:
        after_start[eff.fluent] = _effect_value(eff, ("f", eff.fluent), {})
    final = dict(after_start)
    for eff in end.num_eff:
        final[eff.fluent] = _effect_value(eff, after_start.get(eff.fluent, ("f", eff.fluent)),
                                          after_start)
    effects = []
    for f in sorted(final):
        only = [e for e in start.num_eff + end.num_eff if e.fluent == f]
        if len(only) == 1 and not (only[0] in end.num_eff and
                                   fluents_of(only[0].expr) & set(after_start)):
            effects.append(only[0])
        else:
            effects.append(NumericEffect(f, "assign", simplify(final[f])))
    return SequentialAction(action.index, action.name, index_array(pre_pos),
                            index_array(pre_neg), index_array(add), index_array(delete),
                            start.num_pre + action.inv_num + end.num_pre, tuple(effects))


def sequential_view(task: Task) -> Tuple[SequentialAction, ...]:
    """One SequentialAction per ground action of ``task``, same indices."""
    return derived(task, "_sequential", lambda t: tuple(_merge(t, a) for a in t.actions))


def simulate(task: Task, actions: Sequence[int]) -> Tuple[bool, int, np.ndarray, int]:
    """Applies ground actions in sequence from the initial state (TILs ignored).

    Returns (all applicable, final proposition bits, final values, index of the first
    inapplicable action or -1).
    """
    view = sequential_view(task)
    props, values = task.init_bits(), task.init_values.copy()
    for k, a in enumerate(actions):
        if not view[a].applicable(props, values):
            return False, props, values, k
        props, values = view[a].apply(props, values)
    return True, props, values, -1


def reaches_goal(task: Task, actions: Sequence[int], props: int, values) -> bool:
    """Whether ``actions`` apply in sequence from ``props``/``values`` and end in a goal
    state (TILs ignored)."""
    view = sequential_view(task)
    values = np.array(values, dtype=float)
    for a in actions:
        if not view[a].applicable(props, values):
            return False
        props, values = view[a].apply(props, values)
    return task.goal_reached(props, values)
