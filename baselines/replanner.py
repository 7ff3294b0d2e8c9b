"""Situated replanning (paper 001): replan while actions are still executing.

:class:`SituatedReplanRepairer` is the Repairer of paper 001's approach R: it does not wait
for the executing actions; it plans the replanning task Pi' of Figure 1
(:func:`planexec_env.planning.situated.situated_problem`), in which the executing actions'
end effects are TILs and their over-all conditions are protected until they end, and the
executor starts the new plan while the old actions finish. With ``wait_for_executing=True``
it is the paper's baseline B: the same task, but nothing new starts before every executing
action has ended. (``planexec_env.sim.ReplanRepairer``, which lets the actions finish and
only then plans, is the even more naive baseline the paper mentions and omits.)
"""

from __future__ import annotations

from typing import List, Sequence

from planexec_env.planning.situated import ExecutingAction, situated_problem
from planexec_env.sim.repair import (PlannerRepairer, RepairRequest, RepairResult,
                                     ReplanRepairer)
from planexec_env.task.model import Task


def executing_actions(task: Task, running: Sequence, now: float, values) -> List[ExecutingAction]:
    """``(action, start)`` pairs as :class:`ExecutingAction` with their expected ends: the
    nominal duration after the start, and not before ``now`` (an action running late is
    expected to end any moment)."""
    out = []
    for a, start in running:
        action = task.actions[a]
        nominal = action.duration_bounds(values)[0] if action.durative else 0.0
        out.append(ExecutingAction(a, start, max(start + nominal, now)))
    return out


class SituatedReplanRepairer(PlannerRepairer):
    """Replans from the dynamic initial state of Figure 1, without waiting (paper 001's R).

    Args:
        planner, time_limit, cache, epsilon, validate_plans: as
            :class:`~planexec_env.sim.repair.PlannerRepairer`.
        wait_for_executing: baseline B: the new plan starts only after every executing action
            has ended (it is still planned while they run).
        delay: the time the new plan allows for planning: its time 0 is ``now + delay`` (the
            world keeps running meanwhile). A fixed number, so that episodes stay reproducible.
    """

    needs_idle = False

    def __init__(self, planner="kairos", time_limit: float = 10.0, cache=None,
                 epsilon: float = 0.001, *, wait_for_executing: bool = False,
                 delay: float = 0.0, validate_plans=None):
        super().__init__(planner, time_limit, cache, epsilon, validate_plans)
        self.wait_for_executing = wait_for_executing
        self.delay = delay
        self.name = "situated_wait" if wait_for_executing else "situated"

    def problem(self, request: RepairRequest, extra_actions=(), extra_init=()):
        """The replanning task Pi' (or B's) for a request."""
        executing = executing_actions(request.task, request.running, request.now,
                                      request.values)
        return situated_problem(request.task, request.props, request.values, executing,
                                request.now, request.tils, delay=self.delay,
                                wait_for_executing=self.wait_for_executing,
                                extra_actions=extra_actions, extra_init=extra_init)

    def repair(self, request: RepairRequest) -> RepairResult:
        problem = self.problem(request)
        result = self.solve(request.task, problem.domain, problem.problem)
        result.origin, result.context = problem.origin, problem.context
        return result


def situated(planner="kairos", time_limit: float = 10.0, **kwargs) -> SituatedReplanRepairer:
    return SituatedReplanRepairer(planner, time_limit, **kwargs)


def situated_wait(planner="kairos", time_limit: float = 10.0,
                  **kwargs) -> SituatedReplanRepairer:
    return SituatedReplanRepairer(planner, time_limit, wait_for_executing=True, **kwargs)


class FreshReplanRepairer(ReplanRepairer):
    """Paper 000's RP repairer: the planner from scratch on every REPAIR, from the state after
    the executing actions have ended.

    :class:`~planexec_env.sim.repair.ReplanRepairer` with ``reuse=False, patch=False``: the
    rest of the current plan is never re-installed or patched first. ``prove`` stays on: when
    temporal relaxed reachability proves the goal lost (a deadline passed) the repair fails
    without calling the planner; that is a proof that no plan exists, not a plan, so it
    changes no episode that a planner call could have saved (a complete planner would say
    "unsolvable" too, only later).
    """

    name = "replan_fresh"

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("prove", True)
        super().__init__(*args, reuse=False, patch=False, **kwargs)


def replan_fresh(planner="portfolio", time_limit: float = 10.0,
                 **kwargs) -> FreshReplanRepairer:
    """The ``rp`` baseline's repairer (a factory, as ``BaselineSpec.repairer``)."""
    return FreshReplanRepairer(planner, time_limit, **kwargs)


def replan_reuse(planner="portfolio", time_limit: float = 10.0, **kwargs) -> ReplanRepairer:
    """The ``rp_reuse`` baseline's repairer: the env's default
    (:class:`~planexec_env.sim.repair.ReplanRepairer`, reuse and patch first), named
    ``"replan"`` as the default is, so that an env that has it keeps its own."""
    return ReplanRepairer(planner, time_limit, **kwargs)


__all__ = ["FreshReplanRepairer", "SituatedReplanRepairer", "executing_actions",
           "replan_fresh", "replan_reuse", "situated", "situated_wait"]
