"""LPG-td, with the binary shipped inside the ``up-lpg`` wheel, driven by our own adapter.

up-lpg's own plan parser rejects LPG's temporal output (LPG writes ``[14.0000])``), so we run
the binary ourselves: PDDL texts into a temporary folder, ``lpg -o D -f P -n 1 -out F``, the
plan read from ``F`` by :meth:`TimeTriggeredPlan.from_text`. The process runs in its own
session and the whole group is killed when the hard limit passes.

Plan adaptation (:meth:`LPGPlanner.adapt`) uses LPG's ``-input_plan FILE``. Note: LPG-td
crashes on ``-input_plan`` when the problem has a fuel metric; the crash is reported as a
CRASH result with LPG's output, never an exception.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import stat
from pathlib import Path
from typing import Dict, List, Optional, TypedDict

from .external import run_killable, task_files
from ..plans.time_triggered import TimeTriggeredPlan
from .result import PlannerResult, PlanStatus, ResultFields
from ..task.loader import cache_dir


def lpg_binary() -> str:
    """Path of an executable LPG-td binary (the wheel installs it without the x bit)."""
    spec = importlib.util.find_spec("up_lpg")
    if spec is None or spec.origin is None:
        raise RuntimeError("up-lpg is not installed: pip install up-lpg")
    path = Path(spec.origin).parent / "lpg"
    if not path.exists():
        raise RuntimeError(f"the LPG binary is missing from {path.parent}")
    if os.access(path, os.X_OK):
        return str(path)
    try:
        path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        return str(path)
    except OSError:  # read-only site-packages: use a private executable copy
        copy = cache_dir() / "bin" / "lpg"
        copy.parent.mkdir(parents=True, exist_ok=True)
        if not copy.exists():
            shutil.copy2(path, copy)
            copy.chmod(0o755)
        return str(copy)


class LPGEffort(TypedDict, total=False):
    """Effort settings of :class:`LPGPlanner` (its keyword arguments of the same names)."""

    search_steps: int
    restarts: int
    repeats: int
    best_first: bool


#: LPG's own effort settings, and the command-line flag of each (``best_first`` is a switch).
LPG_DEFAULTS: Dict[str, int] = dict(search_steps=500, restarts=9, repeats=5, best_first=True)
_FLAGS = dict(search_steps="-search_steps", restarts="-restarts", repeats="-repeats")

#: The bounds of :func:`bounded_lpg`: two restarts of one repeat, no best-first fallback.
BOUNDED = LPGEffort(restarts=2, repeats=1, best_first=False)


class LPGPlanner:
    """LPG-td 1.4 (local search; first plan with ``-n 1``).

    LPG's local search is bounded by effort: ``search_steps`` in its first restart, at most
    ``restarts`` restarts, each repeated at most ``repeats`` times; with the seed fixed, the
    same inputs give the same plan on any machine and under any load (measured: identical
    plans from runs at once on a busy machine). When the local search gives up, LPG runs a
    best-first search whose effort is not bounded; ``best_first=False`` switches it off, so
    that every call ends on its effort bound ("search limit exceeded"). LPG-td is not
    complete for PDDL2.1 (it cannot plan required concurrency), so none of its negative
    answers is a proof: "search limit exceeded", "goals can not be reached", "problem proven
    unsolvable" all come back as a TIMEOUT that is not clock-limited ("no plan found", the
    verdict in the reason), never UNSOLVABLE. The CPU-time limit (``-cputime``) and the kill
    stay as the safety net: a call that ends on them is marked ``clock_limited``.

    Args:
        seed: LPG's random seed (``-seed``), so runs are repeatable.
        extra_args: more command-line options, passed as they are.
        search_steps, restarts, repeats: LPG's effort bounds (its defaults: 500, 9, 5).
        best_first: keep LPG's unbounded best-first fallback (LPG's default).
    """

    name = "lpg"
    checks_own_plans = False  # returns invalid plans on some tasks with TILs

    def __init__(self, seed: int = 1, extra_args: Optional[List[str]] = None,
                 search_steps: int = 500, restarts: int = 9, repeats: int = 5,
                 best_first: bool = True):
        self.seed = int(seed)
        self.extra_args = list(extra_args or [])
        for name, value in (("search_steps", search_steps), ("restarts", restarts),
                            ("repeats", repeats)):
            if int(value) < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        self.search_steps, self.restarts, self.repeats = (int(search_steps), int(restarts),
                                                           int(repeats))
        self.best_first = bool(best_first)

    def _effort(self) -> Dict:
        return {name: getattr(self, name) for name in LPG_DEFAULTS}

    def settings(self) -> Dict:
        settings = {"seed": self.seed, "extra_args": self.extra_args}
        if self._effort() != LPG_DEFAULTS:  # LPG's defaults keep the settings (cache keys)
            settings.update(self._effort())
        return settings

    def _bounds(self) -> List[str]:
        """The command-line options of the settings that differ from LPG's defaults."""
        args = []
        for name, flag in _FLAGS.items():
            if getattr(self, name) != LPG_DEFAULTS[name]:
                args += [flag, str(getattr(self, name))]
        if not self.best_first:
            args.append("-nobestfirst")
        return args

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None) -> PlannerResult:
        return self._run(domain_text, problem_text, time_limit, input_plan=None)

    def adapt(self, domain_text: str, problem_text: str, plan: TimeTriggeredPlan,
              time_limit: float) -> PlannerResult:
        """Repairs ``plan`` for the (changed) problem with LPG's ``-input_plan`` (LPG-ADAPT)."""
        return self._run(domain_text, problem_text, time_limit, input_plan=plan)

    def _run(self, domain_text, problem_text, time_limit, input_plan) -> PlannerResult:
        with task_files(domain_text, problem_text, "planexec-lpg-") as files:
            out = files.path("plan")
            cmd = [lpg_binary(), "-o", files.domain, "-f", files.problem, "-n", "1", "-out", out,
                   "-seed", str(self.seed), "-cputime", str(max(1, int(round(time_limit))))]
            if input_plan is not None:
                plan_file = files.path("input.plan")
                Path(plan_file).write_text(input_plan.to_text() + "\n")
                cmd += ["-input_plan", plan_file]
            cmd += self._bounds() + self.extra_args
            run = run_killable(cmd, files.folder, time_limit)
            if run.timed_out:
                return PlannerResult(PlanStatus.TIMEOUT, None, self.name, run.elapsed,
                                     reason=f"no plan within {time_limit:g} s (lpg killed)",
                                     settings=self.settings(), clock_limited=True)
            elapsed, stdout = run.elapsed, run.stdout
            base = ResultFields(planner=self.name, time=elapsed, settings=self.settings())
            tail = run.stderr[-1000:] + stdout[-1000:]
            if run.returncode < 0:
                return PlannerResult(PlanStatus.CRASH, None, reason=(
                    f"lpg killed by signal {-run.returncode}"), stderr=tail, **base)
            written = Path(out).read_text() if os.path.exists(out) else None
            text = stdout.lower()
            if "max time exceeded" in text:
                return PlannerResult(PlanStatus.TIMEOUT, None, reason=(
                    f"no plan within {time_limit:g} s of CPU time (lpg)"), clock_limited=True,
                    **base)
            for marker, verdict in _VERDICTS[:-1]:  # its analyses: before the plan file
                if marker in text:
                    return _gave_up(verdict, base)
            if written is not None and any(line.strip().lower() == "no solution"
                                           for line in written.splitlines()):
                # LPG-ADAPT writes its verdict into the plan file
                return _gave_up("lpg: no solution", base)
            if written is not None:
                try:
                    plan = TimeTriggeredPlan.from_text(written, "lpg plan")
                except ValueError as e:
                    return PlannerResult(PlanStatus.CRASH, None, reason=str(e), stderr=tail,
                                         **base)
                return PlannerResult(PlanStatus.SOLVED, plan, **base)
            if _VERDICTS[-1][0] in text:  # printed by every restart, so after the plan file
                return _gave_up(_VERDICTS[-1][1], base)
            if run.returncode != 0:
                return PlannerResult(PlanStatus.CRASH, None, reason=(
                    f"lpg exited with code {run.returncode}"), stderr=tail, **base)
            if "max time" in text or "cpu time" in text or elapsed >= time_limit * 0.9:
                return PlannerResult(PlanStatus.TIMEOUT, None, reason=(
                    f"no plan within {time_limit:g} s"), **base)
            return _gave_up("lpg found no plan", base, stderr=tail)

    def escalated(self, level: int) -> "LPGPlanner":
        """This planner at level ``level`` of an effort ladder
        (:func:`~planexec_env.planning.portfolio.escalate`): ``2 ** level`` times the restarts
        (level 0: itself). LPG-td's restarts grow slower than Kairos' expansions: on the
        false-dead-end repro, 8 restarts of 500 steps take 0.4 s and 32 take 17 s."""
        if level <= 0:
            return self
        return LPGPlanner(self.seed, self.extra_args, self.search_steps,
                          self.restarts * 2 ** int(level), self.repeats, self.best_first)


