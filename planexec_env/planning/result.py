"""The typed outcome of a planner call."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Dict, Optional, Protocol, TypedDict

from ..plans.time_triggered import PlanStep, TimeTriggeredPlan


class PlanStatus(str, enum.Enum):
    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"        # proved, or a complete search space was exhausted
    TIMEOUT = "timeout"              # no plan within an effort bound or the time limit ("no
    #                                  plan found"): never a proof
    CRASH = "crash"                  # the planner died or reported an internal error
    UNSUPPORTED = "unsupported"      # the planner cannot read this task


class ResultFields(TypedDict):
    """The fields an adapter's results of one call share: ``PlannerResult(..., **base)``."""

    planner: str
    time: float
    settings: dict


@dataclass(frozen=True)
class PlannerResult:
    """What a planner call returned.

    Attributes:
        status: see :class:`PlanStatus`.
        plan: the plan when ``status`` is SOLVED, else None.
        planner: planner name; settings: the settings it ran with.
        time: wall-clock seconds of the call (0 when served from the cache).
        reason: one line saying why there is no plan.
        stderr: the planner's error output (tail), for crashes.
        cached: whether the result came from the plan cache.
        clock_limited: a wall-clock limit (the safety net) ended part of the call, so the
            answer may depend on the machine's speed and load; never cached.
        effort_level: the level of the effort ladder that gave this answer (0: the cheap
            first level; see :func:`~planexec_env.planning.portfolio.escalate`).
        effort_limited: no plan, and the last level's effort bound was reached (a TIMEOUT
            that no clock decided and that is not a proof).
    """

    status: PlanStatus
    plan: Optional[TimeTriggeredPlan]
    planner: str
    time: float = 0.0
    reason: str = ""
    stderr: str = ""
    cached: bool = False
    settings: dict = field(default_factory=dict)
    #: None: derived from the status (a TIMEOUT is the clock's, unless the adapter says not)
    clock_limited: Optional[bool] = None
    effort_level: int = 0
    effort_limited: bool = False

    def __post_init__(self):
        if self.clock_limited is None:
            object.__setattr__(self, "clock_limited", self.status is PlanStatus.TIMEOUT)

    @property
    def solved(self) -> bool:
        return self.status is PlanStatus.SOLVED

    def to_json(self) -> dict:
        return {
            "status": self.status.value, "planner": self.planner, "time": self.time,
            "reason": self.reason, "stderr": self.stderr, "settings": self.settings,
            "clock_limited": self.clock_limited, "effort_level": self.effort_level,
            "effort_limited": self.effort_limited,
            "plan": None if self.plan is None else [
                [s.start, s.action, list(s.args), s.duration] for s in self.plan.steps],
        }

    @classmethod
    def from_json(cls, data: dict, cached: bool = False) -> "PlannerResult":
        plan = None
        if data["plan"] is not None:
            plan = TimeTriggeredPlan(tuple(PlanStep(t, a, tuple(args), d)
                                           for t, a, args, d in data["plan"]))
        return cls(PlanStatus(data["status"]), plan, data["planner"], data["time"],
                   data["reason"], data["stderr"], cached, data.get("settings", {}),
                   bool(data.get("clock_limited", False)), int(data.get("effort_level", 0)),
                   bool(data.get("effort_limited", False)))


class Planner(Protocol):
    """What :func:`~planexec_env.planning.plan_task` and the portfolios call on a planner
    (the adapters: :class:`KairosPlanner`, :class:`LPGPlanner`, :class:`FastDownwardPlanner`,
    and the portfolios themselves).

    Attributes:
        name: the planner's name in records and cache keys.
        checks_own_plans: whether every plan it returns is valid without a check by the
            caller (by construction, or checked by the planner); the repairers and the
            portfolio validate the others' plans. A planner without it is checked.
    """

    name: str
    checks_own_plans: bool

    def settings(self) -> Dict: ...

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None) -> PlannerResult: ...


def checks_own_plans(planner) -> bool:
    """Whether ``planner`` says every plan it returns is valid (``Planner.checks_own_plans``);
    a planner without the attribute is checked by its callers."""
    return bool(getattr(planner, "checks_own_plans", False))
