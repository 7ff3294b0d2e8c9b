"""Training tasks: a pool of generated Robot Delivery problems, never the paper suite.

The paper suite is held out for evaluation. :func:`training_pool` draws problems from the
generator with the suite's distribution (3 robots, 3-5 machines, 4-8 locations, 2-3 orders)
from its own master seed, drops any that equals a suite task or whose plan does not fit the
suite's observation layout, and writes them under the planexec cache. As in the suite, a share
of the pool (``deadline_share``, the suite's 9 of 39 by default) has deadlines: every order of
a 3-order problem due at twice the makespan of its initial plan (as tight as the suite's).
Plans come from the default planner through the on-disk plan cache, so a pool is planned once
per machine.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

from planexec_env.domains.delivery import DOMAIN_FILE, generate
from planexec_env.domains.delivery.suite import load_suite
from planexec_env.envs import make_delivery_env
from planexec_env.planning import DEFAULT_INITIAL_PLANNER, plan_task
from planexec_env.task import load_task
from planexec_env.task.loader import cache_dir

from .memo import file_digest, remembered

TaskSource = Tuple[str, str, str]
POOL_MASTER_SEED = 7_000_001  # the suite's is make_suite.MASTER_SEED = 2026


def _written(folder: Path, problem) -> Path:
    """The problem's PDDL file in ``folder`` (written once)."""
    path = folder / f"{problem.name}.pddl"
    if not path.exists():
        path.write_text(problem.to_pddl())
    return path


def _cache_dir() -> Path:
    path = cache_dir() / "training_pool"
    path.mkdir(parents=True, exist_ok=True)
    return path


def suite_layout(suite: str = "paper") -> Dict[str, object]:
    """The observation/action layout of the suite's env (``DispatchEnv.layout_kwargs``): a
    policy trained with it runs on the suite."""
    files = [str(DOMAIN_FILE)] + [e.problem_file for e in load_suite(suite)]
    return remembered("suite_layout", [suite, file_digest(files)],
                      lambda: make_delivery_env(suite, stochastic=None).layout_kwargs())


#: The suite's deadlines are 1.5 x Kairos' anytime makespan, which the envs' initial plans
#: (``DEFAULT_INITIAL_PLANNER``) reach at 0.37-0.57 of the deadline: 2 x their makespan is alike
DEADLINE_FACTOR = 2.0


def training_pool(size: int = 48, seed: int = 0, layout: Dict[str, object] = None,
                  deadline_share: float = 9 / 39) -> List[TaskSource]:
    """``size`` generated problems as ``(name, domain_file, problem_file)``, the same for the
    same ``seed``; about ``deadline_share`` of them with deadlines."""
    layout = layout or suite_layout()
    held_out = {hashlib.sha256(Path(e.problem_file).read_bytes()).hexdigest()
                for e in load_suite()}
    rng = np.random.default_rng([POOL_MASTER_SEED, seed])
    folder = _cache_dir()
    pool: List[TaskSource] = []
    attempts = 0
    while len(pool) < size:
        attempts += 1
        if attempts > 20 * size:
            raise RuntimeError(f"could not draw {size} training tasks that fit the layout")
        params = dict(seed=int(rng.integers(0, 2**31)), robots=3,
                      machines=int(rng.integers(3, 6)), locations=int(rng.integers(4, 9)),
                      orders=int(rng.integers(2, 4)))
        timed = rng.random() < deadline_share
        if timed:
            params["orders"] = 3
        problem = generate(**params)
        if timed:
            free = load_task(DOMAIN_FILE, _written(folder, problem))
            result = plan_task(free, DEFAULT_INITIAL_PLANNER, 30.0)
            if not result.solved:
                continue
            problem, _ = problem.due_at(DEADLINE_FACTOR, result.plan.makespan,
                                        f"{problem.name}_deadline")
        text = problem.to_pddl()
        if hashlib.sha256(text.encode()).hexdigest() in held_out:
            continue
        path = _written(folder, problem)
        task = load_task(DOMAIN_FILE, path)
        if len(task.objects_of_type("robot")) > layout["robots"] or \
                task.num_props > layout["max_props"] or \
                task.num_fluents > layout["max_fluents"]:
            continue
        result = plan_task(task, DEFAULT_INITIAL_PLANNER, 30.0)  # the envs' initial plan
        if not result.solved or 1 + 2 * len(result.plan.steps) > layout["max_nodes"]:
            continue
        pool.append((problem.name, str(DOMAIN_FILE), str(path)))
    return pool
