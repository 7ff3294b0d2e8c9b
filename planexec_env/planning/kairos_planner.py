"""Kairos (kairos-planner on PyPI), the default planner, run in a killable child process.

We hand Kairos the PDDL texts directly (its own parser gives file/line diagnostics), with
``anytime=False`` unless asked: the first plan is returned. Kairos cannot prove a deadline
infeasible quickly, so a timeout means "no plan found".

Every preset of the portfolio is bounded by search effort, not by the clock: a preset's
answer counts only if Kairos found it within that preset's number of expanded states, as
Kairos' own log reports them (the search is single-threaded and seeded, so the count at
which a plan appears is the same on every machine and under any load). A preset whose count
passes its bound is stopped and the next one tried. The time limit stays as a safety net
only: a call that ends on it is marked ``clock_limited`` (its answer may depend on the
machine's speed) and is never cached.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Dict, Optional, Sequence, Tuple, Union, cast

from ..plans.time_triggered import PlanStep, TimeTriggeredPlan, round_time
from .result import PlannerResult, PlanStatus, ResultFields
from .worker import shared_worker

#: Kairos search presets tried in turn, each with its bound on expanded states (see
#: KairosPlanner and the README's planner section for the measurements behind them).
DEFAULT_SEARCH: Tuple[Tuple[str, int], ...] = (
    ("lama-novelty", 1000), ("goals", 5000), ("ehc", 20000), ("auto", 20000))

#: Extra seconds the child gets beyond Kairos' own timeout before it is killed.
GRACE_SECONDS = 2.0

#: The child's status when no preset answered within its bound and no clock stopped one.
BOUNDS_EXHAUSTED = "BOUNDS_EXHAUSTED"

Preset = Union[str, Tuple[str, int], Sequence]


def _expansions(message: str) -> Optional[int]:
    """The expanded-state count in one of Kairos' search log lines ("(34 expanded, ...",
    "(151 steps, 3340 expanded)"), else None."""
    at = message.find(" expanded")
    if at < 0:
        return None
    start = at
    while start > 0 and message[start - 1].isdigit():
        start -= 1
    return int(message[start:at]) if start < at else None


def _goals_factor(message: str) -> Optional[int]:
    """The factor in the ``goals`` preset's "goals: limits 16 times larger" log line (it
    starts a phase with expansion limits that many times its first), else None."""
    if not message.startswith("goals: limits ") or not message.endswith(" times larger"):
        return None
    word = message[len("goals: limits "):-len(" times larger")]
    return int(word) if word.isdigit() else None


#: The ``goals`` preset's log line when one goal's search reaches its expansion limit.
GOAL_LIMIT_MARKER = "goals: expansion limit for the next goal"


def _run_preset(kairos, problem, opts, limit: int, max_factor: int = 0,
                max_goal_limits: int = 0) -> Dict:
    """One preset under its effort bound: its plans found within ``limit`` expansions (the
    last is the best), whether the bound stopped it, and whether the clock did. The
    ``goals`` preset searches in phases whose expansion limits grow 4 times each, logging
    each new phase, and logs no count while a phase plateaus: ``max_factor`` > 0 also stops
    it when a phase beyond that factor begins, and ``max_goal_limits`` > 0 when that many of
    its per-goal searches have reached their expansion limits (deterministic too: both end on
    Kairos' own expansion limits)."""
    goal_limits = [0]
    counted = [0]
    over = threading.Event()
    done = threading.Event()
    plans = []

    def on_log(level, channel, message):
        factor = _goals_factor(message) if max_factor > 0 else None
        if factor is not None and factor > max_factor:
            over.set()
            done.set()
        if max_goal_limits > 0 and message == GOAL_LIMIT_MARKER:
            goal_limits[0] += 1
            if goal_limits[0] >= max_goal_limits:
                over.set()
                done.set()
        n = _expansions(message)
        if n is not None:
            counted[0] = max(counted[0], n)
            if n > limit:
                over.set()
                done.set()

    def on_plan(plan, index, elapsed, optimal):
        if not over.is_set() and counted[0] <= limit:
            plans.append(plan)

    search = kairos.Planner().start(problem, opts, on_plan=on_plan, on_log=on_log)
    outcome = {}

    def wait():
        outcome["result"] = search.wait()
        done.set()

    waiter = threading.Thread(target=wait, daemon=True)
    waiter.start()
    done.wait()
    if over.is_set():
        search.stop()
    waiter.join()
    result = outcome["result"]
    if not over.is_set() and result.stats.expanded > limit:
        over.set()
        if not opts.anytime:
            plans.clear()  # the first plan came after the bound
    clock = result.stop_reason.name == "TIMEOUT"  # the safety net ended it, not the bound
    return {"plans": plans, "over": over.is_set(), "clock": clock, "result": result}


def _solve_in_child(domain_text: str, problem_text: str, options: Dict) -> Dict:
    """Runs in the worker process: plain data in, plain data out."""
    import kairos  # in the worker process only: the parent never loads the native planner

    try:
        domain = kairos.parse_domain(domain_text, "domain.pddl")
        problem = kairos.parse_problem(problem_text, domain, "problem.pddl")
    except kairos.PddlError as e:
        return {"status": "unsupported", "reason": str(e).splitlines()[0], "steps": None}
    presets = [tuple(p) for p in options.pop("search")]
    max_steps = options.pop("max_steps", None)
    max_factor = int(options.pop("goals_max_factor", 0))
    max_goal_limits = int(options.pop("goals_max_limits", 0))
    deadline = time.monotonic() + options["timeout"]
    clock_limited, tried, result, plan = False, [], None, None
    for k, (preset, limit) in enumerate(presets):
        opts = kairos.SearchOptions()
        for key, value in options.items():
            if key == "engine":
                value = kairos.Engine[str(value).upper()]
            setattr(opts, key, value)
        opts.log_level = kairos.LogLevel.DEBUG  # the expansion counts come with the log
        if preset != "auto":
            opts.search = preset
        # the safety net: three quarters of what is left (all of it for the last preset).
        # Only a search that runs long between two log lines (a plateau: Kairos cannot prove
        # a deadline unreachable) meets it; the later presets need far less time
        left = deadline - time.monotonic()
        opts.timeout = max(0.01, left if k == len(presets) - 1 else 0.75 * left)
        goals = preset == "goals"
        run = _run_preset(kairos, problem, opts, int(limit), max_factor if goals else 0,
                          max_goal_limits if goals else 0)
        result = run["result"]
        clock_limited |= run["clock"]
        tried.append(f"{preset}: " + ("the safety net" if run["clock"] else "over its bound"
                                      if run["over"] else result.status.name.lower()))
        if run["plans"]:
            length = len(run["plans"][-1].steps)
            if max_steps is None or length <= max_steps:
                plan = run["plans"][-1]
                break
            tried[-1] = f"{preset}: a plan of {length} steps, more than max_steps={max_steps}"
            continue
        if result.status == kairos.Status.UNSOLVABLE and not run["over"]:
            break
        if time.monotonic() >= deadline and k < len(presets) - 1:
            clock_limited = True  # the presets left were not tried: the clock decided
            break
    assert result is not None  # presets is never empty (KairosPlanner rejects an empty search)
    steps = None
    if plan is not None:
        steps = [(s.time, s.name, list(s.args), s.duration if plan.temporal else None)
                 for s in plan.steps]
    status = "SOLVED" if plan is not None else result.status.name
    if plan is None and not clock_limited and status in ("SOLVED", "CANCELLED", "TIMEOUT"):
        status = BOUNDS_EXHAUSTED  # stopped by a bound (a plan after it does not count)
    elif plan is None and status in ("SOLVED", "CANCELLED"):  # stopped, the clock deciding
        status = "TIMEOUT"
    # Kairos' diagnostics after a clock stop carry state counts and seconds: left out, so
    # that the reason stays a function of the inputs where the answer is
    notes = [] if clock_limited else [str(d) for d in result.diagnostics]
    return {"status": status, "search": preset, "clock_limited": clock_limited,
            "reason": "; ".join(tried + notes)[:500], "steps": steps}


_STATUS = {
    "SOLVED": PlanStatus.SOLVED,
    BOUNDS_EXHAUSTED: PlanStatus.TIMEOUT,  # "no plan found", as a timeout, but deterministic
    "UNSOLVABLE": PlanStatus.UNSOLVABLE,
    # an incomplete search ended without a plan (up-kairos: UNSOLVABLE_INCOMPLETELY): not a
    # proof, so no claim that no plan exists (a TIMEOUT no clock decided, as a bound)
    "NO_PLAN_FOUND": PlanStatus.TIMEOUT,
    "TIMEOUT": PlanStatus.TIMEOUT,
    "CANCELLED": PlanStatus.TIMEOUT,
    "OUT_OF_MEMORY": PlanStatus.CRASH,
    "GROUNDING_TOO_LARGE": PlanStatus.CRASH,
    "UNSUPPORTED": PlanStatus.UNSUPPORTED,
    "INVALID_INPUT": PlanStatus.UNSUPPORTED,
    "INTERNAL_ERROR": PlanStatus.CRASH,
    "unsupported": PlanStatus.UNSUPPORTED,
}


def _preset(entry: Preset, default_limit: int) -> Tuple[str, int]:
    if isinstance(entry, str):
        return entry, default_limit
    # not a str here; mypy keeps str in the narrowed type since a str is a Sequence
    name, limit = cast("Tuple[Any, Any]", entry)
    if not isinstance(name, str) or int(limit) < 1:
        raise ValueError(f"search: each entry is a preset name or (name, max_expansions >= 1),"
                         f" got {entry!r}")
    return name, int(limit)


class KairosPlanner:
    """The Kairos temporal/numeric planner.

    The default is a portfolio of Kairos' search presets tried in turn, each bounded by a
    number of expanded states (deterministic: the same answer under any load). Measured on
    the paper suite (README), ``lama-novelty`` finds short plans but costs 1-3 ms per
    expansion and needs up to 4,309 on one task; ``goals`` needs up to 4,101 at about 0.2 ms
    each; Kairos' ``auto`` preset returns plans of up to 994 steps (the battery fluent defeats
    duplicate detection and the search wanders).

    Args:
        search: one Kairos search preset, or a sequence of presets tried in turn; each entry
            a name (bounded by ``max_expansions``) or ``(name, max_expansions)``.
        anytime: keep improving the plan within the bound (default False: first plan).
        engine: Kairos engine ("auto", "m1", "m2", "m3").
        seed: Kairos' search seed.
        threads: search threads (1: a multi-threaded search is not deterministic).
        max_expansions: the bound of the entries given by name only.
        goals_max_factor: the ``goals`` preset also stops when a phase of larger expansion
            limits than this factor begins (0: no phase bound); see :func:`_run_preset`.
        goals_max_limits: the ``goals`` preset also stops when this many of its per-goal
            searches have reached their expansion limits (0: no such bound).
    """

    name = "kairos"
    checks_own_plans = True  # Kairos validates the plans it returns
    supports_max_steps = True

    def __init__(self, search: Union[Preset, Sequence[Preset]] = DEFAULT_SEARCH,
                 anytime: bool = False, engine: str = "auto", seed: int = 0, threads: int = 1,
                 max_expansions: int = 20000, goals_max_factor: int = 0,
                 goals_max_limits: int = 0):
        single = isinstance(search, str) or (len(search) == 2 and isinstance(search[1], int))
        entries = [cast(Preset, search)] if single else list(cast(Sequence[Preset], search))
        if not entries:
            raise ValueError("search: give at least one Kairos search preset")
        self.search = tuple(_preset(e, max_expansions) for e in entries)
        self.anytime = bool(anytime)
        self.engine = engine
        self.seed = int(seed)
        self.threads = int(threads)
        self.goals_max_factor = int(goals_max_factor)
        self.goals_max_limits = int(goals_max_limits)

    def settings(self) -> Dict:
        settings = {"search": [list(p) for p in self.search], "anytime": self.anytime,
                    "engine": self.engine, "seed": self.seed, "threads": self.threads}
        if self.goals_max_factor:
            settings["goals_max_factor"] = self.goals_max_factor
        if self.goals_max_limits:
            settings["goals_max_limits"] = self.goals_max_limits
        return settings

    def escalated(self, level: int) -> "KairosPlanner":
        """This planner at level ``level`` of an effort ladder
        (:func:`~planexec_env.planning.portfolio.escalate`): every preset's expansion bound,
        and the ``goals`` preset's phase factor and per-goal limits when they are set,
        ``4 ** level`` times larger (level 0: itself). Still bounded by effort alone."""
        if level <= 0:
            return self
        factor = 4 ** int(level)
        return KairosPlanner(tuple((name, limit * factor) for name, limit in self.search),
                             self.anytime, self.engine, self.seed, self.threads,
                             goals_max_factor=self.goals_max_factor * factor,
                             goals_max_limits=self.goals_max_limits * factor)

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None,
                   max_steps: Optional[int] = None) -> PlannerResult:
        """Plans the texts; ``max_steps``: a preset's plan with more steps does not count (the
        next preset is tried), for callers whose layout holds plans up to a length."""
        options = dict(search=[list(p) for p in self.search], timeout=float(time_limit),
                       anytime=self.anytime, engine=self.engine, seed=self.seed,
                       threads=self.threads, max_steps=max_steps,
                       goals_max_factor=self.goals_max_factor,
                       goals_max_limits=self.goals_max_limits)
        if epsilon is not None:
            options["epsilon"] = float(epsilon)
        began = time.perf_counter()
        outcome = shared_worker(self.name).call(
            __name__, "_solve_in_child", (domain_text, problem_text, options),
            hard_limit=time_limit + GRACE_SECONDS)
        elapsed = time.perf_counter() - began
        base = ResultFields(planner=self.name, time=elapsed, settings=self.settings())
        if outcome.kind == "timeout":
            return PlannerResult(PlanStatus.TIMEOUT, None, reason=(
                f"no plan within {time_limit:g} s; {outcome.message}"), clock_limited=True,
                **base)
        if outcome.kind != "ok":
            return PlannerResult(PlanStatus.CRASH, None, reason="kairos crashed",
                                 stderr=outcome.message[-2000:], **base)
        data = outcome.value
        clock = bool(data.get("clock_limited"))
        if data["steps"] is not None:
            plan = TimeTriggeredPlan(tuple(
                PlanStep(round_time(t), a.lower(), tuple(x.lower() for x in args),
                         None if d is None else round_time(d))
                for t, a, args, d in data["steps"]))
            return PlannerResult(PlanStatus.SOLVED, plan, clock_limited=clock, **base)
        status = _STATUS.get(data["status"], PlanStatus.CRASH)
        reason = {PlanStatus.TIMEOUT: f"no plan within {time_limit:g} s",
                  PlanStatus.UNSOLVABLE: "kairos: no plan exists"}.get(status, "")
        if data["status"] == BOUNDS_EXHAUSTED:
            reason = "no plan within the presets' expansion bounds"
        elif data["status"] == "NO_PLAN_FOUND":
            reason = "kairos: no plan found by an incomplete search (not a proof)"
        reason = f"{reason or 'kairos: ' + data['status'].lower()} ({data['reason']})"
        return PlannerResult(status, None, reason=reason, clock_limited=clock, **base)
