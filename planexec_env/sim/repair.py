"""The Repairer contract (DESIGN.md) and the plain replanner.

A Repairer takes the task, the observed state, the executing actions with their start
times, the current plan and the clock, and returns a new plan (times relative to ``now``) or
says why not.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import List, Optional, Protocol, Tuple

import numpy as np

from ..planning import PlanCache, PlannerResult, PlanStatus, TimeTriggeredPlan, make_planner
from ..planning.schedule import separate
from ..task.model import Task
from ..task.writer import problem_text


@dataclass
class RepairRequest:
    task: Task
    props: int                          # the believed state (P)
    values: np.ndarray
    running: List[Tuple[int, float]]    # (ground action, start time) still executing
    plan: Optional[TimeTriggeredPlan]   # the current plan (relative times)
    now: float
    tils: List[Tuple[float, int, bool]] = field(default_factory=list)  # future, absolute


@dataclass
class RepairResult:
    plan: Optional[TimeTriggeredPlan]   # relative to ``now``; None when no repair was found
    reason: str = ""
    compute_time: float = 0.0
    planner_result: Optional[PlannerResult] = None

    @property
    def ok(self) -> bool:
        return self.plan is not None


class Repairer(Protocol):
    name: str
    #: whether the executor must let running actions finish before calling ``repair``
    needs_idle: bool

    def repair(self, request: RepairRequest) -> RepairResult: ...


class ReplanRepairer:
    """Replans from scratch from the current state with a planner (default Kairos).

    It plans from a consistent state: ``needs_idle`` makes the executor let the executing
    actions finish first (situated replanning, which does not wait, is paper 001's issue).
    Future TILs are shifted to the new time origin; past ones are dropped.

    Args:
        planner: planner name or object.
        time_limit: seconds per call (a hard limit: a timeout is a failed repair).
        cache: plan cache (default: an in-memory one per repairer).
    """

    name = "replan"
    needs_idle = True

    def __init__(self, planner="kairos", time_limit: float = 10.0,
                 cache: Optional[PlanCache] = None, epsilon: float = 0.001):
        self.planner = make_planner(planner) if isinstance(planner, str) else planner
        self.time_limit = time_limit
        self.cache = cache if cache is not None else PlanCache()
        self.epsilon = epsilon

    def repair(self, request: RepairRequest) -> RepairResult:
        if request.running:
            return RepairResult(None, "replanning needs every action finished first")
        tils = [(t - request.now, p, v) for t, p, v in request.tils if t > request.now]
        text = problem_text(request.task, request.props, request.values, tils=tils,
                            name=f"{request.task.name}_replan")
        key = hashlib.sha256("\0".join((request.task.content_hash, self.planner.name,
                                        repr(sorted(self.planner.settings().items())),
                                        text)).encode()).hexdigest()
        result = self.cache.get(key)
        if result is None:
            result = self.planner.solve_pddl(request.task.domain_pddl, text, self.time_limit,
                                             self.epsilon)
            if result.solved:
                try:
                    from dataclasses import replace

                    result = replace(result, plan=separate(request.task, result.plan,
                                                           self.epsilon))
                except (KeyError, ValueError) as e:
                    return RepairResult(None, f"the planner's plan does not fit the task: {e}",
                                        result.time, result)
            self.cache.put(key, result)
        if not result.solved:
            reason = {PlanStatus.TIMEOUT: "planner timeout",
                      PlanStatus.UNSOLVABLE: "no plan exists"}.get(result.status,
                                                                     result.status.value)
            return RepairResult(None, f"{reason}: {result.reason}", result.time, result)
        return RepairResult(result.plan, "", result.time, result)
