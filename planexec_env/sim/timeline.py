"""The plan the world actually ran, read back from an executor's event log.

Whatever the dispatcher did (the plan order, a re-ordering, repairs that installed new plans),
the world's ``start``/``end``/``failure`` events (:class:`~planexec_env.sim.world.WorldEvent`,
absolute times, collected in ``Executor.events`` across every plan of the episode) form one
time-triggered plan from time 0. If the executive is sound, that plan solves the task's
original problem (its initial state at time 0 and its TILs) in a world that follows the model,
which :func:`validate_executed` checks with unified-planning's validator.

    plan = executed_plan(env.executor)          # TimeTriggeredPlan, the world's floats
    check = validate_executed(env.executor)     # planning.validate.Validation

Which steps are kept:

- a durative action that started and ended: at its start time, duration = end - start;
- an instantaneous action that started and did not fail at that instant: duration None;
- left out: an action that failed (drawn failure, false at-end condition, violated over-all
  condition, an interruption: the world undid its start), a start refused because its
  conditions were false (no ``start`` event), and an action still executing when the log ends
  (no end yet: the episode was cut short).

A bail-out (paper 001) ends its action with effects that are not the action's own; such an
end is kept as a normal end, so a timeline with bail-outs does not validate against the
original domain.
"""

from __future__ import annotations

from typing import Dict, Iterable, List, Optional, Tuple, cast

from ..plans.time_triggered import PlanStep, TimeTriggeredPlan, round_time
from ..planning.validate import Validation, validate
from ..task.model import Task
from .world import WorldEvent

#: (ground action, start time, end time or None for an instantaneous action)
Interval = Tuple[int, float, Optional[float]]
#: failure reasons of starts the world refused (it logged no ``start`` event for them)
REFUSED = ("already executing", "conditions false at start")


def executed_intervals(task: Task, events: Iterable[WorldEvent]) -> List[Interval]:
    """The actions that ran to completion, as ``(action, start, end)`` in start order; ``end``
    is None for an instantaneous action (see the module docstring for what is left out)."""
    running: Dict[int, int] = {}           # durative action -> its slot in ``out``
    out: List[Optional[Interval]] = []
    last_instant: Dict[int, int] = {}      # instantaneous action -> slot of its last start
    for ev in events:
        if ev.action < 0:
            continue
        durative = task.actions[ev.action].durative
        if ev.kind == "start":
            if durative:
                running[ev.action] = len(out)
            else:
                last_instant[ev.action] = len(out)
            out.append((ev.action, ev.time, None))
        elif ev.kind == "end" and ev.action in running:
            slot = running.pop(ev.action)
            started = cast(Interval, out[slot])  # a running action's slot holds its start
            out[slot] = (ev.action, started[1], ev.time)
        elif ev.kind == "failure":
            _drop_failed(out, ev, durative, running, last_instant)
    for slot in running.values():  # still executing: no end to report
        out[slot] = None
    return [iv for iv in out if iv is not None]


def _drop_failed(out: List[Optional[Interval]], ev: WorldEvent, durative: bool,
                 running: Dict[int, int], last_instant: Dict[int, int]) -> None:
    """Removes the start a failure event undoes (none for a start the world refused)."""
    if ev.reason in REFUSED:
        return
    slot = running.pop(ev.action, None) if durative else last_instant.pop(ev.action, None)
    if slot is not None:
        out[slot] = None


def executed_plan(executor, rounded: bool = False) -> TimeTriggeredPlan:
    """The timeline the world ran in ``executor``'s episode, as a time-triggered plan from
    time 0 (absolute times, so steps of every plan the episode installed are included).

    Times are the world's floats; ``rounded=True`` rounds both ends of every step to
    :data:`~planexec_env.plans.time_triggered.TIME_DECIMALS` decimals first and takes the
    duration as their difference (so that start + duration is the rounded end exactly).
    """
    task = executor.task
    steps = [_step(task, action, start, end, rounded)
             for action, start, end in executed_intervals(task, executor.events)]
    return TimeTriggeredPlan.from_steps(steps)


def _step(task: Task, action: int, start: float, end: Optional[float],
          rounded: bool) -> PlanStep:
    ground = task.actions[action]
    if rounded:
        start = round_time(start)
        end = None if end is None else round_time(end)
    duration = None if end is None else end - start
    if rounded and duration is not None:
        duration = round_time(duration)
    return PlanStep(start, ground.schema, tuple(ground.args), duration)


def validate_executed(executor) -> Validation:
    """Whether the executed timeline (:func:`executed_plan`, rounded to 6 decimals: the
    validator works on exact fractions of the printed times) solves the task's original
    problem, by unified-planning's TimeTriggeredPlanValidator."""
    return validate(executor.task, executed_plan(executor, rounded=True))


__all__ = ["REFUSED", "Interval", "executed_intervals", "executed_plan", "validate_executed"]
