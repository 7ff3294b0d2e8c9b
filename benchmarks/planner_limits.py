"""Audit the episodes that failed on a planner bound: were they dead ends, or the planner's?

    python benchmarks/planner_limits.py results/hard [--limit 12] [--out DIR]

An episode whose last REPAIR found no plan without a proof (``planner_limited``) charges the
dispatcher for a failure that may be the repair planner's effort bound. For each such episode of
a results file (deterministically ordered, one per distinct (task, seed) start, up to
``--limit``), this script:

1. replays it with the results' own configuration (``EpisodeRunner``); it must fail on a
   planner limit again, else it is reported as not replayed (an episode that met a
   wall-clock safety net may not replay);
2. rebuilds the failing repair as its own problem file (``PlannerRepairer.last_problem``),
   written to ``--out``;
3. runs an offline search far stronger than the env's top effort level: the repair portfolio
   one level above its ladder (Kairos' bounds 4 times level 2's, LPG-td's restarts twice), then
   the initial-plan planner with ``--seeds`` LPG-td seeds, then the temporal relaxation's goal
   loss proof once more;
4. prints one row each: "false dead end" (a plan exists: the dispatcher was charged for the
   planner's bound), "dead end" (proved), or "undecided" (no plan, no proof).

Every search is bounded by effort; ``--seconds`` is each call's wall-clock safety net only,
marked in the row when it is met.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import sys
import time
from dataclasses import fields
from pathlib import Path
from typing import Dict, List, Tuple

from planexec_env.planning import BestPlanner
from planexec_env.planning.portfolio import LEVELS, PortfolioPlanner
from planexec_env.planning.reference import load_task_text
from planexec_env.task.reachability import unreachable_goals
from training.evaluate import EpisodeRunner, EvalConfig
from training.results import results_file

Row = Dict[str, object]


def limited_rows(db: Path, limit: int) -> Tuple[dict, List[Row]]:
    """The configuration and the planner-limited failures of a results file, one per
    distinct (task, seed), in (task, policy, run) order."""
    con = sqlite3.connect(db)
    configs = con.execute("select config from configs").fetchall()
    if len(configs) != 1:
        sys.exit(f"{db}: holds {len(configs)} configurations; audit one at a time")
    config = json.loads(configs[0][0])
    con.row_factory = sqlite3.Row
    rows, seen = [], set()
    for r in con.execute("select * from episodes where success = 0 and planner_limited = 1 "
                         "order by task, policy, run"):
        if (r["task"], r["seed"]) not in seen:
            seen.add((r["task"], r["seed"]))
            rows.append(dict(r))
    return config, rows[:limit]


def replay_config(config: dict, row: Row) -> EvalConfig:
    known = {f.name for f in fields(EvalConfig)}
    kwargs = {k: v for k, v in config.items() if k in known}
    kwargs.update(policies=(row["policy"],), tasks=(row["task"],))
    return EvalConfig(**kwargs)


def audit(config: dict, row: Row, out: Path, seeds: int, seconds: float) -> Row:
    """One episode's replay and offline search (see the module docstring)."""
    runner = EpisodeRunner(replay_config(config, row))
    key = (str(row["task"]), str(row["policy"]), int(row["run"]))  # type: ignore[call-overload]
    again = runner.run(key)
    result: Row = {"task": row["task"], "policy": row["policy"], "run": row["run"],
                   "clock_limited": int(row["clock_limited"] or 0)}
    # an episode that met a wall-clock net may end on the other kind of planner limit when
    # replayed on a machine under another load: its last repair is audited all the same
    if again["success"] or not again["planner_limited"]:
        return dict(result, verdict="not replayed", detail=str(again["failure_reason"])[:80])
    _, env = runner.policy(str(row["policy"]))
    repairer = env.unwrapped.repairer
    domain_text, problem_text = repairer.last_problem
    path = out / f"{row['task']}_{row['policy']}_{row['run']}.pddl"
    path.write_text(problem_text)
    task = load_task_text(env.unwrapped.task, problem_text)
    why = unreachable_goals(task, task.init_bits(), task.init_values,
                            [(t.time, t.prop, t.value) for t in task.tils])
    if why is not None:
        return dict(result, verdict="dead end", detail=why[:80], file=path.name)
    began = time.perf_counter()
    searches = (("portfolio level %d" % LEVELS, lambda: PortfolioPlanner(levels=LEVELS + 1)
                 .solve_level(LEVELS, domain_text, problem_text, seconds)),
                (f"best of {seeds} lpg-td seeds", lambda: BestPlanner(seeds=seeds).solve_pddl(
                    domain_text, problem_text, seconds)))
    clock = False
    for name, search in searches:
        answer = search()
        clock |= bool(answer.clock_limited)
        if answer.solved:
            return dict(result, verdict="false dead end", detail=f"{name}: makespan "
                        f"{answer.plan.makespan:.1f}", file=path.name, clock=int(clock),
                        seconds=round(time.perf_counter() - began, 1))
        if answer.status.name == "UNSOLVABLE":
            return dict(result, verdict="dead end", detail=f"{name}: {answer.reason[:60]}",
                        file=path.name, clock=int(clock),
                        seconds=round(time.perf_counter() - began, 1))
    return dict(result, verdict="undecided", detail="no plan, no proof", file=path.name,
                clock=int(clock), seconds=round(time.perf_counter() - began, 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="a results.sqlite or the folder holding it")
    parser.add_argument("--limit", type=int, default=12, help="episodes to audit")
    parser.add_argument("--seeds", type=int, default=16, help="LPG-td seeds of the search")
    parser.add_argument("--seconds", type=float, default=300.0,
                        help="each search call's wall-clock safety net")
    parser.add_argument("--out", default="results/planner_limits",
                        help="where the rebuilt repair problems go")
    args = parser.parse_args()
    db = results_file(args.results)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config, rows = limited_rows(db, args.limit)
    print(f"{db}: {len(rows)} planner-limited failures audited (one per task and seed)")
    print("| task | policy | run | clock-limited run | verdict | detail | search s |")
    print("|---|---|---|---|---|---|---|")
    counts: Dict[str, int] = {}
    for row in rows:
        a = audit(config, row, out, args.seeds, args.seconds)
        counts[str(a["verdict"])] = counts.get(str(a["verdict"]), 0) + 1
        print(f"| {a['task']} | {a['policy']} | {a['run']} | {a['clock_limited']} | "
              f"{a['verdict']} | {a['detail']} | {a.get('seconds', '')} |", flush=True)
    print("\n" + ", ".join(f"{k}: {v}" for k, v in sorted(counts.items())))


if __name__ == "__main__":
    main()
