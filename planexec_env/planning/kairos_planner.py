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

#: Kairos search presets tried in turn (see KairosPlanner).
DEFAULT_SEARCH = ("lama-novelty", "goals", "ehc", "auto")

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
    import time

    presets = list(options.pop("search"))
    deadline = time.monotonic() + options["timeout"]
    for k, preset in enumerate(presets):
        opts = kairos.SearchOptions()
        for key, value in options.items():
            if key == "engine":
                value = kairos.Engine[str(value).upper()]
            setattr(opts, key, value)
        if preset != "auto":
            opts.search = preset
        remaining = max(0.01, deadline - time.monotonic())
        opts.timeout = remaining / (len(presets) - k)  # an equal share of what is left
        result = kairos.Planner().solve(problem, opts)
        if result.plan is not None or result.status == kairos.Status.UNSOLVABLE:
            break
    steps = None
    if result.plan is not None:
        steps = [(s.time, s.name, list(s.args), s.duration if result.plan.temporal else None)
                 for s in result.plan.steps]
    return {"status": result.status.name, "stop": result.stop_reason.name, "search": preset,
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

    The default is a portfolio of Kairos' search presets tried in turn, each with an equal
    share of the time left: measured on the paper suite (README), ``lama-novelty`` finds short
    plans (at most 40 steps) in 0.1 s median but misses one deadline task within 10 s, which
    ``goals`` solves; Kairos' ``auto`` preset returns plans of up to 994 steps (the battery
    fluent defeats duplicate detection and the search wanders).

    Args:
        search: one Kairos search preset, or a sequence of presets tried in turn.
        anytime: keep improving the plan until the time limit (default False: first plan).
        engine: Kairos engine ("auto", "m1", "m2", "m3").
        seed: Kairos' search seed.
        threads: search threads (default 1: the machine has 2 cores and runs envs beside).
    """

    name = "kairos"

    def __init__(self, search=DEFAULT_SEARCH, anytime: bool = False, engine: str = "auto",
                 seed: int = 0, threads: int = 1):
        self.search = (search,) if isinstance(search, str) else tuple(search)
        if not self.search:
            raise ValueError("search: give at least one Kairos search preset")
        self.anytime = bool(anytime)
        self.engine = engine
        self.seed = int(seed)
        self.threads = int(threads)

    def settings(self) -> Dict:
        return {"search": list(self.search), "anytime": self.anytime, "engine": self.engine, "seed": self.seed,
                "threads": self.threads}

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None) -> PlannerResult:
        options = dict(search=self.search, timeout=float(time_limit), anytime=self.anytime,
                       engine=self.engine,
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
