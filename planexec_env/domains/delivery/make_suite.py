"""Regenerates the paper suite shipped in ``suite/`` (paper 000, "Experiment Description").

30 deadline-free tasks with 3 robots, M in 3..5 machines, W in 4..8 delivery locations and
G orders (G = 2 for the first 15, 3 for the last 15; M, W drawn from a generator seeded with
``MASTER_SEED``), and 9 tasks with deadlines: the first 9 deadline-free tasks with G = 3, each
order due at 1.5 x the makespan of the best plan Kairos finds in anytime mode within
``BUDGET_SECONDS``. 39 tasks overall. ``manifest.json`` records every parameter.

    python -m planexec_env.domains.delivery.make_suite [--budget S]
"""

from __future__ import annotations

import argparse
import json
import math
from typing import cast

import numpy as np

from ...planning import KairosPlanner
from ...plans.time_triggered import TimeTriggeredPlan
from ...task import load_task
from . import DOMAIN_FILE, SUITE_DIR
from .generator import generate

MASTER_SEED = 2026
BUDGET_SECONDS = 10.0
DEADLINE_FACTOR = 1.5
N_FREE, N_DEADLINE = 30, 9


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=float, default=BUDGET_SECONDS)
    args = parser.parse_args(argv)

    SUITE_DIR.mkdir(exist_ok=True)
    for old in SUITE_DIR.glob("*.pddl"):
        old.unlink()
    rng = np.random.default_rng(MASTER_SEED)
    manifest = {"master_seed": MASTER_SEED, "budget_seconds": args.budget,
                "deadline_factor": DEADLINE_FACTOR, "planner": "kairos (anytime)",
                "tasks": []}
    free = []
    for i in range(N_FREE):
        params = dict(seed=int(rng.integers(0, 2**31)), robots=3,
                      machines=int(rng.integers(3, 6)), locations=int(rng.integers(4, 9)),
                      orders=2 if i < N_FREE // 2 else 3)
        problem = generate(**params, name=f"delivery_{i:02d}")
        path = SUITE_DIR / f"{problem.name}.pddl"
        path.write_text(problem.to_pddl())
        free.append((problem, params))
        manifest["tasks"].append({"name": problem.name, "file": path.name, "deadlines": False,
                                  "params": params})
    planner = KairosPlanner(anytime=True)
    with_g3 = [(p, params) for p, params in free if params["orders"] == 3][:N_DEADLINE]
    for k, (problem, params) in enumerate(with_g3):
        task = load_task(DOMAIN_FILE, SUITE_DIR / f"{problem.name}.pddl")
        result = planner.solve_pddl(task.domain_pddl, task.problem_pddl, args.budget)
        if not result.solved:
            raise SystemExit(f"{problem.name}: no plan within {args.budget} s ({result.reason})")
        best = cast(TimeTriggeredPlan, result.plan).makespan  # solved: it has its plan
        deadline = math.ceil(DEADLINE_FACTOR * best * 1000) / 1000
        timed = problem.with_deadlines({w: deadline for w in problem.destinations},
                                       name=f"delivery_deadline_{k:02d}")
        path = SUITE_DIR / f"{timed.name}.pddl"
        path.write_text(timed.to_pddl())
        manifest["tasks"].append({"name": timed.name, "file": path.name, "deadlines": True,
                                  "params": params, "from": problem.name,
                                  "best_makespan": best, "deadline": deadline})
        print(f"{timed.name}: best makespan {best:.3f} -> deadline {deadline:.3f}")
    (SUITE_DIR / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"{len(manifest['tasks'])} tasks written to {SUITE_DIR}")


if __name__ == "__main__":
    main()
