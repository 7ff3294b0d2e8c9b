"""The hard tier (planexec, not in paper 000): larger fleets, tighter deadlines, a harsher world.

Each task is drawn from a seed: 4-6 robots, 5-8 machines, 8-12 delivery locations and 4-6
orders; with probability 0.8 its orders are due at a factor drawn from [1.2, 1.5] x its best
known makespan (the same due time for every order). Its world is ``stochastic_hard.toml``.

- The **test split** (``suite_hard/``, 40 tasks) is shipped as files with their manifest and
  reference plans: the reference search of :mod:`.make_suite` (many LPG-td seeds, elimination,
  tightening down to the relaxation's lower bound) gives each task's best known makespan, the
  deadlines and the env's initial plan.
- The **train split** (``TRAIN_SIZE`` tasks) is made from other seeds on demand
  (:func:`train_split`) into the cache folder, its deadlines set from the env's initial
  planner (``best``: eight LPG-td seeds and elimination) instead of the offline search, so
  that training can start without hours of search. Training never reads the test split.

The two splits draw their seeds from different seed sequences (``TEST_SEED``,
``TRAIN_SEED``); :func:`check_disjoint` proves that no problem of one is a problem of the other
(by generator seed and by problem text), and make_hard_suite runs it.

    python -m planexec_env.domains.delivery.make_hard_suite [--tasks N] [--seeds N] [--jobs J]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import multiprocessing
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Tuple

import numpy as np

from ...planning.reference import ReferenceSearch
from ...task import load_task
from ...task.loader import cache_dir
from . import DOMAIN_FILE, HERE, STOCHASTIC_HARD
from .generator import generate
from .make_suite import check_plan_valid, record, reference
from .suite import write_summaries

TEST_SEED, TRAIN_SEED = 30_2026, 31_2026
TEST_SIZE, TRAIN_SIZE = 40, 200
DEADLINE_SHARE = 0.8
FACTOR_RANGE = (1.2, 1.5)
HARD_DIR = HERE / "suite_hard"


def draw(rng: np.random.Generator) -> Tuple[dict, Optional[float]]:
    """One task's generator parameters and its deadline factor (None: deadline-free)."""
    params = dict(seed=int(rng.integers(0, 2**31)), robots=int(rng.integers(4, 7)),
                  machines=int(rng.integers(5, 9)), locations=int(rng.integers(8, 13)),
                  orders=int(rng.integers(4, 7)))
    due = rng.random() < DEADLINE_SHARE
    factor = round(float(rng.uniform(*FACTOR_RANGE)), 2)
    return params, factor if due else None


def draws(seed: int, count: int) -> List[Tuple[dict, Optional[float]]]:
    rng = np.random.default_rng(seed)
    return [draw(rng) for _ in range(count)]


def task_name(split: str, k: int) -> str:
    return f"hard_{split}_{k:03d}"


def check_disjoint(test: Iterable[Tuple[dict, Optional[float]]],
                   train: Iterable[Tuple[dict, Optional[float]]]) -> None:
    """Raises ValueError if a generator seed or a deadline-free problem text is in both."""
    test, train = list(test), list(train)
    shared = {p["seed"] for p, _ in test} & {p["seed"] for p, _ in train}
    if shared:
        raise ValueError(f"the hard tier's splits share generator seeds {sorted(shared)}")

    def texts(items):
        return {hashlib.sha256(generate(**p, name="x").to_pddl().encode()).hexdigest()
                for p, _ in items}

    if texts(test) & texts(train):
        raise ValueError("the hard tier's splits share a problem")


def _test_task(job: Tuple[int, dict, Optional[float], dict]) -> Tuple[dict, str, int]:
    """One test task's files and manifest entry (in a worker process), a line for the log,
    and its searches' wall-clock safety-net hits."""
    k, params, factor, settings = job
    search = ReferenceSearch(**settings)
    name = task_name("test", k)
    free = generate(**params, name=name)
    result = reference(free, HARD_DIR, search)
    if factor is None:
        entry = record(free, result, HARD_DIR, params, deadlines=False)
    else:
        timed, deadline = free.due_at(factor, result.makespan)
        entry = record(timed, result, HARD_DIR, params, deadlines=True, deadline=deadline,
                       deadline_factor=factor)
        check_plan_valid(timed, result, HARD_DIR)
    line = (f"{name}: {params['robots']} robots, {params['orders']} orders, best "
            f"{result.makespan:g} (lower bound {result.lower_bound:g}), deadline "
            f"{entry.get('deadline', '-')}, {result.seconds:.0f} s")
    return entry, line, search.clock_limited


