"""Regenerates the paper suite shipped in ``suite/`` (paper 000, "Experiment Description").

30 deadline-free tasks with 3 robots, M in 3..5 machines, W in 4..8 delivery locations and
G orders (G = 2 for the first 15, 3 for the last 15; M, W drawn from a generator seeded with
``MASTER_SEED``), and 9 tasks with deadlines: the first 9 deadline-free tasks with G = 3, each
order due at 1.5 x the best known makespan of that task (paper 000 uses the optimal plan's
duration). 39 tasks overall.

The best known plan of every task comes from an offline anytime search
(:class:`~planexec_env.planning.reference.ReferenceSearch`: many LPG-td seeds, action
elimination, then the task again with its orders due earlier, until the relaxation's lower
bound stops it). It is shipped as ``suite/plans/NAME.plan`` and is the env's initial plan for
that task, so that episodes start from the plan the deadlines were set by (and no planner
runs at the first reset). ``manifest.json`` records every parameter, each task's best known
makespan, the lower bound and the gap; ``summaries.json`` what of each task and its plan
sizes an env's spaces (so that an env compiles a task only when a reset draws it).

    python -m planexec_env.domains.delivery.make_suite [--seeds N] [--rounds K]
    python -m planexec_env.domains.delivery.make_suite --summaries   # only summaries.json,
                                                                     # of both shipped suites
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

from ...planning.reference import ReferenceResult, ReferenceSearch
from ...planning.validate import check_texts
from ...task import load_task
from . import DOMAIN_FILE, SUITE_DIR
from .generator import DeliveryProblem, generate
from .suite import write_summaries

MASTER_SEED = 2026
DEADLINE_FACTOR = 1.5
N_FREE, N_DEADLINE = 30, 9
PLAN_DIR = "plans"


def reference(problem: DeliveryProblem, folder: Path, search: ReferenceSearch
              ) -> ReferenceResult:
    """The reference search on ``problem`` (written to ``folder`` first), tightening by
    giving every order a due time."""
    path = folder / f"{problem.name}.pddl"
    path.write_text(problem.to_pddl())
    task = load_task(DOMAIN_FILE, path)

    def with_bound(bound: float) -> str:
        return problem.with_deadlines({w: bound for w in problem.destinations}).to_pddl()

    result = search.search(task, with_bound)
    if result.plan is None:
        raise SystemExit(f"{problem.name}: the reference search found no plan")
    return result


def record(problem: DeliveryProblem, result: ReferenceResult, folder: Path,
           params: dict, **extra) -> dict:
    """Writes the problem and its reference plan; the manifest entry."""
    (folder / f"{problem.name}.pddl").write_text(problem.to_pddl())
    plans = folder / PLAN_DIR
    plans.mkdir(exist_ok=True)
    assert result.plan is not None
    (plans / f"{problem.name}.plan").write_text(
        f"; reference plan of {problem.name}: makespan {result.makespan:g}, "
        f"from {result.source}\n" + result.plan.to_text() + "\n")
    best, bound = result.makespan, result.lower_bound
    return {"name": problem.name, "file": f"{problem.name}.pddl",
            "plan": f"{PLAN_DIR}/{problem.name}.plan", "params": params,
            "best_makespan": best, "lower_bound": bound,
            "gap": round((best - bound) / best, 4) if best else 0.0,
            "reference": result.source, **extra}


def deadline_task(problem: DeliveryProblem, result: ReferenceResult, factor: float,
                  name: str) -> Tuple[DeliveryProblem, float]:
    """``problem`` with every order due at ``factor`` x its best known makespan."""
    return problem.due_at(factor, result.makespan, name)


def check_plan_valid(problem: DeliveryProblem, result: ReferenceResult, folder: Path) -> None:
    """The reference plan of the deadline-free task must also solve ``problem``."""
    task = load_task(DOMAIN_FILE, folder / f"{problem.name}.pddl")
    assert result.plan is not None
    if not check_texts(task.domain_pddl, task.problem_pddl, result.plan):
        raise SystemExit(f"{problem.name}: the reference plan misses the deadlines")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=16, help="LPG-td seeds per search")
    parser.add_argument("--rounds", type=int, default=6, help="tightening rounds at most")
    parser.add_argument("--summaries", action="store_true",
                        help="only rewrite summaries.json of the paper suite and the hard tier")
    args = parser.parse_args(argv)
    if args.summaries:
        from .suite import HARD_DIR

        for folder in (SUITE_DIR, HARD_DIR):
            write_summaries(folder)
            print(f"{folder / 'summaries.json'} written")
        return

    SUITE_DIR.mkdir(exist_ok=True)
    for old in list(SUITE_DIR.glob("*.pddl")) + list((SUITE_DIR / PLAN_DIR).glob("*.plan")):
        old.unlink()
    search = ReferenceSearch(seeds=args.seeds, rounds=args.rounds)
    rng = np.random.default_rng(MASTER_SEED)
    manifest: Dict[str, object] = {
        "master_seed": MASTER_SEED, "deadline_factor": DEADLINE_FACTOR,
        "reference_search": search.settings(), "tasks": []}
    tasks: List[dict] = []
    free: List[Tuple[DeliveryProblem, dict, ReferenceResult]] = []
    for i in range(N_FREE):
        params = dict(seed=int(rng.integers(0, 2**31)), robots=3,
                      machines=int(rng.integers(3, 6)), locations=int(rng.integers(4, 9)),
                      orders=2 if i < N_FREE // 2 else 3)
        problem = generate(**params, name=f"delivery_{i:02d}")
        result = reference(problem, SUITE_DIR, search)
        tasks.append(record(problem, result, SUITE_DIR, params, deadlines=False))
        free.append((problem, params, result))
        print(f"{problem.name}: best {result.makespan:g} (lower bound {result.lower_bound:g}, "
              f"{result.source}, {result.seconds:.0f} s)", flush=True)
    with_g3 = [f for f in free if f[1]["orders"] == 3][:N_DEADLINE]
    for k, (problem, params, result) in enumerate(with_g3):
        timed, deadline = deadline_task(problem, result, DEADLINE_FACTOR,
                                        f"delivery_deadline_{k:02d}")
        entry = record(timed, result, SUITE_DIR, params, deadlines=True, deadline=deadline,
                       **{"from": problem.name})
        check_plan_valid(timed, result, SUITE_DIR)
        tasks.append(entry)
        print(f"{timed.name}: best makespan {result.makespan:g} -> deadline {deadline:g}")
    manifest["tasks"] = tasks
    manifest["clock_limited"] = search.clock_limited
    (SUITE_DIR / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    write_summaries(SUITE_DIR)
    print(f"{len(tasks)} tasks written to {SUITE_DIR} ({search.clock_limited} planner calls "
          f"met their wall-clock safety net)")


if __name__ == "__main__":
    main()
