"""Temporal "at most one" groups: sets of propositions of which at most one holds at any time.

The candidates are the atoms of one predicate that agree on all arguments but one
(``(robot_at r0 *)``), as in :mod:`planexec_env.task.sas`, but the test is temporal (that
module's is sequential, where a durative action is one step). A candidate is a group from a
state when at most one member holds in it, no timed initial literal touches a member, and every
snap action that adds a member adds one and moves the *token*: it requires a member at the
action's start and deletes it no later than the add (at the start, or at the end when the
action also requires that member over all, so that nothing else can take it meanwhile).

Then a member holds, or one running action holds the token; only its holder can add a member
(PDDL2.1 forbids two actions deleting a condition of each other at one instant), so at most one
member holds at any time.
"""

from __future__ import annotations

from typing import FrozenSet, Tuple

from .model import Task, derived
from .sas import _candidate_groups


def _moves_the_token(task: Task, group: FrozenSet[int]) -> bool:
    for a in task.actions:
        start, end = a.start, a.end
        s_pre = group.intersection(start.pre_pos.tolist())
        s_add = group.intersection(start.add.tolist())
        s_del = group.intersection(start.delete.tolist())
        e_add = group.intersection(end.add.tolist()) if end is not None else frozenset()
        e_del = group.intersection(end.delete.tolist()) if end is not None else frozenset()
        over_all = group.intersection(a.inv_pos.tolist())
        if len(s_pre) > 1 or len(over_all) > 1:
            continue  # never applicable: two members at once
        if len(s_add) + len(e_add) > 1:
            return False
        if s_add and not (s_pre & s_del):
            return False
        if e_add and not (s_pre & s_del or s_pre & e_del & over_all):
            return False
    return True


def _token_groups(task: Task) -> Tuple[FrozenSet[int], ...]:
    """The candidates whose every action moves the token (state-independent part)."""
    return tuple(frozenset(g) for g in _candidate_groups(task).values()
                 if _moves_the_token(task, frozenset(g)))


def temporal_groups(task: Task, props: int, til_props: FrozenSet[int]
                    ) -> Tuple[FrozenSet[int], ...]:
    """The groups of ``task`` from the state ``props`` with TILs on ``til_props``: at most one
    member holds at any time from now on."""
    out = []
    for group in derived(task, "_token_groups", _token_groups):
        if group & til_props:
            continue
        if sum(1 for p in group if props >> p & 1) <= 1:
            out.append(group)
    return tuple(out)
