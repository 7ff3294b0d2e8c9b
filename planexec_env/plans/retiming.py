"""Re-timing: a sequence of ground actions back into a time-triggered plan.

Each action starts epsilon after the end of the latest earlier action it depends on (shares a
proposition or fluent with, as condition or effect, in the sequential view of
:mod:`planexec_env.task.sequential`); independent actions run in parallel. Sound for tasks
without required concurrency. The repairs that work on the sequential view retime the action
sequence they find: the reuse and patch repairs of ``sim/repair.py``, paper 002's macro repair
and paper 003's repairing trees.
"""

from __future__ import annotations

from typing import List, Sequence

import numpy as np

from ..task.model import Task
from ..task.sequential import sequential_view
from .time_triggered import PlanStep, TimeTriggeredPlan, round_time


def retime(task: Task, actions: Sequence[int], epsilon: float = 0.001, start: float = 0.0,
           values=None) -> TimeTriggeredPlan:
    """A time-triggered plan for a sequence of ground actions (see the module docstring);
    durations are read in ``values`` (default: the initial state's) as the sequence goes."""
    view = sequential_view(task)
    values = task.init_values.copy() if values is None else np.array(values, dtype=float)
    props = task.init_bits()
    ends: List[float] = []
    steps = []
    for k, a in enumerate(actions):
        action = task.actions[a]
        begin = start
        for j in range(k):
            if view[a].depends_on(view[actions[j]]):
                begin = max(begin, ends[j] + epsilon)
        duration = action.duration_bounds(values)[0] if action.durative else 0.0
        ends.append(begin + duration)
        steps.append(PlanStep(round_time(begin), action.schema, action.args,
                              round_time(duration) if action.durative else None))
        props, values = view[a].apply(props, values)
    return TimeTriggeredPlan(tuple(steps))
