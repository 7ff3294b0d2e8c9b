"""Fast Downward (LAMA), from the ``up-fast-downward`` wheel, driven by our own adapter.

For classical tasks only (STRIPS/ADL, no durative actions, no numeric fluents): Fast Downward
does not do temporal planning, and a temporal domain is reported as UNSUPPORTED. It is the
"replanning from scratch with LAMA" baseline (paper 003).

We run the wheel's driver ourselves, not through unified-planning's OneshotPlanner:
``python fast-downward.py --plan-file F --alias lama-first D P`` in a temporary folder. The
process runs in its own session and the whole group (driver, translator, search) is killed
when the hard limit passes. The sequential plan ``(a args)`` lines become a
:class:`TimeTriggeredPlan` with step ``k`` at time ``k`` and no duration. Fast Downward's exit
codes give the status (https://www.fast-downward.org/latest/documentation/exit-codes/).
"""

from __future__ import annotations

import importlib.resources
import math
import os
import re
import signal
import sys
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from .external import run_killable, task_files
from ..plans.time_triggered import PlanStep, TimeTriggeredPlan
from .result import PlannerResult, PlanStatus, ResultFields


_SOLVED = {0, 1, 2, 3}           # a plan, possibly with a limit hit afterwards (anytime aliases)
_UNSOLVABLE = {10, 11, 12, 13}   # proved by the translator or search, or search exhausted
_TIMEOUT = {21, 23, 24}
_OUT_OF_MEMORY = {20, 22}
_UNSUPPORTED = {34, 37}
_INPUT_ERROR = {31, 33, 36}


def fd_driver() -> str:
    """Path of the ``fast-downward.py`` driver shipped in the up-fast-downward wheel."""
    try:
        path = importlib.resources.files("up_fast_downward") / "downward" / "fast-downward.py"
    except ModuleNotFoundError:
        raise RuntimeError("up-fast-downward is not installed: pip install up-fast-downward") \
            from None
    if not path.is_file():
        raise RuntimeError(f"the Fast Downward driver is missing: {path}")
    return str(path)


def read_fd_plan(text: str, source: str = "fd plan") -> TimeTriggeredPlan:
    """Reads a sequential plan (``(a args)`` lines, ``;`` comments): step ``k`` at time ``k``."""
    steps: List[PlanStep] = []
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith(";"):
            continue
        m = re.fullmatch(r"\(\s*([^()]*?)\s*\)", stripped)
        if not m or not m.group(1):
            raise ValueError(f"{source}:{number}: not a plan step: {stripped!r}")
        words = m.group(1).lower().split()
        steps.append(PlanStep(float(len(steps)), words[0], tuple(words[1:]), None))
    return TimeTriggeredPlan(tuple(steps))


def _plan_file(tmp: str) -> Optional[str]:
    """``plan``, or the last ``plan.N`` of an anytime alias (e.g. ``lama``)."""
    single = os.path.join(tmp, "plan")
    if os.path.exists(single):
        return single
    numbered = [(int(n.split(".")[1]), n) for n in os.listdir(tmp)
                if re.fullmatch(r"plan\.\d+", n)]
    return os.path.join(tmp, max(numbered)[1]) if numbered else None


_NOISE = ("INFO", "Parsing", "->", "[t=", "Driver aborting", "translate exit code",
          "search exit code")


def _errors(stdout: str) -> str:
    """The last few lines of FD's output that are not progress logs: the error, on one line."""
    lines = [s.strip() for s in stdout.splitlines() if s.strip()]
    return " ".join([s for s in lines if not s.startswith(_NOISE)][-4:])[:300]


