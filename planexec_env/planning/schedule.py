"""Mapping plan steps onto a Task, and separating mutex happenings by epsilon.

PDDL2.1 requires two mutex happenings to be at least epsilon apart. Planners disagree on the
epsilon (LPG uses 0.0003, Kairos and POPF 0.001) and papers print plans without it (the running
example of paper 000 starts ``ask_unload`` at the very time ``goto`` ends). :func:`separate`
shifts steps forward, never backward, until every pair of dependent happenings, in the order
the plan gives them, is at least epsilon apart. Happenings at the same time are ordered ends
before starts, then by plan order.
"""

from __future__ import annotations

from typing import List, Sequence, Tuple

from ..task.model import GroundAction, SnapAction, Task
from .plan import PlanStep, TimeTriggeredPlan, round_time

DEFAULT_EPSILON = 0.001


def ground_steps(task: Task, plan: TimeTriggeredPlan) -> List[GroundAction]:
    """The ground action of each step, in plan order; KeyError naming an unknown step."""
    return [task.action(s.action, s.args) for s in plan.steps]


def _conditions(action: GroundAction, snap: SnapAction) -> Tuple[int, int, frozenset]:
    from ..task.model import bitset

    pos = snap.pre_pos_bits | bitset(action.inv_pos)
    neg = snap.pre_neg_bits | bitset(action.inv_neg)
    read = set(snap.fluents_read())
    from ..task.expressions import fluents_of

    for cmp, left, right in action.inv_num:
        read |= fluents_of(left) | fluents_of(right)
    return pos, neg, frozenset(read)


def snaps_interfere(a: GroundAction, sa: SnapAction, b: GroundAction, sb: SnapAction) -> bool:
    """PDDL2.1 mutex of two happenings (Fox & Long 2003, Def. 12), counting over-all
    conditions as conditions of both the start and the end happening."""
    pos_a, neg_a, read_a = _conditions(a, sa)
    pos_b, neg_b, read_b = _conditions(b, sb)
    touched_a = sa.add_bits | sa.delete_bits
    touched_b = sb.add_bits | sb.delete_bits
    if touched_a & (pos_b | neg_b) or touched_b & (pos_a | neg_a):
        return True
    if sa.add_bits & sb.delete_bits or sb.add_bits & sa.delete_bits:
        return True
    written_a, written_b = sa.fluents_written(), sb.fluents_written()
    return bool(written_a & (read_b | written_b) or written_b & read_a)


def separate(task: Task, plan: TimeTriggeredPlan, epsilon: float = DEFAULT_EPSILON,
             max_rounds: int = 10_000) -> TimeTriggeredPlan:
    """The plan with mutex happenings at least ``epsilon`` apart (steps only move later)."""
    actions = ground_steps(task, plan)
    steps = list(plan.steps)
    events = []  # (time, kind order, step, offset, snap)
    for k, (step, action) in enumerate(zip(steps, actions)):
        events.append((step.start, 1, k, 0.0, action.start))
        if action.end is not None:
            events.append((step.end, 0, k, step.duration or 0.0, action.end))
    events.sort(key=lambda e: (e[0], e[1], e[2]))
    constraints = []
    for i, (_, _, ki, oi, si) in enumerate(events):
        for _, _, kj, oj, sj in events[i + 1:]:
            if ki != kj and snaps_interfere(actions[ki], si, actions[kj], sj):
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


def plan_with_durations(task: Task, steps: Sequence[Tuple[float, str, Sequence[str]]]
                        ) -> TimeTriggeredPlan:
    """A plan from ``(start, schema, args)`` triples, durations from the task (lower bound)."""
    out = []
    for start, schema, args in steps:
        action = task.action(schema, args)
        duration = action.duration_bounds(task.init_values)[0] if action.durative else None
        out.append(PlanStep(round_time(start), schema, tuple(args), duration))
    return TimeTriggeredPlan(tuple(out))
