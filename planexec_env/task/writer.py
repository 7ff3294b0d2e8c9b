"""Writing a PDDL problem for a state of a compiled Task (the replanning problem)."""

from __future__ import annotations

from typing import Dict, Iterable, List, Optional, Tuple

import numpy as np

from .expressions import Values, to_pddl
from .model import Task, derived


def number_literal(x: float) -> str:
    """A number as PDDL reads it: integers plain, others the shortest decimal that reads back
    as the same float, never with an exponent (``1e-05`` is not a PDDL number); non-finite
    values as ``repr`` (no planner reads them, so the planner's error names them)."""
    x = float(x)
    if not np.isfinite(x):
        return repr(x)
    if x.is_integer():
        return str(int(x))
    return np.format_float_positional(x, trim="-")


def _static_init(task: Task) -> list:
    """The init lines no state changes: static facts and static fluents (kept per task: every
    repair problem of an episode repeats them)."""
    return derived(task, "_static_init", lambda t: list(t.static_facts) + [
        f"(= {f} {number_literal(v)})"
        for f, v in zip(t.static_fluents, t.static_values) if not np.isnan(v)])


def problem_text(task: Task, props: int, values: Values, *,
                 tils: Iterable[Tuple[float, int, bool]] = (), name: Optional[str] = None,
                 extra_init: Iterable[str] = (), extra_goals: Iterable[str] = (),
                 constants: Iterable[str] = (), metric: bool = True) -> str:
    """The task's problem with ``props``/``values`` as the initial state.

    ``tils`` are ``(time, prop, value)`` relative to the new initial state (the caller drops
    past ones and shifts the rest). The goal and the metric are the task's, plus
    ``extra_goals``; ``constants`` are objects the domain declares; ``metric=False`` leaves
    the metric out.
    """
    by_type: Dict[str, List[str]] = {}
    constants = set(constants)   # declared by the domain (``:constants``), not again here
    for obj, typ in task.objects.items():
        if obj in constants:
            continue
        by_type.setdefault(typ, []).append(obj)
    objects = "\n    ".join(f"{' '.join(objs)} - {typ}" for typ, objs in by_type.items())
    init = [task.propositions[i] for i in range(task.num_props) if props >> i & 1]
    init += _static_init(task)
    init += [f"(= {f} {number_literal(v)})"
             for f, v in zip(task.fluents, values) if not np.isnan(v)]
    for t, p, value in tils:
        atom = task.propositions[p]
        init.append(f"(at {number_literal(t)} {atom if value else f'(not {atom})'})")
    init += list(extra_init)
    goals = [task.propositions[i] for i in task.goal_pos]
    goals += [f"(not {task.propositions[i]})" for i in task.goal_neg]
    goals += [to_pddl(c, task.fluents) for c in task.goal_num]
    goals += list(extra_goals)
    metric_text = ""
    if metric and task.metric == "makespan":
        metric_text = "\n  (:metric minimize (total-time))"
    elif metric and isinstance(task.metric, tuple):
        metric_text = (f"\n  (:metric {task.metric[0]} "
                       f"{to_pddl(task.metric[1], task.fluents)})")
    init_text = "\n    ".join(init)
    return (f"(define (problem {name or task.name})\n  (:domain {task.domain_name})\n"
            f"  (:objects\n    {objects})\n  (:init\n    {init_text})\n"
            f"  (:goal (and {' '.join(goals)})){metric_text})\n")