#: LPG-td's negative verdicts, in the order they are checked: its planning-graph analyses of
#: the problem's classical skeleton found the goals unreachable, or (last) its search gave up.
#: None is a proof for PDDL2.1: LPG-td cannot plan required concurrency (an action that
#: needs another's effect over all, ``tests/data/false_dead_end``), so its skeleton
#: analyses and its best-first search may declare a solvable temporal problem unsolvable.
_VERDICTS = (
    ("goals of the planning problem can not be reached", "lpg: the goals cannot be reached"),
    ("problem proven unsolvable", "lpg: its best-first search space is empty"),
    ("unsolvable since at the fixpoint level", "lpg: the goals are mutex or not reachable"),
    ("no plan will solve it", "lpg: the goal simplifies to false"),
    ("search limit exceeded", "no plan within lpg's search bounds"),
)


def _gave_up(verdict: str, base: ResultFields, stderr: str = "") -> PlannerResult:
    """LPG-td's negative answer: a TIMEOUT that no clock decided ("no plan found"), never
    UNSOLVABLE (see :data:`_VERDICTS`)."""
    return PlannerResult(PlanStatus.TIMEOUT, None, reason=f"{verdict} (not a proof)",
                         stderr=stderr, clock_limited=False, **base)


def bounded_lpg(seed: int = 1) -> LPGPlanner:
    """LPG-td with every part of its search bounded by effort (:data:`BOUNDED`)."""
    return LPGPlanner(seed=seed, **BOUNDED)
