"""Greedy action elimination and left-shifting of temporal plans.

A plan found by local or greedy search often carries useless steps: a robot that drives
``m0 -> wp0 -> m0`` before it delivers. :func:`eliminate_actions` removes every step, and
then every pair of steps, whose removal leaves the plan valid (the greedy action elimination
of Fink and Yang, 1992, and Nakhost and Mueller, 2010, with pairs for the moves that only
undo each other), until no single step or pair can be removed; :func:`earliest_schedule`
then starts every step as early as the plan's partial order allows. Validity is the
caller's predicate (the planners use Kairos' validator, ~0.5 ms per check).
"""

from __future__ import annotations

from typing import Callable, Iterator, Sequence, Tuple

from ..task.model import Task
from ..plans.graph import INSTANT, START, build_plan_graph
from ..plans.stn import STN
from ..plans.time_triggered import PlanStep, TimeTriggeredPlan, round_time

Valid = Callable[[TimeTriggeredPlan], bool]


def without(plan: TimeTriggeredPlan, removed: Sequence[int]) -> TimeTriggeredPlan:
    """``plan`` without the steps at the indices ``removed`` (the others keep their times)."""
    gone = set(removed)
    return TimeTriggeredPlan(tuple(s for k, s in enumerate(plan.steps) if k not in gone))


def _first_removable(plan: TimeTriggeredPlan, valid: Valid, size: int):
    n = len(plan.steps)
    candidates: Iterator[Tuple[int, ...]]
    if size == 1:
        candidates = ((i,) for i in range(n))
    else:
        candidates = ((i, j) for i in range(n) for j in range(i + 1, n))
    for removed in candidates:
        reduced = without(plan, removed)
        if valid(reduced):
            return reduced
    return None


def eliminate_actions(plan: TimeTriggeredPlan, valid: Valid, pairs: bool = True
                      ) -> TimeTriggeredPlan:
    """``plan`` (valid) with steps removed, first singly and then in pairs, in plan order,
    while the result stays valid; no single step (and, with ``pairs``, no pair) of the
    result can be removed. Deterministic: the first removable candidate in plan order wins."""
    current = plan
    while len(current.steps) > 0:
        reduced = _first_removable(current, valid, 1)
        if reduced is None and pairs and len(current.steps) > 1:
            reduced = _first_removable(current, valid, 2)
        if reduced is None:
            return current
        current = reduced
    return current


def earliest_schedule(task: Task, plan: TimeTriggeredPlan, epsilon: float = 0.001
                      ) -> TimeTriggeredPlan:
    """``plan`` with every step started at its earliest time in the plan's graph (causal,
    interference and duration edges, TIL windows; :mod:`planexec_env.plans.graph`): the
    same order of every pair of interfering or supporting happenings, mutex happenings
    ``epsilon`` apart, no step later than before. Durations are kept."""
    if not plan.steps:
        return plan
    graph = build_plan_graph(task, plan, epsilon)
    stn = STN(graph.num_nodes, graph.constraints(after_start=True))
    if not stn.consistent:
        return plan
    starts = {int(graph.steps[n]): stn.earliest(n) for n in range(1, graph.num_nodes)
              if graph.kinds[n] in (START, INSTANT)}
    steps = [PlanStep(round_time(min(s.start, starts.get(k, s.start))), s.action, s.args,
                      s.duration) for k, s in enumerate(plan.steps)]
    return TimeTriggeredPlan.from_steps(steps)


def shorten(task: Task, plan: TimeTriggeredPlan, valid: Valid, epsilon: float = 0.001,
            pairs: bool = True, rounds: int = 3) -> TimeTriggeredPlan:
    """Action elimination and left-shifting in turn, until neither changes the plan (at most
    ``rounds`` times); every plan kept is ``valid``."""
    current = plan
    for _ in range(rounds):
        reduced = eliminate_actions(current, valid, pairs)
        shifted = earliest_schedule(task, reduced, epsilon)
        if shifted != reduced and valid(shifted):
            reduced = shifted
        if reduced == current:
            break
        current = reduced
    return current
