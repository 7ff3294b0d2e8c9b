"""Compile and plan time per paper-suite task, for each planner; prints a Markdown table.

    python benchmarks/planning.py [--planners best,portfolio,kairos,lpg] [--time-limit 30]

Compile = PDDLReader parse + grounding + compilation (no cache). Plan = one planner call
(no plan cache) including the worker round trip and epsilon separation; every plan is
validated with unified-planning's validator (not timed). "deadline ratio": the plan's
makespan over the task's deadline, worst of the nine deadline tasks (issue #19's target: 0.8).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
import warnings

warnings.filterwarnings("ignore")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planners", default="best,portfolio,kairos,lpg")
    parser.add_argument("--time-limit", type=float, default=30.0)
    args = parser.parse_args()

    from planexec_env.domains.delivery import DOMAIN_FILE
    from planexec_env.domains.delivery.suite import load_suite
    from planexec_env.planning import plan_task
    from planexec_env.planning.validate import validate
    from planexec_env.task import compile_files

    entries = load_suite()
    compile_times, tasks = [], []
    for e in entries:
        began = time.perf_counter()
        tasks.append(compile_files(DOMAIN_FILE, e.problem_file))
        compile_times.append(time.perf_counter() - began)
    planners = args.planners.split(",")
    rows = {}
    for planner in planners:
        times, steps, makespans, solved, valid = [], [], [], 0, 0
        ratios, clock = [], 0
        for entry, task in zip(entries, tasks):
            result = plan_task(task, planner, args.time_limit, use_cache=False)
            times.append(result.time)
            clock += bool(result.clock_limited)
            if result.solved and entry.deadline:
                ratios.append(result.plan.makespan / entry.deadline)
            if result.solved:
                solved += 1
                valid += validate(task, result.plan).valid
                steps.append(len(result.plan))
                makespans.append(result.plan.makespan)
        rows[planner] = (times, steps, makespans, solved, valid, ratios, clock)

    print(f"# planexec planning benchmark, {time.strftime('%Y-%m-%d')}, "
          f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"paper suite: {len(tasks)} tasks; compile (parse+ground): median "
          f"{statistics.median(compile_times):.3f} s, max {max(compile_times):.3f} s; ground "
          f"actions median {statistics.median(len(t.actions) for t in tasks):.0f}, max "
          f"{max(len(t.actions) for t in tasks)}")
    print()
    print("| planner | solved | valid | plan time median (s) | plan time max (s) "
          "| steps median / max | makespan median / max | deadline ratio max | clock-limited |")
    print("|---|---|---|---|---|---|---|---|---|")
    for planner, (times, steps, makespans, solved, valid, ratios, clock) in rows.items():
        print(f"| {planner} | {solved}/{len(tasks)} | {valid}/{solved} "
              f"| {statistics.median(times):.3f} | {max(times):.3f} "
              f"| {statistics.median(steps):.0f} / {max(steps)} "
              f"| {statistics.median(makespans):.1f} / {max(makespans):.1f} "
              f"| {max(ratios, default=float('nan')):.2f} | {clock} |")


if __name__ == "__main__":
    main()
