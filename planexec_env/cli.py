"""The ``planexec`` command line.

    planexec plan DOMAIN PROBLEM [--planner kairos|lpg] [--time-limit S]
    planexec suite                     # plans and validates every task of the paper suite

Bad input is reported in one line on stderr with exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import List, Optional

from .errors import PlanexecError


def _plan(args) -> int:
    from .planning import plan_task
    from .planning.validate import validate
    from .task import load_task

    task = load_task(args.domain, args.problem)
    result = plan_task(task, args.planner, args.time_limit, use_cache=not args.no_cache)
    if not result.solved:
        print(f"; {args.planner}: {result.status.value}: {result.reason}", file=sys.stderr)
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


def _suite(args) -> int:
    import time

    from .domains.delivery.suite import load_suite
    from .planning import plan_task
    from .planning.validate import validate

    failures = 0
    print(f"{'task':<24} {'actions':>7} {'plan':>5} {'makespan':>9} {'time s':>7}  valid")
    for entry in load_suite():
        task = entry.task()
        began = time.perf_counter()
        result = plan_task(task, args.planner, args.time_limit, use_cache=not args.no_cache)
        elapsed = time.perf_counter() - began
        if result.solved:
            ok = validate(task, result.plan)
            print(f"{entry.name:<24} {len(task.actions):>7} {len(result.plan):>5} "
                  f"{result.plan.makespan:>9.3f} {elapsed:>7.3f}  {'yes' if ok else 'NO'}")
            failures += not ok.valid
        else:
            print(f"{entry.name:<24} {len(task.actions):>7} {'-':>5} {'-':>9} {elapsed:>7.3f}"
                  f"  {result.status.value}: {result.reason}")
            failures += 1
    return 1 if failures else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="planexec", description=(
        "Robust execution of PDDL2.1 temporal plans as RL environments."))
    sub = parser.add_subparsers(dest="command", required=True)
    plan = sub.add_parser("plan", help="plan a task and validate the plan")
    plan.add_argument("domain")
    plan.add_argument("problem")
    suite = sub.add_parser("suite", help="plan and validate every task of the paper suite")
    for p in (plan, suite):
        p.add_argument("--planner", choices=["kairos", "lpg"], default="kairos")
        p.add_argument("--time-limit", type=float, default=10.0, metavar="S")
        p.add_argument("--no-cache", action="store_true", help="bypass the plan cache")
    plan.set_defaults(run=_plan)
    suite.set_defaults(run=_suite)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    warnings.filterwarnings("ignore", message="pkg_resources is deprecated")
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except PlanexecError as e:
        print(f"planexec: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
