"""Kairos (kairos-planner on PyPI), the default planner, run in a killable child process.

We hand Kairos the PDDL texts directly (its own parser gives file/line diagnostics), with
``anytime=False`` unless asked: the first plan is returned. Kairos cannot prove a deadline
infeasible quickly, so a timeout means "no plan found".
"""

from __future__ import annotations

import time
from typing import Dict, Optional

from .plan import PlanStep, TimeTriggeredPlan, round_time
from .result import PlannerResult, PlanStatus
from .worker import shared_worker

#: Extra seconds the child gets beyond Kairos' own timeout before it is killed.
GRACE_SECONDS = 2.0


def _solve_in_child(domain_text: str, problem_text: str, options: Dict) -> Dict:
    """Runs in the worker process: plain data in, plain data out."""
    import kairos

    try:
        domain = kairos.parse_domain(domain_text, "domain.pddl")
        problem = kairos.parse_problem(problem_text, domain, "problem.pddl")
    except kairos.PddlError as e:
        return {"status": "unsupported", "reason": str(e).splitlines()[0], "steps": None}
    opts = kairos.SearchOptions()
    for key, value in options.items():
        if key == "engine":
            value = kairos.Engine[str(value).upper()]
        setattr(opts, key, value)
    result = kairos.Planner().solve(problem, opts)
    steps = None
    if result.plan is not None:
        steps = [(s.time, s.name, list(s.args), s.duration if result.plan.temporal else None)
                 for s in result.plan.steps]
    return {"status": result.status.name, "stop": result.stop_reason.name,
            "reason": "; ".join(str(d) for d in result.diagnostics)[:500], "steps": steps}


_STATUS = {
    "SOLVED": PlanStatus.SOLVED,
    "UNSOLVABLE": PlanStatus.UNSOLVABLE,
    "NO_PLAN_FOUND": PlanStatus.UNSOLVABLE,
    "TIMEOUT": PlanStatus.TIMEOUT,
    "CANCELLED": PlanStatus.TIMEOUT,
    "OUT_OF_MEMORY": PlanStatus.CRASH,
    "GROUNDING_TOO_LARGE": PlanStatus.CRASH,
    "UNSUPPORTED": PlanStatus.UNSUPPORTED,
    "INVALID_INPUT": PlanStatus.UNSUPPORTED,
    "INTERNAL_ERROR": PlanStatus.CRASH,
    "unsupported": PlanStatus.UNSUPPORTED,
}


class KairosPlanner:
    """The Kairos temporal/numeric planner.

    Args:
        anytime: keep improving the plan until the time limit (default False: first plan).
        engine: Kairos engine ("auto", "m1", "m2", "m3").
        seed: Kairos' search seed.
        threads: search threads (default 1: the machine has 2 cores and runs envs beside).
    """

    name = "kairos"

    def __init__(self, anytime: bool = False, engine: str = "auto", seed: int = 0,
                 threads: int = 1):
        self.anytime = bool(anytime)
        self.engine = engine
        self.seed = int(seed)
        self.threads = int(threads)

    def settings(self) -> Dict:
        return {"anytime": self.anytime, "engine": self.engine, "seed": self.seed,
                "threads": self.threads}

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None) -> PlannerResult:
        options = dict(timeout=float(time_limit), anytime=self.anytime, engine=self.engine,
                       seed=self.seed, threads=self.threads)
        if epsilon is not None:
            options["epsilon"] = float(epsilon)
        began = time.perf_counter()
        outcome = shared_worker(self.name).call(
            __name__, "_solve_in_child", (domain_text, problem_text, options),
            hard_limit=time_limit + GRACE_SECONDS)
        elapsed = time.perf_counter() - began
        base = dict(planner=self.name, time=elapsed, settings=self.settings())
        if outcome.kind == "timeout":
            return PlannerResult(PlanStatus.TIMEOUT, None, reason=(
                f"no plan within {time_limit:g} s; {outcome.message}"), **base)
        if outcome.kind != "ok":
            return PlannerResult(PlanStatus.CRASH, None, reason="kairos crashed",
                                 stderr=outcome.message[-2000:], **base)
        data = outcome.value
        if data["steps"] is not None:
            plan = TimeTriggeredPlan(tuple(
                PlanStep(round_time(t), a.lower(), tuple(x.lower() for x in args),
                         None if d is None else round_time(d))
                for t, a, args, d in data["steps"]))
            return PlannerResult(PlanStatus.SOLVED, plan, **base)
        status = _STATUS.get(data["status"], PlanStatus.CRASH)
        reason = {PlanStatus.TIMEOUT: f"no plan within {time_limit:g} s",
                  PlanStatus.UNSOLVABLE: "kairos: no plan exists"}.get(status, "")
        reason = reason or f"kairos: {data['status'].lower()}: {data['reason']}"
        return PlannerResult(status, None, reason=reason, **base)
