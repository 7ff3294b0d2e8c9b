"""Generalisation of a learned dispatcher to plans larger than it was trained on, against RO.

    python benchmarks/generalisation.py [--model policies/pretrained/graph] [--tasks 8] [--runs 3]

Generated Robot Delivery tasks larger than the training pool and the paper suite (5 robots,
8 machines, 12 locations, 6 orders, and 4 robots / 6 machines / 10 locations / 5 orders),
kept when their initial plan has 65-128 nodes. The learned model (a PlanGraphPolicy, whose
weights do not depend on the layout) runs on these plans through
:meth:`~policies.learned.LearnedPolicy.fit` (a multi-agent model in the parallel env); RO runs
in the evaluation's env (REPAIR always allowed), the model in its own training settings
(``LearnedPolicy.env_kwargs``). The same env seeds for both (common random numbers). Prints a
markdown table.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

SHAPES = ((5, 8, 12, 6), (4, 6, 10, 5))   # robots, machines, locations, orders
NODES = (65, 128)


def large_tasks(count: int, seed: int = 0):
    """``count`` generated tasks whose initial plans have 65-128 nodes, and their node counts."""
    from planexec_env.domains.delivery import DOMAIN_FILE, generate
    from planexec_env.planning import DEFAULT_INITIAL_PLANNER, plan_task
    from planexec_env.task import load_task
    from planexec_env.task.loader import cache_dir

    folder = cache_dir() / "generalisation"
    folder.mkdir(parents=True, exist_ok=True)
    tasks, nodes = [], []
    k = 0
    while len(tasks) < count and k < 20 * count:
        robots, machines, locations, orders = SHAPES[k % len(SHAPES)]
        problem = generate(10_000 + seed * 1000 + k, robots=robots, machines=machines,
                           locations=locations, orders=orders)
        k += 1
        path = folder / f"{problem.name}.pddl"
        if not path.exists():
            path.write_text(problem.to_pddl())
        task = load_task(DOMAIN_FILE, path)
        result = plan_task(task, DEFAULT_INITIAL_PLANNER, 60.0)
        n = 1 + 2 * len(result.plan.steps) if result.solved else 0
        if NODES[0] <= n <= NODES[1]:
            tasks.append((problem.name, str(DOMAIN_FILE), str(path)))
            nodes.append(n)
    return tasks, nodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="a run folder or model file "
                        "(default: the shipped pretrained model)")
    parser.add_argument("--tasks", type=int, default=8)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    import torch

    import baselines
    import policies
    from planexec_env.domains.delivery import resolve_stochastic
    from planexec_env.envs import DispatchEnv
    from training.evaluate import episode_seed, play_episode

    torch.set_num_threads(1)  # single-sample forwards: a second thread only costs when busy

    began = time.perf_counter()
    tasks, nodes = large_tasks(args.tasks)
    planning = time.perf_counter() - began
    learned = policies.load(args.model or policies.PRETRAINED)
    common = dict(stochastic=str(resolve_stochastic("default")), max_nodes=2 * NODES[1],
                  schemas=learned.env_kwargs["schemas"])
    ro_env = DispatchEnv(tasks, **common)
    # the model's kind of env and settings; the spaces sized to the larger tasks
    learned_env = learned.make_env(tasks, layout=False, **common)
    learned.fit(learned_env)  # the same weights on the larger layout
    ro = baselines.make("ro", ro_env)
    rows = {}
    for name, policy, env in (("RO", ro, ro_env), ("learned", learned, learned_env)):
        episodes = [play_episode(policy, env, t[0], episode_seed(0, t[0], r))
                    for t in tasks for r in range(args.runs)]
        ok = [e.info for e in episodes if e.info["success"]]
        rows[name] = (len(ok) / len(episodes),
                      statistics.mean(i["replans"] for i in ok) if ok else float("nan"),
                      statistics.mean(i["gat"] for i in ok) if ok else float("nan"),
                      sum(e.invalid for e in episodes), len(episodes))
    print(f"# generalisation, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()}")
    print()
    print(f"{len(tasks)} generated tasks of {min(nodes)}-{max(nodes)} plan nodes (shapes "
          f"{', '.join('/'.join(map(str, s)) for s in SHAPES)} robots/machines/locations/"
          f"orders), {args.runs} runs each; initial plans in {planning:.0f} s; model "
          f"{Path(learned.path).parent.name}")
    print()
    print("| policy | coverage | replans per success | GAT | invalid actions | episodes |")
    print("|---|---|---|---|---|---|")
    for name, (cov, replans, gat, invalid, n) in rows.items():
        print(f"| {name} | {100 * cov:.0f}% | {replans:.2f} | {gat:.1f} | {invalid} | {n} |")


if __name__ == "__main__":
    main()
