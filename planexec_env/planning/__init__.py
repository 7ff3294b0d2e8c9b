"""Planner adapters (Kairos, LPG-td, Fast Downward/LAMA), epsilon separation, validation, plan
cache. The plan type they return (``PlanStep``, ``TimeTriggeredPlan``, re-exported here) and
its text I/O live in :mod:`planexec_env.plans.time_triggered`.

Typical use::

    from planexec_env.task import load_task
    from planexec_env.planning import plan_task

    task = load_task(domain_file, problem_file)
    result = plan_task(task, planner="kairos", time_limit=10)
    if result.solved:
        print(result.plan.to_text())
"""

from __future__ import annotations

from dataclasses import replace
from typing import Optional, Union

from .cache import PlanCache, cache_key, default_cache
from .fd_planner import FastDownwardPlanner
from .kairos_planner import KairosPlanner
from .lpg_planner import LPGPlanner
from ..plans.time_triggered import PlanStep, TimeTriggeredPlan
from .portfolio import BestPlanner, PortfolioPlanner
from .result import Planner, PlannerResult, PlanStatus
from .schedule import DEFAULT_EPSILON, separate

PLANNERS = {"portfolio": PortfolioPlanner, "best": BestPlanner, "kairos": KairosPlanner,
            "lpg": LPGPlanner, "lama": FastDownwardPlanner}
#: the repair planner and the initial-plan planner of the envs (see planning.portfolio)
DEFAULT_PLANNER = "portfolio"
DEFAULT_INITIAL_PLANNER = "best"


def make_planner(name: str = DEFAULT_PLANNER, **settings) -> Planner:
    """A planner by name (``portfolio``: LPG-td then Kairos, ``best``: the initial-plan
    planner, ``kairos``, ``lpg``, or ``lama``: classical tasks only) with its settings."""
    try:
        return PLANNERS[name](**settings)
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; choose one of {sorted(PLANNERS)}") from None


def plan_task(task, planner: Union[str, Planner] = DEFAULT_PLANNER, time_limit: float = 10.0,
              *, cache: Optional[PlanCache] = None, use_cache: bool = True,
              epsilon: float = DEFAULT_EPSILON) -> PlannerResult:
    """Plans ``task`` under a hard time limit; the plan comes back epsilon-separated.

    Results go through the plan cache keyed by (task hash, planner, settings). A plan whose
    steps are not ground actions of the task, or whose happenings cannot be separated, is a
    CRASH result with the reason, never an exception.
    """
    if isinstance(planner, str):
        planner = make_planner(planner)
    cache = cache if cache is not None else default_cache()
    key = _key(task, planner, epsilon)
    if use_cache:
        hit = cached_plan(task, planner, cache=cache, epsilon=epsilon)
        if hit is not None:
            return hit
    result = planner.solve_pddl(task.domain_pddl, task.problem_pddl, time_limit, epsilon)
    if result.solved and result.plan is not None:  # a SOLVED result has a plan
        try:
            result = replace(result, plan=separate(task, result.plan, epsilon))
            if hasattr(planner, "improve"):
                result = planner.improve(task, result, epsilon)
        except (KeyError, ValueError) as e:
            result = replace(result, status=PlanStatus.CRASH, plan=None,
                             reason=f"{planner.name} returned a plan that does not fit the "
                                    f"task: {e}")
    if use_cache:
        cache.put(key, result)
    return result


def cached_plan(task, planner: Union[str, Planner] = DEFAULT_PLANNER, *,
                cache: Optional[PlanCache] = None,
                epsilon: float = DEFAULT_EPSILON) -> Optional[PlannerResult]:
    """What :func:`plan_task` would return from the plan cache without planning (marked
    ``cached``), or None when it would call the planner."""
    if isinstance(planner, str):
        planner = make_planner(planner)
    cache = cache if cache is not None else default_cache()
    hit = cache.get(_key(task, planner, epsilon))
    return None if hit is None else replace(hit, time=0.0, cached=True)


def _key(task, planner: Planner, epsilon: float) -> str:
    return cache_key(task.content_hash, planner.name, {**planner.settings(), "epsilon": epsilon})


__all__ = ["BestPlanner", "DEFAULT_EPSILON", "DEFAULT_INITIAL_PLANNER", "DEFAULT_PLANNER",
           "FastDownwardPlanner", "KairosPlanner", "LPGPlanner", "PLANNERS", "PortfolioPlanner",
           "PlanCache", "PlanStatus", "PlanStep", "PlannerResult", "TimeTriggeredPlan",
           "cached_plan", "make_planner", "plan_task", "separate"]
