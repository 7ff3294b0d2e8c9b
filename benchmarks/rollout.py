"""The rollout dispatcher's decision time and outcomes on the hard tier's five-robot plans.

    python benchmarks/rollout.py [--tasks 6] [--runs 2] [--seed 0]
        [--policy ro:max_expansions=2000 --policy rollout:rollouts=2,horizon=15 ...]

Plays ``--runs`` episodes per task of each ``--policy`` (a baseline's name, then its options
as ``key=value`` pairs; default: RO with a 2,000-expansion search, as ``planexec eval
--ro-max-expansions 2000``, and ``rollout`` with its defaults) on the first ``--tasks``
five-robot tasks of the hard tier's test split, with ``planexec eval``'s episode seeds (the
same world for every policy). It prints, per policy: episodes solved, the mean GAT of the
episodes every policy solved, the decision time (wall-clock, one process: p50, p95, max,
over every decision, the first decision after a reset included), and for the rollout
dispatcher the simulated steps per decision and the share of decisions with more than one
candidate. One untimed decision first loads the compiled kernels. The machine is shared:
read times as orders of magnitude.
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings
from typing import Dict, List, Tuple

import numpy as np

warnings.filterwarnings("ignore")

DEFAULT_POLICIES = ("ro:max_expansions=2000", "rollout")


def parse_policy(text: str) -> Tuple[str, Dict[str, object]]:
    """``"rollout:rollouts=2,horizon=none,base=ro"`` -> ``("rollout", {...})``."""
    name, _, rest = text.partition(":")
    options: Dict[str, object] = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        options[key] = (None if value.lower() == "none" else
                        int(value) if value.lstrip("-").isdigit() else
                        float(value) if value.replace(".", "", 1).isdigit() else
                        {"true": True, "false": False}.get(value.lower(), value))
    return name, options


def five_robot_tasks(count: int) -> List[str]:
    from planexec_env.domains.delivery.suite import load_suite

    return [e.name for e in load_suite("hard", "test") if e.params.get("robots") == 5][:count]


def play(policy, env, task: str, seed: int):
    """One episode; its last info, the decision times and the rollout's per-decision
    statistics (simulated steps, candidates)."""
    obs, info = env.reset(seed=seed, options={"task": task})
    policy.reset()
    times, simulated, candidates, repairs = [], [], [], []
    base = env.unwrapped
    while True:
        steps = getattr(policy, "simulated_steps", 0)
        planner = getattr(policy, "simulated_repairs", 0)
        began = time.perf_counter()
        action = policy.act(obs, info)
        times.append(time.perf_counter() - began)
        if hasattr(policy, "simulated_steps"):
            simulated.append(policy.simulated_steps - steps)
            candidates.append(len(policy.last[1]))
            repairs.append(policy.simulated_repairs - planner)
        assert base.action_masks()[action], "a masked action"
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info, times, simulated, candidates, repairs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=6)
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", action="append", default=None)
    args = parser.parse_args()
    import baselines
    from planexec_env.envs import make_delivery_env
    from training.evaluate import episode_seed

    tasks = five_robot_tasks(args.tasks)
    specs = [parse_policy(p) for p in (args.policy or DEFAULT_POLICIES)]
    env = make_delivery_env("hard", task=tasks, split="test")
    env.reset(seed=0, options={"task": tasks[0]})  # kernels load or compile
    for _ in range(5):
        env.step(int(np.flatnonzero(env.unwrapped.action_masks())[0]))
    rows = []
    for text, (name, options) in zip(args.policy or DEFAULT_POLICIES, specs):
        policy = baselines.make(name, env, **options)
        outcomes, times, simulated, candidates, repairs = {}, [], [], [], []
        began = time.perf_counter()
        for task in tasks:
            for run in range(args.runs):
                info, t, s, c, r = play(policy, env, task, episode_seed(args.seed, task, run))
                outcomes[task, run] = (bool(info["success"]), info["gat"], info["replans"],
                                       int(info["clock_limited"]))
                times += t
                simulated += s
                candidates += c
                repairs += r
        rows.append((text, outcomes, np.array(times), simulated, candidates, repairs,
                     time.perf_counter() - began))
        print(f"{text}: done in {rows[-1][-1]:.0f} s", flush=True)

    both = set.intersection(*[{k for k, v in r[1].items() if v[0]} for r in rows])
    print()
    print(f"# rollout benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, python "
          f"{platform.python_version()}, one process; hard tier, test split, five-robot tasks "
          f"{', '.join(tasks)}, {args.runs} runs each (planexec eval's seeds, seed "
          f"{args.seed})")
    print()
    print(f"| policy | solved | mean GAT, the {len(both)} solved by all | replans | "
          f"decision p50 (ms) | p95 (ms) | max (ms) | simulated steps per decision | "
          f"decisions with a choice | simulated REPAIRs per decision | clock-limited episodes "
          f"| wall time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for text, outcomes, t, simulated, candidates, repairs, wall in rows:
        solved = sum(v[0] for v in outcomes.values())
        gat = np.mean([outcomes[k][1] for k in both]) if both else float("nan")
        replans = sum(v[2] for v in outcomes.values())
        limited = sum(v[3] > 0 for v in outcomes.values())
        ms = t * 1e3
        sim = f"{np.mean(simulated):.0f}" if simulated else "-"
        choice = (f"{np.mean(np.array(candidates) > 1):.0%}" if candidates else "-")
        planner = f"{np.mean(repairs):.2f}" if repairs else "-"
        print(f"| `{text}` | {solved}/{len(outcomes)} | {gat:.1f} | {replans} | "
              f"{np.median(ms):.1f} | {np.percentile(ms, 95):.1f} | {ms.max():.0f} | {sim} | "
              f"{choice} | {planner} | {limited} | {wall:.0f} |")


if __name__ == "__main__":
    main()
