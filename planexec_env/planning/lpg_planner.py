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

import os
import shutil
import stat
from pathlib import Path
from typing import Dict, List, Optional

from .external import run_killable, task_files
from .plan import TimeTriggeredPlan
from .result import PlannerResult, PlanStatus


def lpg_binary() -> str:
    """Path of an executable LPG-td binary (the wheel installs it without the x bit)."""
    import importlib.util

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
        from ..task.loader import cache_dir

        copy = cache_dir() / "bin" / "lpg"
        copy.parent.mkdir(parents=True, exist_ok=True)
        if not copy.exists():
            shutil.copy2(path, copy)
            copy.chmod(0o755)
        return str(copy)


class LPGPlanner:
    """LPG-td 1.4 (local search; first plan with ``-n 1``).

    Args:
        seed: LPG's random seed (``-seed``), so runs are repeatable.
        extra_args: more command-line options, passed as they are.
    """

    name = "lpg"

    def __init__(self, seed: int = 1, extra_args: Optional[List[str]] = None):
        self.seed = int(seed)
        self.extra_args = list(extra_args or [])

    def settings(self) -> Dict:
        return {"seed": self.seed, "extra_args": self.extra_args}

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
            cmd += self.extra_args
            run = run_killable(cmd, files.folder, time_limit)
            if run.timed_out:
                return PlannerResult(PlanStatus.TIMEOUT, None, self.name, run.elapsed,
                                     reason=f"no plan within {time_limit:g} s (lpg killed)",
                                     settings=self.settings())
            elapsed, stdout = run.elapsed, run.stdout
            base = dict(planner=self.name, time=elapsed, settings=self.settings())
            tail = run.stderr[-1000:] + stdout[-1000:]
            if run.returncode < 0:
                return PlannerResult(PlanStatus.CRASH, None, reason=(
                    f"lpg killed by signal {-run.returncode}"), stderr=tail, **base)
            written = Path(out).read_text() if os.path.exists(out) else None
            if written is not None and any(line.strip().lower() == "no solution"
                                           for line in written.splitlines()):
                # LPG-ADAPT writes its verdict into the plan file
                return PlannerResult(PlanStatus.UNSOLVABLE, None,
                                     reason="lpg: no solution", **base)
            if written is not None:
                try:
                    plan = TimeTriggeredPlan.from_text(written, "lpg plan")
                except ValueError as e:
                    return PlannerResult(PlanStatus.CRASH, None, reason=str(e), stderr=tail,
                                         **base)
                return PlannerResult(PlanStatus.SOLVED, plan, **base)
            text = stdout.lower()
            if "unsolvable" in text or "no solution" in text or "goals are not reachable" in text:
                return PlannerResult(PlanStatus.UNSOLVABLE, None, reason="lpg: no plan exists",
                                     **base)
            if run.returncode != 0:
                return PlannerResult(PlanStatus.CRASH, None, reason=(
                    f"lpg exited with code {run.returncode}"), stderr=tail, **base)
            if "max time" in text or "cpu time" in text or elapsed >= time_limit * 0.9:
                return PlannerResult(PlanStatus.TIMEOUT, None, reason=(
                    f"no plan within {time_limit:g} s"), **base)
            return PlannerResult(PlanStatus.UNSOLVABLE, None, reason="lpg found no plan",
                                 stderr=tail, **base)
