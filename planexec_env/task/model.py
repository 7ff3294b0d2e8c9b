"""The compiled, grounded planning task: plain data and numpy index arrays only.

Nothing here refers to unified-planning objects, so a Task pickles, hashes and is cheap
to use on the hot path (masks, observations, order extraction, simulation).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Dict, List, Optional, Sequence, Set, Tuple

import numpy as np

from .expressions import Comparison, Expr, Values, evaluate, fluents_of, holds

INDEX_DTYPE = np.int32


def index_array(indices) -> np.ndarray:
    """A sorted, duplicate-free int32 array of proposition indices."""
    return np.array(sorted(set(indices)), dtype=INDEX_DTYPE)


def bitset(indices) -> int:
    """The Python-int bitset of a collection of proposition indices."""
    bits = 0
    for i in indices:
        bits |= 1 << int(i)
    return bits


def derived(task: "Task", name: str, build):
    """``build(task)``, computed once per task and kept on it under ``name`` (what hot paths
    derive from a compiled task: its sequential view, its mutexes, ...)."""
    found = task.__dict__.get(name)
    if found is None:
        found = build(task)
        object.__setattr__(task, name, found)
    return found


def bits_of(bits: int) -> List[int]:
    """The indices set in a Python-int bitset, ascending."""
    out = []
    while bits:
        low = bits & -bits
        out.append(low.bit_length() - 1)
        bits ^= low
    return out


@dataclass(frozen=True)
class NumericEffect:
    """``fluent  kind  expr`` with kind in ``assign``, ``increase``, ``decrease``."""

    fluent: int
    kind: str
    expr: Expr

    def apply(self, old: float, values: Values) -> float:
        amount = evaluate(self.expr, values)
        if self.kind == "assign":
            return amount
        if self.kind == "increase":
            return old + amount
        return old - amount


@dataclass(frozen=True, eq=False)
class SnapAction:
    """One happening of a plan: an instantaneous action or the start or end of a durative one.

    Conditions and effects are sorted int32 index arrays into ``Task.propositions``, with
    the same sets as Python-int bitsets (``*_bits``) for O(1) subset tests.
    For a durative start, ``pre_pos``/``pre_neg`` are the at-start conditions; for an end, the
    at-end conditions. The over-all conditions live on the GroundAction.
    """

    name: str
    action: int
    kind: str  # "start", "end" or "instant"
    pre_pos: np.ndarray
    pre_neg: np.ndarray
    add: np.ndarray
    delete: np.ndarray
    num_pre: Tuple[Comparison, ...] = ()
    num_eff: Tuple[NumericEffect, ...] = ()
    pre_pos_bits: int = field(init=False, repr=False)
    pre_neg_bits: int = field(init=False, repr=False)
    add_bits: int = field(init=False, repr=False)
    delete_bits: int = field(init=False, repr=False)

    def __post_init__(self):
        for name in ("pre_pos", "pre_neg", "add", "delete"):
            object.__setattr__(self, f"{name}_bits", bitset(getattr(self, name)))

    def applicable(self, props: int, values: Values) -> bool:
        """Whether the conditions hold in a state given as a proposition bitset and values."""
        return (props & self.pre_pos_bits) == self.pre_pos_bits \
            and not (props & self.pre_neg_bits) and all(holds(c, values) for c in self.num_pre)

    def apply_props(self, props: int) -> int:
        """The proposition bitset after the effects (delete before add, as in PDDL2.1)."""
        return (props & ~self.delete_bits) | self.add_bits

    def apply_values(self, values: np.ndarray) -> np.ndarray:
        """The numeric values after the effects; all right-hand sides read the old values."""
        if not self.num_eff:
            return values
        new = values.copy()
        for eff in self.num_eff:
            new[eff.fluent] = eff.apply(values[eff.fluent], values)
        return new

    def fluents_read(self) -> frozenset:
        read: Set[int] = set()
        for cmp, left, right in self.num_pre:
            read |= fluents_of(left) | fluents_of(right)
        for eff in self.num_eff:
            read |= fluents_of(eff.expr)
        return frozenset(read)

    def fluents_written(self) -> frozenset:
        return frozenset(eff.fluent for eff in self.num_eff)


@dataclass(frozen=True, eq=False)
class GroundAction:
    """A ground action: its snap actions, over-all conditions and duration bounds.

    ``duration`` is ``(lower, upper)`` as floats when it depends on static fluents only; for
    a duration that reads changing fluents, ``duration_exprs`` holds the two expressions and
    ``duration`` is None. Instantaneous actions have ``end`` None and duration ``(0, 0)``.
    """

    index: int
    schema: str
    args: Tuple[str, ...]
    durative: bool
    start: SnapAction
    end: Optional[SnapAction]
    inv_pos: np.ndarray
    inv_neg: np.ndarray
    inv_num: Tuple[Comparison, ...]
    duration: Optional[Tuple[float, float]]
    duration_exprs: Optional[Tuple[Expr, Expr]] = None

    @property
    def name(self) -> str:
        """The action as PDDL writes it: ``(schema arg1 arg2)``."""
        return "(" + " ".join((self.schema,) + self.args) + ")"

    def duration_bounds(self, values: Values) -> Tuple[float, float]:
        """The duration interval in a state (the static interval when there is one)."""
        if self.duration is not None:
            return self.duration

        assert self.duration_exprs is not None  # set whenever duration is None
        lo, hi = self.duration_exprs
        return evaluate(lo, values), evaluate(hi, values)

    @property
    def snaps(self) -> Tuple[SnapAction, ...]:
        return (self.start,) if self.end is None else (self.start, self.end)


@dataclass(frozen=True)
class TimedLiteral:
    """A timed initial literal: at ``time``, proposition ``prop`` becomes ``value``."""

    time: float
    prop: int
    value: bool


@dataclass(frozen=True, eq=False)
class Task:
    """A grounded PDDL2.1 task compiled to index arrays.

    Attributes:
        name, domain_name: from the PDDL files.
        objects: object name -> its declared type.
        types: type name -> its parent type (None for the root ``object``).
        propositions: ground atoms as PDDL text, e.g. ``(robot_at r0 wp1)``; index = position.
        fluents: ground numeric fluents as PDDL text, e.g. ``(battery r0)``.
        static_fluents: the fluents no action changes (folded into expressions as constants).
        static_facts: the true ground atoms of predicates no action or TIL changes (folded).
        init_props: bool array over propositions; init_values: float64 over fluents (NaN when
            undefined).
        goal_pos, goal_neg, goal_num: the goal as index arrays and numeric comparisons.
        tils: timed initial literals sorted by time.
        actions: the ground actions that survived static pruning.
        metric: ``"makespan"``, ``("minimize" | "maximize", expr)`` or None.
        domain_pddl, problem_pddl: the source texts, handed to planners as they are.
        source: the two file paths (for messages only; not part of the hash).
        content_hash: sha256 of everything above but ``source``.
    """

    name: str
    domain_name: str
    objects: Dict[str, str]
    types: Dict[str, Optional[str]]
    propositions: Tuple[str, ...]
    fluents: Tuple[str, ...]
    static_fluents: Tuple[str, ...]
    static_values: Tuple[float, ...]
    init_props: np.ndarray
    init_values: np.ndarray
    goal_pos: np.ndarray
    goal_neg: np.ndarray
    goal_num: Tuple[Comparison, ...]
    tils: Tuple[TimedLiteral, ...]
    actions: Tuple[GroundAction, ...]
    metric: object
    domain_pddl: str
    problem_pddl: str
    static_facts: Tuple[str, ...] = ()
    source: Tuple[str, str] = ("", "")
    content_hash: str = field(init=False)
    if TYPE_CHECKING:  # set by _build_indices, not dataclass fields (declared for mypy only)
        prop_index: Dict[str, int] = field(init=False)
        fluent_index: Dict[str, int] = field(init=False)
        action_index: Dict[Tuple[str, Tuple[str, ...]], int] = field(init=False)
        snap_actions: Tuple[SnapAction, ...] = field(init=False)
        goal_pos_bits: int = field(init=False)
        goal_neg_bits: int = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "content_hash", hashlib.sha256(
            json.dumps(self._canonical(), sort_keys=True).encode()).hexdigest())
        self._build_indices()

    def _build_indices(self) -> None:
        object.__setattr__(self, "prop_index", {p: i for i, p in enumerate(self.propositions)})
        object.__setattr__(self, "fluent_index", {f: i for i, f in enumerate(self.fluents)})
        object.__setattr__(self, "action_index",
                           {(a.schema, a.args): a.index for a in self.actions})
        snaps: List[SnapAction] = []
        for a in self.actions:
            snaps.extend(a.snaps)
        object.__setattr__(self, "snap_actions", tuple(snaps))
        object.__setattr__(self, "goal_pos_bits", bitset(self.goal_pos))
        object.__setattr__(self, "goal_neg_bits", bitset(self.goal_neg))

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._build_indices()

    def __getstate__(self):
        drop = {"prop_index", "fluent_index", "action_index", "snap_actions",
                "goal_pos_bits", "goal_neg_bits"}
        return {k: v for k, v in self.__dict__.items() if k not in drop}

    # --- content ------------------------------------------------------------------------------

    def _canonical(self) -> dict:
        def arr(a):
            return [int(x) for x in a]

        def snap(s: SnapAction):
            return [s.name, s.kind, arr(s.pre_pos), arr(s.pre_neg), arr(s.add), arr(s.delete),
                    repr(s.num_pre), repr([(e.fluent, e.kind, e.expr) for e in s.num_eff])]

        return {
            "name": self.name, "domain": self.domain_name, "objects": self.objects,
            "types": self.types, "propositions": list(self.propositions),
            "fluents": list(self.fluents), "static": [list(self.static_fluents),
                                                      [repr(v) for v in self.static_values]],
            "init_props": arr(np.flatnonzero(self.init_props)),
            "init_values": [repr(float(v)) for v in self.init_values],
            "goal": [arr(self.goal_pos), arr(self.goal_neg), repr(self.goal_num)],
            "tils": [[repr(t.time), t.prop, t.value] for t in self.tils],
            "actions": [[a.schema, list(a.args), a.durative, [snap(s) for s in a.snaps],
                         arr(a.inv_pos), arr(a.inv_neg), repr(a.inv_num), repr(a.duration),
                         repr(a.duration_exprs)] for a in self.actions],
            "metric": repr(self.metric), "static_facts": list(self.static_facts),
        }

    # --- queries ------------------------------------------------------------------------------

    @property
    def num_props(self) -> int:
        return len(self.propositions)

    @property
    def num_fluents(self) -> int:
        return len(self.fluents)

    def action(self, schema: str, args: Sequence[str]) -> GroundAction:
        """The ground action ``(schema args...)``; KeyError naming it when it does not exist."""
        try:
            return self.actions[self.action_index[(schema.lower(), tuple(a.lower() for a in args))]]
        except KeyError:
            raise KeyError(f"no ground action ({' '.join([schema, *args])}) in task {self.name}"
                           " (unknown, or pruned because a static condition is false)") from None

    def init_bits(self) -> int:
        return bitset(np.flatnonzero(self.init_props))

    def goal_reached(self, props: int, values: Values) -> bool:
        return (props & self.goal_pos_bits) == self.goal_pos_bits \
            and not (props & self.goal_neg_bits) and all(holds(c, values) for c in self.goal_num)

    def objects_of_type(self, type_name: str) -> List[str]:
        """Objects of a type or of any of its subtypes, in declaration order."""
        def is_subtype(t):
            while t is not None:
                if t == type_name:
                    return True
                t = self.types.get(t)
            return False
        return [o for o, t in self.objects.items() if is_subtype(t)]

    def describe_props(self, bits: int) -> List[str]:
        return [self.propositions[i] for i in range(self.num_props) if bits >> i & 1]
