"""Mapping plan steps onto a Task, and separating mutex happenings by epsilon.

PDDL2.1 requires two mutex happenings to be at least epsilon apart. Planners disagree on the
epsilon (LPG uses 0.0003, Kairos and POPF 0.001) and papers print plans without it (the running
example of paper 000 starts ``ask_unload`` at the very time ``goto`` ends). :func:`separate`
shifts steps forward, never backward, until every pair of dependent happenings, in the order
the plan gives them, is at least epsilon apart. Happenings at the same time are ordered ends
before starts, then by plan order.
"""

from __future__ import annotations

from typing import Dict, List, Tuple, cast

from ..task.expressions import fluents_of
from ..task.model import GroundAction, SnapAction, Task, bitset, derived
from ..plans.time_triggered import PlanStep, TimeTriggeredPlan, round_time

DEFAULT_EPSILON = 0.001


def ground_steps(task: Task, plan: TimeTriggeredPlan) -> List[GroundAction]:
    """The ground action of each step, in plan order; KeyError naming an unknown step."""
    return [task.action(s.action, s.args) for s in plan.steps]


class Footprint:
    """What one happening reads and writes, as bitsets and fluent sets; two happenings are
    mutex (PDDL2.1: they must be epsilon apart) when one :meth:`interferes` with the other."""

    __slots__ = ("pos", "neg", "read", "add", "delete", "written")

    @classmethod
    def literal(cls, prop: int) -> "Footprint":
        """A timed initial literal's happening: it sets or clears ``prop``."""
        out = cls.__new__(cls)
        out.pos = out.neg = 0
        out.add = out.delete = 1 << prop
        out.read = out.written = frozenset()
        return out

    def __init__(self, action: GroundAction, snap: SnapAction):
        self.pos = snap.pre_pos_bits | bitset(action.inv_pos)
        self.neg = snap.pre_neg_bits | bitset(action.inv_neg)
        read = set(snap.fluents_read())
        for _, left, right in action.inv_num:
            read |= fluents_of(left) | fluents_of(right)
        self.read = frozenset(read)
        self.add, self.delete = snap.add_bits, snap.delete_bits
        self.written = snap.fluents_written()

    def interferes(self, other: "Footprint") -> bool:
        touched, touched_other = self.add | self.delete, other.add | other.delete
        if touched & (other.pos | other.neg) or touched_other & (self.pos | self.neg):
            return True
        if self.add & other.delete or other.add & self.delete:
            return True
        return bool(self.written & (other.read | other.written) or other.written & self.read)


class _Mutexes:
    """A task's happening footprints and their pairwise interference, computed on demand and
    kept (per task: the hot path of every repair maps a plan onto the task)."""

    def __init__(self, task: Task):
        self.task = task
        self.footprints: Dict[Tuple[int, bool], Footprint] = {}
        self.pairs: Dict[Tuple[tuple, tuple], bool] = {}

    @classmethod
    def of(cls, task: Task) -> "_Mutexes":
        return derived(task, "_mutexes", cls)

    def footprint(self, action: GroundAction, end: bool) -> Footprint:
        key = (action.index, end)
        found = self.footprints.get(key)
        if found is None:
            # the end is asked for only of durative actions (``action.end`` not None)
            snap = cast(SnapAction, action.end) if end else action.start
            found = self.footprints[key] = Footprint(action, snap)
        return found

    def interferes(self, a: tuple, b: tuple) -> bool:
        """Whether happenings ``a`` and ``b`` (``(action index, is end)``) are mutex."""
        key = (a, b) if a <= b else (b, a)
        found = self.pairs.get(key)
        if found is None:
            found = self.pairs[key] = self.footprints[a].interferes(self.footprints[b])
        return found


def separate(task: Task, plan: TimeTriggeredPlan, epsilon: float = DEFAULT_EPSILON,
             max_rounds: int = 10_000) -> TimeTriggeredPlan:
    """The plan with mutex happenings at least ``epsilon`` apart (steps only move later)."""
    actions = ground_steps(task, plan)
    steps = list(plan.steps)
    mutexes = _Mutexes.of(task)
    events = []  # (time, kind order, step, offset, happening)
    for k, (step, action) in enumerate(zip(steps, actions)):
        mutexes.footprint(action, False)
        events.append((step.start, 1, k, 0.0, (action.index, False)))
        if action.end is not None:
            mutexes.footprint(action, True)
            events.append((step.end, 0, k, step.duration or 0.0, (action.index, True)))
    events.sort(key=lambda e: (e[0], e[1], e[2]))
    constraints = []
    interferes = mutexes.interferes
    for i, (_, _, ki, oi, si) in enumerate(events):
        for _, _, kj, oj, sj in events[i + 1:]:
            if ki != kj and interferes(si, sj):
                constraints.append((ki, oi, kj, oj))
    starts = [s.start for s in steps]
    tolerance = epsilon * 1e-6
    for _ in range(max_rounds):
        moved = False
        for ki, oi, kj, oj in constraints:
            deficit = starts[ki] + oi + epsilon - (starts[kj] + oj)
            if deficit > tolerance:
                starts[kj] += deficit
                moved = True
        if not moved:
            break
    else:
        raise ValueError("cannot separate the plan's happenings: its mutex constraints form a "
                         "cycle (required concurrency between interfering happenings)")
    return TimeTriggeredPlan(tuple(PlanStep(round_time(t), s.action, s.args, s.duration)
                                   for t, s in zip(starts, steps)))
