"""The bodies of ``planexec plan`` and ``planexec suite``: plan, validate, print.

Each function prints what the command prints and returns its exit code (0: every plan found
and valid, 1: otherwise); bad input (a PDDL error, an unknown planner) raises for the CLI to
report in one line.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Union

from . import plan_task
from .validate import validate
from ..domains.delivery.suite import load_suite
from ..task import load_task


def plan_command(domain: Union[str, Path], problem: Union[str, Path], *, planner: str = "best",
                 time_limit: float = 30.0, use_cache: bool = True) -> int:
    """``planexec plan``: plans the task of ``domain`` and ``problem``, prints the task's
    size, the planner's time and makespan, the plan and whether it validates."""
    task = load_task(domain, problem)
    result = plan_task(task, planner, time_limit, use_cache=use_cache)
    if not result.solved or result.plan is None:  # (a SOLVED result has a plan)
        print(f"; {planner}: {result.status.value}: {result.reason}", file=sys.stderr)
        if result.stderr:
            print(result.stderr, file=sys.stderr)
        return 1
    check = validate(task, result.plan)
    print(f"; task {task.name}: {len(task.actions)} ground actions, {task.num_props} "
          f"propositions, {task.num_fluents} numeric fluents")
    print(f"; planner {result.planner} in {result.time:.3f} s"
          f"{' (cached)' if result.cached else ''}; makespan {result.plan.makespan:.3f}")
    print(result.plan.to_text())
    print(f"; valid: {'yes' if check.valid else 'no: ' + check.reason}")
    return 0 if check.valid else 1


def suite_command(*, planner: str = "best", time_limit: float = 30.0,
                  use_cache: bool = True) -> int:
    """``planexec suite``: plans and validates every task of the paper suite, one line per
    task; 1 if any task is unsolved or its plan invalid."""
    failures = 0
    print(f"{'task':<24} {'actions':>7} {'plan':>5} {'makespan':>9} {'time s':>7}  valid")
    for entry in load_suite():
        task = entry.task()
        began = time.perf_counter()
        result = plan_task(task, planner, time_limit, use_cache=use_cache)
        elapsed = time.perf_counter() - began
        if result.solved and result.plan is not None:  # (a SOLVED result has a plan)
            ok = validate(task, result.plan)
            print(f"{entry.name:<24} {len(task.actions):>7} {len(result.plan):>5} "
                  f"{result.plan.makespan:>9.3f} {elapsed:>7.3f}  {'yes' if ok else 'NO'}")
            failures += not ok.valid
        else:
            print(f"{entry.name:<24} {len(task.actions):>7} {'-':>5} {'-':>9} {elapsed:>7.3f}"
                  f"  {result.status.value}: {result.reason}")
            failures += 1
    return 1 if failures else 0


__all__ = ["plan_command", "suite_command"]
