"""Reference plans: the best plan an offline anytime search finds, and a lower bound.

Paper 000 sets each order's deadline at 1.5 x the *optimal* plan's duration. Optimal temporal
planning is out of reach for these tasks, so the suites use the best plan known, found once,
offline (``make_suite``), by a search much stronger than the env's initial planner:

1. the best of many effort-bounded LPG-td seeds (:class:`~planexec_env.planning.BestPlanner`
   with ``seeds`` seeds), then action elimination and left-shifting;
2. Kairos in anytime mode, its plan shortened the same way;
3. *tightening*: the task again with every goal due before ``tighten`` x the best makespan so
   far (``with_bound``: a problem text whose TILs close the goals' windows then), planned by
   the same two searches; a plan found there is also a plan of the original task (a TIL only
   takes facts away), so it replaces the best when it validates against the original texts.
   Rounds go on until one finds nothing better or ``rounds`` have run.

Every member is bounded by search effort, so the reference plan is a function of the task and
the settings. The lower bound comes from the temporal relaxation
(:func:`~planexec_env.task.reachability.unreachable_goals`): the largest due time ``D`` at
which the relaxation proves the goal lost, by bisection; no plan ends its last goal before
``D``, so ``D`` bounds the makespan from below.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, List, Optional, Sequence, Tuple, cast

from ..plans.time_triggered import TimeTriggeredPlan
from ..task import load_task
from ..task.model import Task
from ..task.reachability import unreachable_goals
from .kairos_planner import KairosPlanner
from .portfolio import BestPlanner
from .result import PlannerResult, PlanStatus
from .schedule import DEFAULT_EPSILON, separate
from .validate import check_texts

#: ``bound -> problem text`` in which every goal must hold before ``bound``
BoundedProblem = Callable[[float], str]


@dataclass
class ReferenceResult:
    """The best plan found (None if no search found one), where it came from, and each
    search's makespan in the order they ran (for the record)."""

    plan: Optional[TimeTriggeredPlan]
    source: str
    history: List[Tuple[str, float]] = field(default_factory=list)
    seconds: float = 0.0
    #: a lower bound of every plan's makespan (0: none computed)
    lower_bound: float = 0.0

    @property
    def makespan(self) -> float:
        return math.inf if self.plan is None else self.plan.makespan


def _quality(plan: TimeTriggeredPlan) -> Tuple[float, int]:
    return (round(plan.makespan, 6), len(plan.steps))


class ReferenceSearch:
    """The offline anytime search of the module docstring.

    Args:
        seeds: LPG-td seeds of the best-of-seeds search.
        kairos: run Kairos' anytime search too.
        rounds: tightening rounds at most (0: none).
        tighten: the due time of a tightening round, as a share of the best makespan so far.
        time_limit: each planner call's wall-clock safety net (the answers are bounded by
            effort; a call that reaches it is reported by :attr:`clock_limited`).
        workers: LPG-td runs at once.
    """

    def __init__(self, seeds: int = 16, kairos: bool = False, rounds: int = 6,
                 tighten: float = 0.96, time_limit: float = 120.0, workers: int = 1):
        if not 0.0 < tighten < 1.0:
            raise ValueError(f"tighten must be in (0, 1), got {tighten!r}")
        self.best_of_seeds = BestPlanner(seeds=seeds, workers=workers)
        self.kairos = KairosPlanner(anytime=True) if kairos else None
        self.rounds = int(rounds)
        self.tighten = float(tighten)
        self.time_limit = float(time_limit)
        self.clock_limited = 0

    def settings(self) -> dict:
        return {"best": self.best_of_seeds.settings(),
                "kairos": None if self.kairos is None else self.kairos.settings(),
                "rounds": self.rounds, "tighten": self.tighten}

    def search(self, task: Task, with_bound: Optional[BoundedProblem] = None) -> ReferenceResult:
        """The best plan of ``task`` the searches find, and (with ``with_bound``) a lower
        bound of its makespan; tightening (which needs ``with_bound``) stops at the bound: a
        round due before it cannot succeed."""
        began = time.perf_counter()
        out = ReferenceResult(None, "")
        for label, plan in self._plans(task, task.problem_pddl):
            self._consider(task, out, label, plan)
        if with_bound is not None and out.plan is not None:
            out.lower_bound = makespan_lower_bound(
                load_task_text(task, with_bound(out.plan.makespan)), out.plan.makespan)
        for k in range(self.rounds if with_bound is not None else 0):
            if out.plan is None:
                break
            bound = math.floor(self.tighten * out.plan.makespan * 1000) / 1000
            if bound <= out.lower_bound:
                break
            bounded = load_task_text(task, cast(BoundedProblem, with_bound)(bound))
            improved = False
            for label, plan in self._plans(bounded, bounded.problem_pddl):
                improved |= self._consider(task, out, f"{label}, due {bound:g} (round {k + 1})",
                                           plan)
            if not improved:
                break
        out.seconds = time.perf_counter() - began
        return out

    def _plans(self, task: Task, problem: str):
        """(label, plan) of each search on ``task`` (whose problem text is ``problem``)."""
        planners: Sequence = [self.best_of_seeds] + ([self.kairos] if self.kairos else [])
        for planner in planners:
            result = planner.solve_pddl(task.domain_pddl, problem, self.time_limit,
                                        DEFAULT_EPSILON)
            self.clock_limited += int(bool(result.clock_limited))
            if not result.solved or result.plan is None:
                continue
            try:
                result = replace(result, plan=separate(task, result.plan, DEFAULT_EPSILON))
            except (KeyError, ValueError):
                continue
            result = self.best_of_seeds.improve(task, result, DEFAULT_EPSILON)
            yield f"{planner.name}", cast(PlannerResult, result).plan

    def _consider(self, task: Task, out: ReferenceResult, label: str,
                  plan: Optional[TimeTriggeredPlan]) -> bool:
        """Keeps ``plan`` if it is valid for ``task`` and better than the best so far."""
        if plan is None:
            return False
        out.history.append((label, plan.makespan))
        if out.plan is not None and _quality(plan) >= _quality(out.plan):
            return False
        if not check_texts(task.domain_pddl, task.problem_pddl, plan, DEFAULT_EPSILON):
            return False
        out.plan, out.source = plan, label
        return True


