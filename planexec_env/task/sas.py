"""Multi-valued state variables (SAS+) for the sequential view of a task (paper 003, section 4).

A state variable is either a *mutex group* found by invariant analysis, whose values are the
group's propositions plus ``<none>`` (no member holds), or a *binary* variable
(``true``/``false``) for a proposition no group covers. Every value of every variable is a
*fluent* ``<v, p>`` with an id; a partial state is a Python-int bitset over fluent ids, a full
state has exactly one fluent per variable.

Invariant analysis (a grounded form of Helmert's monotonicity test): the candidate groups are
the atoms of one predicate that agree on all arguments but one (``(at rover0 *)``). A
candidate is an invariant "at most one holds" when at most one member holds initially and every
action of the sequential view (:mod:`planexec_env.task.sequential`) that adds a member adds one
and requires-and-deletes the member that held, and every action that deletes a member requires
one. Candidates with an atom no action changes, or touched by TILs, negative conditions or
negative goals, stay binary. Groups are
taken largest first and are disjoint.

Those rules make the translation exact: an action's preconditions and effects on a group are one
fluent each (``v := member`` when it adds one, ``v := <none>`` when it deletes the member it
requires), so regressing a partial state through an action (:func:`regress`) is sound for the
propositional part. Numeric conditions and effects are not variables: callers check plans built
from regression by simulation.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .model import Task, bits_of, bitset
from .sequential import sequential_view

NONE = "<none>"


@dataclass(frozen=True)
class StateVariable:
    """A multi-valued variable.

    Attributes:
        name: ``(at rover0 *)`` for a group, the proposition for a binary variable.
        values: the value names: member propositions (and ``<none>``), or ``true``/``false``.
        fluents: the fluent id of each value.
        binary: whether this is a binary variable of one proposition.
    """

    name: str
    values: Tuple[str, ...]
    fluents: Tuple[int, ...]
    binary: bool

    @property
    def size(self) -> int:
        return len(self.values)


@dataclass(frozen=True, eq=False)
class MVAction:
    """An action over state variables: preconditions and effects as fluent bitsets, and the
    variable masks (all fluents of the variables they mention) that conflict tests use."""

    index: int          # the ground action
    name: str
    pre: int
    eff: int
    pre_vars: int       # all fluents of the variables in ``pre``
    eff_vars: int       # all fluents of the variables in ``eff``
    numeric: bool       # has numeric conditions or effects (not regressed: check by simulation)
    modifies: Tuple[int, ...]   # the variables it changes


def _split(prop: str) -> Tuple[str, Tuple[str, ...]]:
    words = prop.strip("()").split()
    return words[0], tuple(words[1:])


def _candidate_groups(task: Task) -> Dict[Tuple[str, int, Tuple[str, ...]], List[int]]:
    groups: Dict[Tuple[str, int, Tuple[str, ...]], List[int]] = defaultdict(list)
    for i, prop in enumerate(task.propositions):
        pred, args = _split(prop)
        for j in range(len(args)):
            groups[(pred, j, args[:j] + args[j + 1:])].append(i)
    return {k: v for k, v in groups.items() if len(v) >= 2}


def _is_invariant(group: int, init: int, seq, excluded: int, changed: int) -> bool:
    if group & excluded or group & ~changed or bin(group & init).count("1") > 1:
        return False
    for a in seq:
        pre = a.pre_pos_bits & group
        if bin(pre).count("1") > 1:
            continue  # never applicable
        added, deleted = a.add_bits & group, a.delete_bits & group
        if added:
            if bin(added).count("1") > 1 or not pre:
                return False
            if pre != added and not pre & a.delete_bits:
                return False
        elif deleted and not pre:
            return False
    return True


class MultiValuedTask:
    """The sequential view of ``task`` over multi-valued state variables.

    Attributes:
        task: the compiled task.
        variables: the state variables; ``fluent_var[f]`` is the variable of fluent ``f``.
        fluent_names: ``(at rover0 *) = (at rover0 waypoint1)``-style names, for messages.
        var_masks: per variable, the bitset of its fluents.
        actions: one :class:`MVAction` per ground action (same indices; ``None`` when the
            action can never apply, e.g. two values of one variable required).
        goal: the goal as a partial state (propositional part).
        achievers: fluent id -> the actions with that fluent among their effects.
    """

    def __init__(self, task: Task):
        self.task = task
        seq = sequential_view(task)
        excluded = bitset(t.prop for t in task.tils) | task.goal_neg_bits
        for a in seq:
            excluded |= a.pre_neg_bits
        init = task.init_bits()
        changed = 0
        for a in seq:
            changed |= a.add_bits | a.delete_bits
        candidates = sorted(_candidate_groups(task).items(),
                            key=lambda kv: (-len(kv[1]), kv[0]))
        covered = 0
        var_of_prop: Dict[int, int] = {}
        variables: List[StateVariable] = []
        fluent_var: List[int] = []
        fluent_names: List[str] = []
        prop_fluent: Dict[int, int] = {}     # proposition -> the fluent "it holds"
        false_fluent: Dict[int, int] = {}    # binary proposition -> the fluent "it is false"
        self.none_fluent: Dict[int, int] = {}    # group variable -> its <none> fluent

        def add_variable(name, values, binary):
            ids = tuple(range(len(fluent_var), len(fluent_var) + len(values)))
            v = len(variables)
            variables.append(StateVariable(name, tuple(values), ids, binary))
            for f, value in zip(ids, values):
                fluent_var.append(v)
                fluent_names.append(f"{name} = {value}" if not binary else
                                    (name if value == "true" else f"(not {name})"))
            return v, ids

        for (pred, j, rest), members in candidates:
            bits = bitset(members)
            if bits & covered or not _is_invariant(bits, init, seq, excluded, changed):
                continue
            covered |= bits
            names = [task.propositions[m] for m in members]
            label = "(" + " ".join([pred, *rest[:j], "*", *rest[j:]]) + ")"
            v, ids = add_variable(label, names + [NONE], False)
            for m, f in zip(members, ids):
                var_of_prop[m] = v
                prop_fluent[m] = f
            self.none_fluent[v] = ids[-1]
        for p in range(task.num_props):
            if not covered >> p & 1:
                v, (t, f) = add_variable(task.propositions[p], ("true", "false"), True)
                var_of_prop[p] = v
                prop_fluent[p] = t
                false_fluent[p] = f
        self.variables = tuple(variables)
        self.fluent_var = np.array(fluent_var, dtype=np.int32)
        self.fluent_names = tuple(fluent_names)
        self.var_masks = tuple(bitset(var.fluents) for var in variables)
        self._var_of_prop = var_of_prop
        self._prop_fluent = prop_fluent
        self._false_fluent = false_fluent
        self._default = 0           # every variable at <none> / false
        for v, var in enumerate(variables):
            self._default |= 1 << (var.fluents[1] if var.binary else self.none_fluent[v])
        self.actions = tuple(self._translate(a) for a in seq)
        goal = self._conditions(task.goal_pos_bits, task.goal_neg_bits)
        if goal is None:
            raise ValueError(f"task {task.name}: the goal asks for two values of one variable")
        self.goal = goal
        self.achievers: Dict[int, Tuple[int, ...]] = {}
        lists: Dict[int, List[int]] = defaultdict(list)
        for mv_action in self.actions:
            if mv_action is not None:
                for f in bits_of(mv_action.eff):
                    lists[f].append(mv_action.index)
        self.achievers = {f: tuple(v) for f, v in lists.items()}

    # --- translation -------------------------------------------------------------------------

    def _conditions(self, pos: int, neg: int) -> Optional[int]:
        bits, seen = 0, set()
        for p in bits_of(pos):
            v = self._var_of_prop[p]
            if v in seen:
                return None
            seen.add(v)
            bits |= 1 << self._prop_fluent[p]
        for p in bits_of(neg):  # binary variables only (groups exclude negative conditions)
            v = self._var_of_prop[p]
            if v in seen:
                return None
            seen.add(v)
            bits |= 1 << self._false_fluent[p]
        return bits

    def _translate(self, a) -> Optional[MVAction]:
        pre = self._conditions(a.pre_pos_bits, a.pre_neg_bits)
        if pre is None:
            return None
        eff, changed = 0, set()
        for p in bits_of(a.add_bits):
            eff |= 1 << self._prop_fluent[p]
            changed.add(self._var_of_prop[p])
        for p in bits_of(a.delete_bits):
            v = self._var_of_prop[p]
            if v in changed:
                continue
            if self.variables[v].binary:
                eff |= 1 << self._false_fluent[p]
                changed.add(v)
            elif pre >> self._prop_fluent[p] & 1:  # deletes the member it requires
                eff |= 1 << self.none_fluent[v]
                changed.add(v)
        return MVAction(a.index, a.name, pre, eff, self.vars_mask(pre), self.vars_mask(eff),
                        bool(a.num_pre or a.num_eff), tuple(sorted(changed)))

    # --- states ------------------------------------------------------------------------------

    def vars_mask(self, partial: int) -> int:
        """All fluents of the variables that ``partial`` assigns."""
        mask = 0
        for f in bits_of(partial):
            mask |= self.var_masks[self.fluent_var[f]]
        return mask

    def variables_of(self, partial: int) -> List[int]:
        return sorted({int(self.fluent_var[f]) for f in bits_of(partial)})

    def state(self, props: int) -> int:
        """The full state (one fluent per variable) of a proposition bitset (a state that
        breaks an invariant, e.g. after an exogenous change, is read with its last member)."""
        bits = self._default
        for p in bits_of(props):
            v = self._var_of_prop[p]
            bits = (bits & ~self.var_masks[v]) | (1 << self._prop_fluent[p])
        return bits

    def props_of(self, partial: int) -> Tuple[int, int]:
        """(propositions required true, propositions required false) of a partial state;
        ``<none>`` requires every member false."""
        pos = neg = 0
        for f in bits_of(partial):
            v = self.variables[self.fluent_var[f]]
            k = v.fluents.index(f)
            if v.binary:
                p = self.task.prop_index[v.name]
                if k == 0:
                    pos |= 1 << p
                else:
                    neg |= 1 << p
            elif v.values[k] == NONE:
                for value in v.values[:-1]:
                    neg |= 1 << self.task.prop_index[value]
            else:
                pos |= 1 << self.task.prop_index[v.values[k]]
        return pos, neg

    def describe(self, partial: int) -> List[str]:
        return [self.fluent_names[f] for f in bits_of(partial)]


def conflict(a: int, a_vars: int, b: int) -> bool:
    """Paper 003's Phi: some variable has one value in partial state ``a`` (whose variable mask
    is ``a_vars``) and another in ``b``."""
    return bool(b & a_vars & ~a)


def regress(goal: int, action: MVAction) -> int:
    """Eq. (1): ``Gamma(G, a) = (G \\ eff(a)) | pre(a)``."""
    return (goal & ~action.eff) | action.pre


def relevant(goal: int, action: MVAction, expandable: int = -1) -> Optional[int]:
    """Definition 3: the regressed partial state when ``action`` is relevant to ``goal`` (it
    achieves a fluent of ``goal`` within ``expandable``, its effects do not conflict with
    ``goal`` and its preconditions do not conflict with the rest of ``goal``), else None."""
    if not goal & action.eff & expandable or conflict(action.eff, action.eff_vars, goal):
        return None
    kept = goal & ~action.eff
    if conflict(action.pre, action.pre_vars, kept):
        return None
    return kept | action.pre


def regressed_plan(mv: MultiValuedTask, plan: Sequence[int],
                   goal: Optional[int] = None) -> List[int]:
    """Definition 2: ``[G_0, ..., G_n]`` for the ground actions ``plan`` (``G_n`` = the goal)."""
    states = [mv.goal if goal is None else goal]
    for a in reversed(plan):
        action = mv.actions[a]
        if action is None:
            raise ValueError(f"action {mv.task.actions[a].name} can never be applied")
        states.append(regress(states[-1], action))
    return states[::-1]


__all__ = ["MVAction", "MultiValuedTask", "NONE", "StateVariable", "conflict", "regress",
           "regressed_plan", "relevant"]