class FastDownwardPlanner:
    """Fast Downward with a LAMA configuration (first plan with ``lama-first``).

    Classical tasks only: Fast Downward has no durative actions.

    Args:
        alias: the driver's ``--alias`` (``lama-first``; ``lama`` is anytime and returns the
            last, best plan found before the limit).
        extra_args: more driver options, passed before the input files as they are.
    """

    name = "lama"
    checks_own_plans = True  # sound classical search, classical tasks only

    def __init__(self, alias: str = "lama-first", extra_args: Optional[List[str]] = None):
        self.alias = str(alias)
        self.extra_args = list(extra_args or [])

    def settings(self) -> Dict:
        return {"alias": self.alias, "extra_args": self.extra_args}

    def solve_pddl(self, domain_text: str, problem_text: str, time_limit: float,
                   epsilon: Optional[float] = None) -> PlannerResult:
        """Plans from scratch; ``epsilon`` is unused (the plan is sequential)."""
        with task_files(domain_text, problem_text, "planexec-fd-") as files:
            tmp = files.folder
            cmd = [sys.executable, fd_driver(), "--plan-file", files.path("plan"),
                   "--alias", self.alias,
                   # FD rounds its remaining CPU time down per component: one second more so
                   # its own limit is never the stricter one (the wall-clock kill is).
                   "--overall-time-limit", f"{math.ceil(time_limit) + 1}s",
                   *self.extra_args, files.domain, files.problem]
            run = run_killable(cmd, tmp, time_limit)
            elapsed = run.elapsed
            plan_file = _plan_file(tmp)  # an anytime alias may have written plans already
            plan_text = Path(plan_file).read_text() if plan_file else None
            if run.timed_out:
                if plan_text and "; cost =" in plan_text:  # complete (the cost line is last)
                    try:
                        return PlannerResult(PlanStatus.SOLVED, read_fd_plan(plan_text),
                                             self.name, elapsed, settings=self.settings())
                    except ValueError:
                        pass
                return PlannerResult(PlanStatus.TIMEOUT, None, self.name, elapsed,
                                     reason=f"no plan within {time_limit:g} s (fast downward "
                                            "killed)", settings=self.settings())
            stdout = run.stdout.replace(tmp + os.sep, "")  # "p.pddl", not the temp path
            stderr, returncode = run.stderr, run.returncode
        base = ResultFields(planner=self.name, time=elapsed, settings=self.settings())
        status, reason = classify(returncode, plan_text is not None, stdout,
                                  domain_text, elapsed, time_limit)
        tail = stderr[-1000:] + stdout[-1000:]
        if status is PlanStatus.SOLVED and plan_text is not None:  # SOLVED implies a plan
            try:
                return PlannerResult(status, read_fd_plan(plan_text, "fd plan"), **base)
            except ValueError as e:
                return PlannerResult(PlanStatus.CRASH, None, reason=str(e), stderr=tail, **base)
        return PlannerResult(status, None, reason=reason,
                             stderr=tail if status is PlanStatus.CRASH else "", **base)


def classify(code: int, has_plan: bool, stdout: str = "", domain_text: str = "",
             elapsed: float = 0.0, time_limit: float = math.inf) -> Tuple[PlanStatus, str]:
    """The status and reason for the driver's exit ``code``."""
    if code in _SOLVED and has_plan:
        return PlanStatus.SOLVED, ""
    if code in _UNSOLVABLE:
        return PlanStatus.UNSOLVABLE, f"fast downward: no plan exists (exit code {code})"
    if code in _TIMEOUT:
        return PlanStatus.TIMEOUT, f"no plan within {time_limit:g} s (exit code {code})"
    if code in _OUT_OF_MEMORY:
        return PlanStatus.CRASH, f"fast downward ran out of memory (exit code {code})"
    errors = _errors(stdout)
    if code in _UNSUPPORTED or (code in _INPUT_ERROR and (
            "invalid requirement" in errors.lower() or ":durative-action" in domain_text.lower())):
        return PlanStatus.UNSUPPORTED, (f"fast downward cannot plan for this task (classical "
                                        f"tasks only; exit code {code}): {errors}").rstrip(": ")
    # A component killed by a signal (e.g. the CPU limit's SIGKILL) is reported as 256 - sig.
    signum = -code if code < 0 else 256 - code if code > 128 else 0
    if signum in (signal.SIGKILL, signal.SIGXCPU) and elapsed >= 0.9 * time_limit:
        return PlanStatus.TIMEOUT, f"no plan within {time_limit:g} s (killed by signal {signum})"
    if code in _INPUT_ERROR:
        return PlanStatus.CRASH, f"fast downward could not read the task (exit code {code}): " \
                                 f"{errors}"
    if signum:
        return PlanStatus.CRASH, f"fast downward killed by signal {signum}"
    if code in _SOLVED:
        return PlanStatus.CRASH, f"fast downward exited with code {code} but wrote no plan"
    return PlanStatus.CRASH, f"fast downward exited with code {code}: {errors}".rstrip(": ")
