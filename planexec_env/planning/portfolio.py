"""Planner portfolios: the fast repair planner and the initial-plan planner.

Both are bounded by search effort only (LPG-td's restarts, Kairos' expansions), so an answer
is a function of the texts and the settings; the time limit is the safety net.

- :class:`PortfolioPlanner` (``"portfolio"``, the env's repair planner): its members in turn,
  the first valid plan wins. By default effort-bounded LPG-td, then Kairos' presets. Measured
  on 105 repair problems of a random policy on the paper suite (docs/benchmarks.md): LPG-td
  answers the 95 solvable ones in 50-230 ms with valid plans of 12.5 steps on average where
  Kairos' plans have 16.6, and said 7 of the 10 others unsolvable (no longer taken as a
  proof: LPG-td's verdicts are TIMEOUTs, :mod:`~planexec_env.planning.lpg_planner`); Kairos
  needed up to 30 s on the deadline tasks, where its searches plateau. Kairos' bounded
  ``goals`` preset comes second (:func:`bounded_kairos`).
- :class:`BestPlanner` (``"best"``, the env's initial planner): the best of several LPG-td
  seeds, by makespan, then greedy action elimination and left-shifting
  (:mod:`planexec_env.planning.eliminate`). The initial plan is computed once per task and
  cached, so it affords a few seeds.

Plans from members that do not validate their own output (LPG-td) are checked with Kairos'
validator before they count.

The repair portfolio climbs an **effort ladder** (:func:`escalate`, :data:`LEVELS`): a call
that ends with no plan on an effort bound (not a proof, no clock) is tried again with every
member's bounds larger (:meth:`PortfolioPlanner.members_at`), the same ladder every time, so
that an answer stays a function of the texts and the settings and a solvable problem that the
cheap first level misses is not declared a dead end.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Callable, Dict, List, Optional, Sequence, cast

from .kairos_planner import KairosPlanner
from .lpg_planner import bounded_lpg
from ..plans.time_triggered import TimeTriggeredPlan
from .result import Planner, PlannerResult, PlanStatus, checks_own_plans
from .eliminate import eliminate_actions, shorten
from .schedule import DEFAULT_EPSILON, separate
from .validate import check_texts, validate_texts


def _checked(member, result: PlannerResult, domain_text: str, problem_text: str,
             epsilon: float) -> PlannerResult:
    """``result``, failed (CRASH) when its plan does not validate, unless the member checks
    its own plans."""
    if not result.solved or result.plan is None or checks_own_plans(member):
        return result  # (a SOLVED result has a plan)
    check = check_texts(domain_text, problem_text, result.plan, epsilon)
    if check:
        return result
    return replace(result, status=PlanStatus.CRASH, plan=None,
                   reason=f"{member.name}'s plan is invalid: {check.reason}")


def bounded_kairos() -> KairosPlanner:
    """Kairos' ``goals`` preset in its first phase only (``goals_max_factor=1``), until its
    first per-goal search reaches its expansion limit (``goals_max_limits=1``), and within
    20,000 expansions: it proves the deadline tasks that cannot be met unsolvable in about
    10 ms (Kairos' TIL reachability analysis), solves the tasks LPG-td cannot (required
    concurrency: 10 ms on the doors domain), and, unlike the other presets, never plateaus
    without a bound. On the two repair problems of ``benchmarks/env_step.py`` that LPG-td's
    bounded search and every Kairos preset fail on, the first phase took 1.7 and 9 s; the
    first per-goal limit comes after 0.2 and 3 s."""
    return KairosPlanner(search=(("goals", 20000),), goals_max_factor=1, goals_max_limits=1)


#: The repair portfolio's effort ladder: levels 0, 1, 2. Level k runs every member's
#: ``escalated(k)`` (Kairos: ``4 ** k`` times its expansion bounds, phases and per-goal limits;
#: LPG-td: ``2 ** k`` times its restarts). Measured on ``tests/data/false_dead_end`` (required
#: concurrency): level 0 and level 1 miss its plan, level 2 finds it (docs/planners.md).
LEVELS = 3


def escalates(result: PlannerResult) -> bool:
    """Whether the next level of an effort ladder may answer what ``result`` did not: no
    plan, ended on an effort bound (a TIMEOUT, not a proof), and no wall-clock safety net
    involved (the time is spent; a larger bound would meet it again)."""
    return result.status is PlanStatus.TIMEOUT and not result.clock_limited


def escalate(levels: int, solve_level: Callable[[int], PlannerResult],
             prove: Optional[Callable[[], Optional[PlannerResult]]] = None) -> PlannerResult:
    """``solve_level(0)``, then ``solve_level(1)``, ... while the answer :func:`escalates`,
    up to ``levels - 1``. The answer carries the level that gave it (``effort_level``), the
    time of every level tried, and ``clock_limited`` if any level was; on no plan,
    ``effort_limited`` says that the last level's effort bound was reached (the reason then
    says so). A level 0 answer is ``solve_level(0)``'s with only its time summed.

    ``prove``: a cheaper sound test that no plan exists (an UNSOLVABLE result, else None),
    tried once when level 0 gives neither a plan nor a proof, before the larger levels: the
    answer is then its proof, at level 0."""
    spent, clock = 0.0, False
    for level in range(max(1, int(levels))):
        result = solve_level(level)
        spent += result.time
        clock |= bool(result.clock_limited)
        if level == 0 and prove is not None and not result.solved \
                and result.status is not PlanStatus.UNSOLVABLE:
            proof = prove()
            if proof is not None:
                result = proof
                spent += proof.time
                break
        if not escalates(result):
            break
    limited = escalates(result) and not clock
    if limited:
        result = replace(result, reason=f"effort bound reached at level {level}: "
                                        f"{result.reason}"[:1000])
    return replace(result, time=spent, clock_limited=clock, effort_level=level,
                   effort_limited=limited)


class PortfolioPlanner:
    """Planners tried in turn; the first valid plan within ``max_steps`` answers.

    A member that proves the problem unsolvable ends the portfolio; one that cannot run (its
    binary missing, an OS error) is a CRASH in the reason and the next member is tried. A call
    is ``clock_limited`` when any member's was.

    With no plan and no proof on effort bounds, the call climbs the effort ladder
    (:func:`escalate`): level k runs :meth:`members_at` ``(k)``, each level under its own
    ``time_limit`` (the safety net). :meth:`solve_level` runs one level; callers with a
    cache (:class:`~planexec_env.sim.repair.PlannerRepairer`) climb it themselves, one cache
    entry per level (:meth:`level_settings`). Level 0 is the portfolio without a ladder.

    Args:
        members: planner objects (default: effort-bounded LPG-td, then Kairos' ``goals``
            preset bounded to its first phase, :func:`bounded_kairos`).
        eliminate: remove single steps whose removal leaves the plan valid (greedy action
            elimination without pairs: about 4% of a repair's time on the env_step workload,
            where pairs would cost about 50%).
        levels: the effort ladder's levels (1: no ladder); only members with an
            ``escalated(level)`` method climb it (a portfolio of none has one level).
    """

    name = "portfolio"
    checks_own_plans = True  # each member's plan is checked (_checked)
    supports_max_steps = True

    def __init__(self, members: Optional[Sequence[Planner]] = None, eliminate: bool = True,
                 levels: int = LEVELS):
        self.eliminate = bool(eliminate)
        self.members: List[Planner] = (list(members) if members is not None
                                       else [bounded_lpg(), bounded_kairos()])
        if not self.members:
            raise ValueError("members: give at least one planner")
        if int(levels) < 1:
            raise ValueError(f"levels must be a positive integer, got {levels!r}")
        climbs = any(callable(getattr(m, "escalated", None)) for m in self.members)
        self.levels = int(levels) if climbs else 1

    def members_at(self, level: int) -> List[Planner]:
        """The members of ladder level ``level``: level 0 the members, level k each member's
        ``escalated(k)`` (members that cannot escalate are left out: they would answer as at
        level 0)."""
        if level <= 0:
            return self.members
        return [m.escalated(level) for m in self.members  # type: ignore[attr-defined]
                if callable(getattr(m, "escalated", None))]

    def settings(self) -> Dict:
        settings = self.level_settings(0)
        if self.levels != 1:
            settings["levels"] = self.levels
        return settings

    def level_settings(self, level: int) -> Dict:
        """The settings of ladder level ``level`` alone (level 0: those of the portfolio
        without a ladder, so a level-0 cache key is the key of before the ladder)."""
        settings: Dict = {"members": [[m.name, m.settings()] for m in self.members_at(level)],
                          "eliminate": self.eliminate}
        if level > 0:
            settings["level"] = int(level)
        return settings

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None,
                   max_steps: Optional[int] = None) -> PlannerResult:
        """Climbs the effort ladder (:func:`escalate`) with :meth:`solve_level`."""
        return escalate(self.levels, lambda level: self.solve_level(
            level, domain_text, problem_text, time_limit, epsilon, max_steps))

    def solve_level(self, level: int, domain_text: str, problem_text: str, time_limit: float,
                    epsilon: Optional[float] = None,
                    max_steps: Optional[int] = None) -> PlannerResult:
        """One level of the ladder: its members in turn, the first valid plan wins."""
        eps = DEFAULT_EPSILON if epsilon is None else float(epsilon)
        began = time.perf_counter()
        tried: List[str] = []
        clock = False
        status = PlanStatus.TIMEOUT
        members = self.members_at(level)
        settings = self.level_settings(level)
        for member in members:
            left = time_limit - (time.perf_counter() - began)
            if left <= 0:
                clock = True
                tried.append(f"{member.name}: not tried, the time limit passed")
                break
            extra = {"max_steps": max_steps} if max_steps is not None and getattr(
                member, "supports_max_steps", False) else {}
            try:
                answer = member.solve_pddl(domain_text, problem_text, left, eps, **extra)
            except (RuntimeError, OSError) as e:  # e.g. a planner binary missing: next member
                answer = PlannerResult(PlanStatus.CRASH, None, member.name,
                                       reason=f"{type(e).__name__}: {e}", clock_limited=False)
            result = _checked(member, answer, domain_text, problem_text, eps)
            clock |= bool(result.clock_limited)
            if result.solved and result.plan is not None and self.eliminate:
                result = replace(result, plan=eliminate_actions(
                    result.plan, lambda plan: bool(check_texts(domain_text, problem_text, plan,
                                                               eps)), pairs=False))
            if result.solved and result.plan is not None:  # a SOLVED result has a plan
                if max_steps is None or len(result.plan.steps) <= max_steps:
                    return replace(result, planner=self.name, time=time.perf_counter() - began,
                                   settings=settings, clock_limited=clock,
                                   reason=f"found by {member.name}", effort_level=level)
                tried.append(f"{member.name}: a plan of {len(result.plan.steps)} steps, more "
                             f"than max_steps={max_steps}")
                continue
            tried.append(f"{member.name}: {result.status.value} ({result.reason})")
            if result.status is PlanStatus.UNSOLVABLE:  # the proof first, then who tried
                status = PlanStatus.UNSOLVABLE
                tried = tried[-1:] + [f"before it, {t}" for t in tried[:-1]]
                break
            if result.status in (PlanStatus.CRASH, PlanStatus.UNSUPPORTED) and \
                    status is PlanStatus.TIMEOUT and member is members[-1]:
                status = result.status
        return PlannerResult(status, None, self.name, time.perf_counter() - began,
                             reason="; ".join(tried)[:1000], settings=settings,
                             clock_limited=clock, effort_level=level)


def _quality(plan: TimeTriggeredPlan):
    return (round(plan.makespan, 6), len(plan.steps))


class BestPlanner:
    """The best plan of effort-bounded LPG-td runs with seeds ``1..seeds``, by makespan (then
    steps, then seed), or Kairos' when none finds one; :meth:`improve` then removes useless
    steps and starts every step as early as it can.

    Measured on the paper suite's nine deadline tasks: the best of 8 seeds reaches makespans
    of 0.37-0.57 of the deadline in about 0.65 s per task (one seed: 0.49-0.99).

    Args:
        seeds: LPG-td seeds tried (each bounded by effort).
        eliminate: run action elimination and left-shifting in :meth:`improve`.
        workers: LPG-td runs at once (threads driving subprocesses; the answer does not
            depend on it).
    """

    name = "best"
    checks_own_plans = True  # confirmed by unified-planning's validator

    def __init__(self, seeds: int = 8, eliminate: bool = True, workers: int = 2):
        if int(seeds) < 1:
            raise ValueError(f"seeds must be a positive integer, got {seeds!r}")
        self.seeds = int(seeds)
        self.eliminate = bool(eliminate)
        self.workers = max(1, int(workers))
        self.fallback = KairosPlanner()

    def settings(self) -> Dict:
        return {"seeds": self.seeds, "eliminate": self.eliminate,
                "lpg": bounded_lpg().settings(), "fallback": self.fallback.settings()}

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None) -> PlannerResult:
        eps = DEFAULT_EPSILON if epsilon is None else float(epsilon)
        began = time.perf_counter()

        def run(seed: int) -> PlannerResult:
            member = bounded_lpg(seed)
            return _checked(member, member.solve_pddl(domain_text, problem_text, time_limit,
                                                      eps), domain_text, problem_text, eps)

        with ThreadPoolExecutor(self.workers) as pool:
            results = list(pool.map(run, range(1, self.seeds + 1)))
        clock = any(r.clock_limited for r in results)
        solved = [(r, seed) for seed, r in enumerate(results, 1) if r.solved]
        if solved:
            # a SOLVED result has a plan (PlannerResult.plan)
            best, seed = min(solved, key=lambda rs: (
                _quality(cast(TimeTriggeredPlan, rs[0].plan)), rs[1]))
            return replace(best, planner=self.name, time=time.perf_counter() - began,
                           settings=self.settings(), clock_limited=clock,
                           reason=f"lpg seed {seed} of {self.seeds}")
        if any(r.status is PlanStatus.UNSOLVABLE for r in results):
            first = next(r for r in results if r.status is PlanStatus.UNSOLVABLE)
            return replace(first, planner=self.name, time=time.perf_counter() - began,
                           settings=self.settings(), clock_limited=clock)
        left = max(0.01, time_limit - (time.perf_counter() - began))
        result = self.fallback.solve_pddl(domain_text, problem_text, left, eps)
        return replace(result, planner=self.name, time=time.perf_counter() - began,
                       settings=self.settings(),
                       clock_limited=clock or bool(result.clock_limited),
                       reason=result.reason or "found by kairos")

    def improve(self, task, result: PlannerResult, epsilon: float) -> PlannerResult:
        """``result`` with its plan shortened (:func:`~planexec_env.planning.eliminate.shorten`)
        when ``eliminate`` is on; the shortened plan is confirmed by unified-planning's
        validator, else the plan is kept as it was."""
        if not (self.eliminate and result.solved) or result.plan is None:
            return result  # (a SOLVED result has a plan)

        began = time.perf_counter()
        domain, problem = task.domain_pddl, task.problem_pddl

        def valid(plan: TimeTriggeredPlan) -> bool:
            return bool(check_texts(domain, problem, plan, epsilon))

        shorter = shorten(task, result.plan, valid, epsilon)
        if shorter == result.plan:
            return result
        try:
            shorter = separate(task, shorter, epsilon)
        except (KeyError, ValueError):
            return result
        if not valid(shorter) or not validate_texts(domain, problem, shorter):
            return result
        return replace(result, plan=shorter, time=result.time + time.perf_counter() - began)
