"""Env snapshots and the fast rollout mode on the hard tier's five-robot plans.

    python benchmarks/snapshot.py [--tasks 6] [--episodes 2] [--seed 0]

Plays episodes (at most ``--max-steps`` steps each) of a masked random policy (uniform over
the valid dispatches and WAIT, REPAIR only when nothing else is valid: the repair planner's
time is not what is measured here) on the first ``--tasks`` five-robot tasks of the hard tier's
test split. Before every step it times ``env.snapshot()``; after the step, ``env.restore()``
of that snapshot (back one step: the step's changes undone) and the step again. The second
table is throughput: the same episodes stepped with ``step()`` (observation and info built),
with ``advance()`` (neither) and with ``advance()`` plus a snapshot per step; steps that
REPAIR are left out (they time the repairer). One untimed episode first loads the compiled
kernels. Times are wall-clock on a shared machine: read them as orders of magnitude.
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore")


def five_robot_tasks(count: int):
    from planexec_env.domains.delivery.suite import load_suite

    return [e.name for e in load_suite("hard", "test") if e.params.get("robots") == 5][:count]


def choose(env, rng) -> int:
    valid = np.flatnonzero(env.current_mask()[:env.REPAIR])
    return int(rng.choice(valid)) if len(valid) else env.REPAIR


def percentiles(values) -> str:
    us = np.asarray(values) * 1e6
    return f"{np.median(us):.0f} | {np.percentile(us, 95):.0f} | {us.max():.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=6)
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-steps", type=int, default=300)
    args = parser.parse_args()
    from planexec_env.envs import make_delivery_env

    tasks = five_robot_tasks(args.tasks)
    env = make_delivery_env("hard", task=tasks, split="test").unwrapped
    rng = np.random.default_rng(args.seed)
    env.reset(seed=10 ** 6, options={"task": tasks[0]})  # warm-up: kernels load or compile
    while not env.terminated and env.step_count < 200:
        if any(env.advance(choose(env, rng))[1:]):
            break

    snaps, restores, nodes, events = [], [], [], []
    modes = {"step() (observation + info)": [0, 0.0], "advance()": [0, 0.0],
             "advance() + snapshot()": [0, 0.0]}
    for task in tasks:
        for ep in range(args.episodes):
            seed = args.seed + ep
            # snapshot / restore, one step back, at every step of the episode
            env.reset(seed=seed, options={"task": task})
            done = False
            while not done:
                action = choose(env, rng)
                began = time.perf_counter()
                snap = env.snapshot()
                snaps.append(time.perf_counter() - began)
                env.advance(action)
                began = time.perf_counter()
                env.restore(snap)
                restores.append(time.perf_counter() - began)
                nodes.append(env.executor.graph.num_nodes)
                events.append(len(env.executor.events))
                _, terminated, truncated = env.advance(action)
                done = terminated or truncated or env.step_count >= args.max_steps
            # throughput: the same episode (same seed, same policy draws) in each mode
            for mode, total in modes.items():
                policy = np.random.default_rng([args.seed, ep])
                env.reset(seed=seed, options={"task": task})
                done = False
                while not done:
                    action = choose(env, policy)
                    began = time.perf_counter()
                    if mode.startswith("step"):
                        _, _, terminated, truncated, _ = env.step(action)
                    else:
                        if mode.endswith("snapshot()"):
                            env.snapshot()
                        _, terminated, truncated = env.advance(action)
                    elapsed = time.perf_counter() - began
                    if action != env.REPAIR:
                        total[0] += 1
                        total[1] += elapsed
                    done = terminated or truncated or env.step_count >= args.max_steps

    print(f"# snapshot benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, python "
          f"{platform.python_version()}, one process; hard tier, test split, five-robot "
          f"tasks {', '.join(tasks)}, {args.episodes} episodes each")
    print()
    print(f"Plans of {min(nodes)}-{max(nodes)} nodes, up to {max(events)} world events; "
          f"{len(snaps)} states.")
    print()
    print("| operation | p50 (us) | p95 (us) | max (us) |")
    print("|---|---|---|---|")
    print(f"| env.snapshot() | {percentiles(snaps)} |")
    print(f"| env.restore(), one step back | {percentiles(restores)} |")
    print()
    print("| stepping (repairs excluded) | steps | steps/s |")
    print("|---|---|---|")
    for mode, (steps, spent) in modes.items():
        print(f"| {mode} | {steps} | {steps / spent:,.0f} |")


if __name__ == "__main__":
    main()