def load_task_text(like: Task, problem_text: str) -> Task:
    """The task of ``problem_text`` in ``like``'s domain (compiled from a temporary file)."""
    with tempfile.TemporaryDirectory(prefix="planexec-reference-") as folder:
        domain = Path(folder) / "domain.pddl"
        problem = Path(folder) / "problem.pddl"
        domain.write_text(like.domain_pddl)
        problem.write_text(problem_text)
        return load_task(domain, problem)


def makespan_lower_bound(bounded: Task, upper: float, precision: float = 0.01) -> float:
    """The largest due time (to ``precision``) at which the temporal relaxation proves the
    goal lost, for a task ``bounded`` whose TILs delete facts the goals need (a problem text of
    a :data:`BoundedProblem`): its TILs are moved to that due time. No plan of the task
    without them reaches its goal before it, so it is a lower bound of the makespan.
    ``upper``: a makespan a plan reaches (the bisection's upper end)."""
    props = bounded.init_bits()
    values = bounded.init_values
    closing = sorted({til.prop for til in bounded.tils if not til.value})

    def lost(due: float) -> bool:
        tils = [(due, p, False) for p in closing]
        return unreachable_goals(bounded, props, values, tils) is not None

    low, high = 0.0, float(upper)
    if not lost(low + precision):
        return 0.0
    while high - low > precision:
        mid = (low + high) / 2
        if lost(mid):
            low = mid
        else:
            high = mid
    return math.floor(low / precision) * precision


_SHIPPED: dict = {}


def shipped_plan(task: Task, plan_file, epsilon: float = DEFAULT_EPSILON) -> PlannerResult:
    """The reference plan in ``plan_file`` as a solved result for ``task``, checked once per
    process (its steps are the task's ground actions, epsilon-separated, and Kairos'
    validator accepts it); ValueError naming the file otherwise."""
    key = (task.content_hash, str(plan_file), epsilon)
    if key not in _SHIPPED:
        path = Path(plan_file)
        try:
            plan = TimeTriggeredPlan.from_text(path.read_text(), str(path))
            plan = separate(task, plan, epsilon)
        except (OSError, KeyError, ValueError) as e:
            raise ValueError(f"{path}: not a plan of task {task.name}: {e}") from None
        check = check_texts(task.domain_pddl, task.problem_pddl, plan, epsilon)
        if not check:
            raise ValueError(f"{path}: the plan does not solve task {task.name}: "
                             f"{check.reason}")
        _SHIPPED[key] = PlannerResult(PlanStatus.SOLVED, plan, "reference",
                                      reason=f"shipped: {path.name}", clock_limited=False)
    return _SHIPPED[key]