def build_test_split(count: int, settings: dict, jobs: int = 1) -> dict:
    """Writes the test split into ``suite_hard/`` (``jobs`` tasks searched at once; the
    result does not depend on it); its manifest."""
    HARD_DIR.mkdir(exist_ok=True)
    for old in list(HARD_DIR.glob("*.pddl")) + list((HARD_DIR / "plans").glob("*.plan")):
        old.unlink()
    check_disjoint(draws(TEST_SEED, count), draws(TRAIN_SEED, TRAIN_SIZE))
    work = [(k, params, factor, settings)
            for k, (params, factor) in enumerate(draws(TEST_SEED, count))]
    tasks, clock = [], 0
    with multiprocessing.get_context("spawn").Pool(max(1, jobs)) as pool:
        for entry, line, limited in pool.imap(_test_task, work):
            tasks.append(entry)
            clock += limited
            print(line, flush=True)
    manifest = {"test_seed": TEST_SEED, "train_seed": TRAIN_SEED,
                "deadline_share": DEADLINE_SHARE, "factor_range": list(FACTOR_RANGE),
                "stochastic": STOCHASTIC_HARD.name,
                "reference_search": ReferenceSearch(**settings).settings(),
                "clock_limited": clock, "tasks": tasks}
    (HARD_DIR / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    write_summaries(HARD_DIR)
    return manifest


def train_split(count: int = TRAIN_SIZE, folder: Optional[Path] = None):
    """The train split's entries, its problem files made (once) in ``folder`` (default: the
    cache's ``suites/hard-train``): deadlines from the ``best`` planner's plan of each
    deadline-free task, which the plan cache keeps."""
    from ...planning import plan_task
    from .suite import SuiteEntry

    folder = Path(folder) if folder is not None else cache_dir() / "suites" / "hard-train"
    folder.mkdir(parents=True, exist_ok=True)
    index_file = folder / f"index-{count}.json"
    index: Dict[str, dict] = json.loads(index_file.read_text()) if index_file.exists() else {}
    entries = []
    for k, (params, factor) in enumerate(draws(TRAIN_SEED, count)):
        name = task_name("train", k)
        known = index.get(name)
        if known is None or not (folder / known["file"]).exists():
            free = generate(**params, name=name)
            path = folder / f"{name}.pddl"
            path.write_text(free.to_pddl())
            known = {"file": path.name, "deadline": None}
            if factor is not None:
                result = plan_task(load_task(DOMAIN_FILE, path), "best", 120.0)
                if not result.solved or result.plan is None:
                    raise RuntimeError(f"{name}: the planner found no plan ({result.reason})")
                timed, deadline = free.due_at(factor, result.plan.makespan)
                path.write_text(timed.to_pddl())
                known["deadline"] = deadline
            index[name] = known
            index_file.write_text(json.dumps(index, indent=1) + "\n")
        entries.append(SuiteEntry(name, str(folder / known["file"]),
                                  known["deadline"] is not None, params, known["deadline"]))
    return entries


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=TEST_SIZE, help="test tasks")
    parser.add_argument("--seeds", type=int, default=8, help="LPG-td seeds per search")
    parser.add_argument("--rounds", type=int, default=3, help="tightening rounds at most")
    parser.add_argument("--jobs", type=int, default=1, help="tasks searched at once")
    args = parser.parse_args(argv)
    manifest = build_test_split(args.tasks, dict(seeds=args.seeds, rounds=args.rounds),
                                args.jobs)
    print(f"{len(manifest['tasks'])} tasks written to {HARD_DIR}")


if __name__ == "__main__":
    main()
