"""The Repairer contract (DESIGN.md) and the plain replanner.

A Repairer takes the task, the observed state, the executing actions with their start
times, the current plan and the clock, and returns a new plan (times relative to ``now``) or
says why not.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field, replace
from typing import Callable, List, Optional, Protocol, Sequence, Tuple, Union, cast

import numpy as np

from ..planning import PlanCache, PlannerResult, PlanStatus, TimeTriggeredPlan, make_planner
from ..planning.portfolio import escalate
from ..planning.result import checks_own_plans
from ..planning.schedule import separate
from ..planning.validate import check_texts, validate_texts
from ..plans.graph import PlanContext
from ..task.model import Task
from ..task.reachability import unreachable_goals
from ..plans.retiming import retime
from ..task.writer import problem_text
from .patch import patch_sequence


@dataclass
class RepairRequest:
    task: Task
    props: int                          # the believed state (P)
    values: np.ndarray
    running: List[Tuple[int, float]]    # (ground action, start time) still executing
    plan: Optional[TimeTriggeredPlan]   # the current plan (relative times)
    now: float
    tils: List[Tuple[float, int, bool]] = field(default_factory=list)  # future, absolute
    #: the current plan's steps not started yet, as ground actions in planned order (what
    #: plan repair reuses, paper 002)
    pending: Tuple[int, ...] = ()
    #: the longest plan the executor can install (its env's layout), None: no bound
    max_steps: Optional[int] = None

    def relative_tils(self) -> List[Tuple[float, int, bool]]:
        """The future TILs relative to ``now`` (the time origin of a plan made now)."""
        return [(t - self.now, p, v) for t, p, v in self.tils if t > self.now]


@dataclass(frozen=True)
class Interrupt:
    """A bail-out in a repaired plan (paper 001): at absolute ``time``, running ``action`` is
    redirected to end at ``end_of(time)`` with ``add``/``delete`` (bitsets) as its effects."""

    time: float
    action: int
    end_of: object          # start time -> end time (a TimeDependentDuration's ``end``)
    add: int
    delete: int
    name: str = ""


@dataclass
class RepairResult:
    plan: Optional[TimeTriggeredPlan]   # relative to ``now``; None when no repair was found
    reason: str = ""
    compute_time: float = 0.0
    planner_result: Optional[PlannerResult] = None
    #: absolute time the plan starts (None: ``now``) and the state it starts from (None: the
    #: request's state with its future TILs); set by repairers that plan ahead (paper 001)
    origin: Optional[float] = None
    context: Optional[PlanContext] = None
    #: bail-outs the plan chose: the executor interrupts those running actions on time
    interrupts: List["Interrupt"] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.plan is not None

    @property
    def effort_level(self) -> int:
        """The level of the planner's effort ladder that gave the answer (0: the cheap first
        level, or no planner call)."""
        return 0 if self.planner_result is None else int(self.planner_result.effort_level)

    @property
    def planner_limited(self) -> bool:
        """No plan because the planner stopped on a bound (its last effort level's, or the
        wall-clock safety net), not on a proof."""
        return (not self.ok and self.planner_result is not None
                and self.planner_result.status is PlanStatus.TIMEOUT)


class Repairer(Protocol):
    name: str
    #: whether the executor must let running actions finish before calling ``repair``
    needs_idle: bool

    def repair(self, request: RepairRequest) -> RepairResult: ...


class PlannerRepairer:
    """Shared by the repairers that call a planner on a PDDL task: planner, hard time limit,
    cache, and mapping the planner's plan back onto the compiled task.

    Args:
        planner: planner name or object.
        time_limit: seconds per call (a hard limit: a timeout is a failed repair).
        cache: plan cache (default: an in-memory one per repairer).
        epsilon: separation of mutex happenings in the plans it returns.
        validate_plans: check every plan with unified-planning's validator against the texts
            it was planned for (default: unless the planner's ``checks_own_plans`` says it
            does; of the adapters, LPG-td is the one that does not, and returns invalid plans
            on some tasks with TILs).
    """

    name = "planner"
    needs_idle = True

    def __init__(self, planner="portfolio", time_limit: float = 10.0,
                 cache: Optional[PlanCache] = None, epsilon: float = 0.001,
                 validate_plans: Optional[bool] = None):
        self.planner = make_planner(planner) if isinstance(planner, str) else planner
        self.time_limit = time_limit
        self.cache = cache if cache is not None else PlanCache()
        self.epsilon = epsilon
        self.validate_plans = (not checks_own_plans(self.planner)
                               if validate_plans is None else validate_plans)
        #: ``(domain_text, problem_text)`` of the last planner call, so that a failed repair
        #: can be rebuilt as its own problem file (``benchmarks/planner_limits.py``)
        self.last_problem: Optional[Tuple[str, str]] = None

    def solve_raw(self, task: Task, domain_text: str, problem_text: str,
                  max_steps: Optional[int] = None,
                  prove: Optional[Callable[[], Optional[PlannerResult]]] = None
                  ) -> Union[PlannerResult, RepairResult]:
        """The planner's (cached) answer for the texts: a solved PlannerResult as the planner
        wrote it, or a failed RepairResult saying why. ``max_steps``: a longer plan is a
        failed repair (a planner that supports the bound tries its next fallback first).

        A planner with an effort ladder (``levels`` and ``solve_level``: the portfolio) is
        climbed here, one cache entry per level, keyed by that level's settings
        (:meth:`cache_key`): a level 0 answer and its key are those of before the ladder
        (the cache keeps plans and proofs, not a level's "no plan found"). ``prove``: a sound
        test that no plan exists, tried when level 0 finds no plan, before the larger levels
        (:func:`~planexec_env.planning.portfolio.escalate`)."""
        self.last_problem = (domain_text, problem_text)
        solve_level = getattr(self.planner, "solve_level", None)
        levels = int(getattr(self.planner, "levels", 1)) if callable(solve_level) else 1
        extra = {"max_steps": max_steps} if max_steps is not None and getattr(
            self.planner, "supports_max_steps", False) else {}

        def at(level: int) -> PlannerResult:
            key = self.cache_key(task, domain_text, problem_text, max_steps, level)
            result = self.cache.get(key)
            if result is None:
                if levels > 1 and callable(solve_level):
                    answer = solve_level(level, domain_text, problem_text, self.time_limit,
                                         self.epsilon, **extra)
                else:
                    answer = self.planner.solve_pddl(domain_text, problem_text,
                                                     self.time_limit, self.epsilon, **extra)
                result = self.validated(answer, domain_text, problem_text)
                self.cache.put(key, result)
            return result

        result = escalate(levels, at, prove)
        plan = cast(TimeTriggeredPlan, result.plan)  # read only when solved: then not None
        if result.solved and max_steps is not None and len(plan.steps) > max_steps:
            return RepairResult(None, f"the planner's plan has {len(plan.steps)} steps, "
                                      f"more than the {max_steps} the env's layout holds",
                                result.time, result)
        return result if result.solved else self.failure(result)

    def cache_key(self, task: Task, domain_text: str, problem_text: str,
                  max_steps: Optional[int], level: int = 0) -> str:
        """The plan cache key of one planner call: the task, the planner and the settings of
        ladder level ``level`` (a planner without a ladder: its settings), ``max_steps`` and
        the texts."""
        level_settings = getattr(self.planner, "level_settings", None)
        settings = level_settings(level) if callable(level_settings) else \
            self.planner.settings()
        return hashlib.sha256("\0".join((task.content_hash, self.planner.name,
                                         repr(sorted(settings.items())), repr(max_steps),
                                         domain_text, problem_text)).encode()).hexdigest()

    def validated(self, result: PlannerResult, domain_text: str,
                  problem_text: str) -> PlannerResult:
        """``result``, marked failed when ``validate_plans`` is on and unified-planning's
        validator rejects its plan for the texts."""
        if result.solved and self.validate_plans:
            # a solved result has its plan
            check = validate_texts(domain_text, problem_text, cast(TimeTriggeredPlan, result.plan))
            if not check:
                return replace(result, status=PlanStatus.CRASH, plan=None,
                               reason=f"the planner's plan is invalid: {check.reason}")
        return result

    @staticmethod
    def failure(result: PlannerResult) -> RepairResult:
        """The failed repair for an unsolved planner result, saying why: "no plan exists"
        (a proof), "planner effort bound reached at level K" (the last level of the effort
        ladder found no plan: not a proof), "planner timeout" (the wall-clock safety net)."""
        if result.effort_limited:  # escalate()'s reason says "effort bound reached at ..."
            return RepairResult(None, f"planner {result.reason}", result.time, result)
        reason = {PlanStatus.TIMEOUT: "planner timeout",
                  PlanStatus.UNSOLVABLE: "no plan exists"}.get(result.status,
                                                                 result.status.value)
        return RepairResult(None, f"{reason}: {result.reason}", result.time, result)

    def map_plan(self, task: Task, result: PlannerResult, plan: TimeTriggeredPlan
                 ) -> RepairResult:
        """``plan`` (from ``result``) checked to consist of the task's ground actions and
        separated by epsilon."""
        try:
            plan = separate(task, plan, self.epsilon)
        except (KeyError, ValueError) as e:
            return RepairResult(None, f"the planner's plan does not fit the task: {e}",
                                result.time, result)
        return RepairResult(plan, "", result.time, replace(result, plan=plan))

    def solve(self, task: Task, domain_text: str, problem_text: str,
              max_steps: Optional[int] = None,
              prove: Optional[Callable[[], Optional[PlannerResult]]] = None) -> RepairResult:
        """Plans ``problem_text`` against ``domain_text`` and maps the plan onto the task
        (``prove``: as :meth:`solve_raw`)."""
        result = self.solve_raw(task, domain_text, problem_text, max_steps, prove)
        if isinstance(result, RepairResult):
            return result
        # solve_raw returns a PlannerResult only when it is solved: its plan is not None
        return self.map_plan(task, result, cast(TimeTriggeredPlan, result.plan))


class ReplanRepairer(PlannerRepairer):
    """Replans from the current state with a planner (default: the portfolio).

    It plans from a consistent state: ``needs_idle`` makes the executor let the executing
    actions finish first (``baselines.replanner.SituatedReplanRepairer`` does not wait: paper
    001). Future TILs are shifted to the new time origin; past ones are dropped.

    The cheapest sufficient repair comes first (``reuse``): the rest of the current plan (its
    steps not started, a failed step included, in planned order), re-timed from now
    (:func:`~planexec_env.plans.retiming.retime`), when Kairos' validator says it still
    solves the problem from the current state, deadlines included; then (``patch``) the rest
    of the plan with single actions deleted or inserted where it stops applying
    (:mod:`planexec_env.sim.patch`: a machine that switched itself on or off), validated the
    same way; then the planner, whose effort ladder stops early (``prove``) with a failed
    repair when its cheap first level finds no plan and temporal relaxed reachability proves
    the goal lost, deadlines kept (:mod:`planexec_env.task.reachability`: a deadline passed or
    too near, a destination gone). The proof comes after the first level because most repairs
    of the suites have a plan there (a plan found means no proof exists) and the proof costs
    about as much as the planner's first level.

    Args: as :class:`PlannerRepairer`; reuse: try the rest of the current plan first; patch:
    then try it patched; prove: try to prove the goal lost before the ladder's larger levels.
    """

    name = "replan"
    needs_idle = True

    def __init__(self, *args, reuse: bool = True, patch: bool = True, prove: bool = True,
                 **kwargs):
        super().__init__(*args, **kwargs)
        self.reuse = bool(reuse)
        self.patch = bool(patch)
        self.prove = bool(prove)

    def repair(self, request: RepairRequest) -> RepairResult:
        if request.running:
            return RepairResult(None, "replanning needs every action finished first")
        text = problem_text(request.task, request.props, request.values,
                            tils=request.relative_tils(), name=f"{request.task.name}_replan")
        if self.reuse:
            reused = self.reuse_pending(request, text)
            if reused is not None:
                return reused
        if self.patch:
            patched = self.patch_pending(request, text)
            if patched is not None:
                return patched
        # the proof after the planner's cheap first level (a plan there means none is
        # possible) and before its larger ones: on the suites most repairs have a plan
        prove = (lambda: self.proof(request)) if self.prove else None
        return self.solve(request.task, request.task.domain_pddl, text, request.max_steps,
                          prove)

    def reuse_pending(self, request: RepairRequest, text: str) -> Optional[RepairResult]:
        """The rest of the current plan re-timed from now, if it solves ``text``; else None."""
        return self._sequence_plan(request, text, request.pending, "reuse",
                                   "the rest of the plan")

    def patch_pending(self, request: RepairRequest, text: str) -> Optional[RepairResult]:
        """The rest of the current plan with single actions deleted or inserted
        (:func:`~planexec_env.sim.patch.patch_sequence`), re-timed from now, if it solves
        ``text``; else None."""
        if not request.pending:
            return None
        began = time.perf_counter()
        actions = patch_sequence(request.task, request.pending, request.props, request.values)
        if actions is None:
            return None
        return self._sequence_plan(request, text, actions, "patch",
                                   "the rest of the plan, patched", began)

    def proof(self, request: RepairRequest) -> Optional[PlannerResult]:
        """An UNSOLVABLE planner result (planner ``"reachability"``) when temporal relaxed
        reachability (:func:`~planexec_env.task.reachability.unreachable_goals`) proves that
        no plan reaches the goal from the current state, deadlines kept; else None. The
        failed repair then says "no plan exists: <the proof>" (:meth:`failure`)."""
        began = time.perf_counter()
        why = unreachable_goals(request.task, request.props, request.values,
                                request.relative_tils())
        if why is None:
            return None
        return PlannerResult(PlanStatus.UNSOLVABLE, None, "reachability",
                             time.perf_counter() - began, reason=why, clock_limited=False)

    def _sequence_plan(self, request: RepairRequest, text: str, actions: Sequence[int],
                       source: str, reason: str, began: Optional[float] = None
                       ) -> Optional[RepairResult]:
        """``actions`` re-timed from now as a repair, if the validator accepts it for
        ``text`` (deadlines included) and the layout holds it; else None."""
        if not actions or (request.max_steps is not None
                           and len(actions) > request.max_steps):
            return None
        began = time.perf_counter() if began is None else began
        plan = retime(request.task, actions, self.epsilon, values=request.values)
        result = self.map_plan(request.task, PlannerResult(
            PlanStatus.SOLVED, plan, source, reason=reason, clock_limited=False), plan)
        if result.plan is None or not check_texts(request.task.domain_pddl, text, result.plan,
                                                  self.epsilon):
            return None
        elapsed = time.perf_counter() - began
        result.compute_time = elapsed
        # map_plan's results always carry the planner result they came from
        result.planner_result = replace(cast(PlannerResult, result.planner_result), time=elapsed)
        return result
