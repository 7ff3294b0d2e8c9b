"""Plan patching: the rest of a plan mended by deleting or inserting single actions.

Most repairs in a stochastic world need one small change to the rest of the plan: a machine
that switched itself on makes the planned ``switch_machine_on`` inapplicable (delete it), one
that switched itself off makes the next ``wait_load_at_machine`` inapplicable (insert a
``switch_machine_on`` before it). :func:`patch_sequence` finds such changes on the sequential
view of the compiled task (bitsets, no planner): it runs the sequence from the current state,
and at the first step that cannot apply it tries, in a fixed order,

1. deleting that step;
2. inserting before it one ground action that applies there and achieves a missing
   positive condition (or removes a forbidden negative one), by ground-action index;

then runs on to the next step that cannot apply, and so on: an iterative-deepening search
for the fewest such changes (at most ``max_patches``) after which the sequence runs through
and reaches the goal. The answer is a function of the task, the state and the sequence
alone. It is a proposal: the repairer re-times it and keeps it only
if the validator accepts it against the repair problem (TIL deadlines included).
"""

from __future__ import annotations

from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..task.model import Task
from ..task.sequential import sequential_view


def _run(task: Task, actions: Sequence[int], props: int, values: np.ndarray
         ) -> Tuple[int, int, np.ndarray]:
    """(index of the first step that cannot apply or ``len(actions)``, the state before it)."""
    view = sequential_view(task)
    for k, a in enumerate(actions):
        if not view[a].applicable(props, values):
            return k, props, values
        props, values = view[a].apply(props, values)
    return len(actions), props, values


def _achievers(task: Task, blocked: int, props: int, values: np.ndarray) -> List[int]:
    """Ground actions applicable in (``props``, ``values``) that achieve a missing positive
    condition of ``blocked`` or remove one of its forbidden propositions."""
    view = sequential_view(task)
    need_add = view[blocked].pre_pos_bits & ~props
    need_del = view[blocked].pre_neg_bits & props
    return [a.index for a in view
            if ((a.add_bits & need_add) or (a.delete_bits & need_del))
            and a.applicable(props, values)]


def patch_sequence(task: Task, actions: Sequence[int], props: int, values,
                   max_patches: int = 3) -> Optional[Tuple[int, ...]]:
    """``actions`` with the fewest (at most ``max_patches``) single deletions or insertions at
    the step where it stops applying, so that it applies from (``props``, ``values``) and
    reaches the goal (TILs and time ignored); None when no such patch is found, or when the
    sequence needs none (the caller reuses it)."""
    values = np.array(values, dtype=float)
    current = list(actions)
    reach, before, state = _run(task, current, props, values)
    if reach == len(current):
        return None

    def search(seq: List[int], reach: int, before: int, state: np.ndarray, budget: int
               ) -> Optional[List[int]]:
        if reach == len(seq):  # ran through: ``before``/``state`` is the final state
            return seq if task.goal_reached(before, state) else None
        if budget == 0:
            return None
        blocked = seq[reach]
        for candidate in [seq[:reach] + seq[reach + 1:]] + [
                seq[:reach] + [a] + seq[reach:] for a in _achievers(task, blocked, before,
                                                                       state)]:
            got, b, s = _run(task, candidate, props, values)
            found = search(candidate, got, b, s, budget - 1)
            if found is not None:
                return found
        return None

    for budget in range(1, max_patches + 1):  # iterative deepening: the fewest changes
        found = search(current, reach, before, state, budget)
        if found is not None:
            return tuple(found)
    return None
