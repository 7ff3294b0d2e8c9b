"""env.step throughput of a random masked policy on the paper suite, and memory per env.

    python benchmarks/env_step.py [--episodes 78] [--seed 0] [--vector-steps 100]
    python benchmarks/env_step.py --vector-only     # the vector-env table alone


The policy picks uniformly among the valid dispatch actions and WAIT, and REPAIRs when a
replanning trigger is active. Steps that REPAIR are timed separately (they call the planner),
so "steps/s" is the simulator + mask + observation throughput. One untimed episode first loads
the compiled kernels (numba). Memory: tracemalloc of one
constructed and reset env (the shared task/plan caches included), measured after the timing.

Vector envs: ``gymnasium.make_vec("planexec/Delivery-v0", num_envs=2)`` stepped
``--vector-steps`` times (100) with ``vectorization_mode="sync"`` and ``"async"`` (two worker
processes, which pickle every observation and info back), by a random policy over the valid
actions read from ``info["action_mask"]`` (REPAIR only when nothing else is valid), the same
actions in every mode; and once more async with ``symbolic_info=True``, the info holding the
whole executor as before issue #32 (11.2 s against 0.25 s sync then). Construction and reset
are not timed, nor a first step per env (the kernels load).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
import tracemalloc
import warnings

import numpy as np

warnings.filterwarnings("ignore")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=78)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--vector-steps", type=int, default=100)
    parser.add_argument("--vector-only", action="store_true",
                        help="only the sync/async vector-env table")
    args = parser.parse_args()
    import gymnasium as gym

    import planexec_env  # noqa: F401

    if args.vector_only:
        print_vector_table(args.vector_steps, args.seed)
        return

    env = gym.make("planexec/Delivery-v0").unwrapped
    rng = np.random.default_rng(args.seed)
    began = time.perf_counter()
    warm_up(env, rng)
    warm_up_time = time.perf_counter() - began
    step_time = repair_time = 0.0
    steps = repairs = 0
    latencies = []
    successes = 0
    clock_limited = 0
    per_episode = []
    for ep in range(args.episodes):
        obs, info = env.reset(seed=args.seed + ep)
        done = False
        ep_steps, ep_time = 0, 0.0
        while not done:
            if info["triggers"]:
                action = env.REPAIR
            else:
                mask = env.action_masks()
                valid = np.flatnonzero(mask[:env.REPAIR])  # WAIT is masked when nothing is ahead
                action = int(rng.choice(valid)) if len(valid) else env.REPAIR
            began = time.perf_counter()
            obs, reward, terminated, truncated, info = env.step(action)
            elapsed = time.perf_counter() - began
            if action == env.REPAIR:
                repair_time += elapsed
                repairs += 1
                latencies.append(elapsed)
            else:
                step_time += elapsed
                steps += 1
                ep_steps += 1
                ep_time += elapsed
            done = terminated or truncated
        successes += info["success"]
        clock_limited += int(info.get("clock_limited", 0))
        per_episode.append(ep_steps / ep_time if ep_time else 0.0)

    joint_steps, joint_time, joint_repairs = multi_agent(args.episodes, args.seed)

    # memory last: steps after a tracemalloc session run about 20% slower
    tracemalloc.start()
    fresh = gym.make("planexec/Delivery-v0").unwrapped
    fresh.reset(seed=args.seed)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del fresh

    print(f"# env_step benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()}, one process")
    print()
    print("| measure | value |")
    print("|---|---|")
    print(f"| episodes (random masked policy) | {args.episodes} ({successes} reached the goal) |")
    print(f"| steps without repair | {steps} |")
    print(f"| steps/s (repairs excluded) | {steps / step_time:,.0f} |")
    print(f"| steps/s per episode, median | {statistics.median(per_episode):,.0f} |")
    lat = np.array(latencies or [0.0]) * 1e3
    print(f"| repairs | {repairs}, {lat.mean():.1f} ms mean, median {np.median(lat):.1f}, "
          f"p90 {np.percentile(lat, 90):.1f}, max {lat.max():.1f} ms |")
    print(f"| **steps/s with repairs included** | **{steps / (step_time + repair_time):,.0f}** "
          f"({steps} steps in {step_time + repair_time:.1f} s) |")
    print(f"| planner calls that met the wall-clock safety net | {clock_limited} |")
    print(f"| warm-up episode, untimed above (kernels loaded or compiled) | {warm_up_time:.2f} s |")
    print(f"| memory of one env after reset (tracemalloc) | {current / 2**20:.1f} MiB "
          f"(peak {peak / 2**20:.1f} MiB) |")
    print(f"| multi-agent joint steps/s (DispatchParallelEnv, repairs excluded) | "
          f"{joint_steps / joint_time:,.0f} ({joint_steps} joint steps, {joint_repairs} "
          f"repairs) |")
    print()
    print_vector_table(args.vector_steps, args.seed)


#: the vector-env rows: (label, vectorization_mode, env keyword arguments)
VECTOR_ROWS = (("sync", "sync", {}), ("async", "async", {}),
               ("async, symbolic_info=True", "async", {"symbolic_info": True}))


def vector_steps(mode: str, steps: int, seed: int, **kwargs) -> tuple:
    """(seconds, REPAIR actions, {symbolic_info: pickled info bytes} in sync mode) of
    ``steps`` steps of two Delivery envs in ``gymnasium.make_vec`` with
    ``vectorization_mode=mode``; the actions are drawn from ``default_rng(seed)`` over
    ``info["action_mask"]``, so they are the same in every mode."""
    import pickle

    import gymnasium as gym

    envs = gym.make_vec("planexec/Delivery-v0", num_envs=2, vectorization_mode=mode, **kwargs)
    try:
        rng = np.random.default_rng(seed)
        _, infos = envs.reset(seed=seed)
        repair = int(envs.single_action_space.n) - 1

        def actions(infos) -> np.ndarray:
            out = []
            for mask in infos["action_mask"]:
                valid = np.flatnonzero(mask[:repair])
                out.append(int(rng.choice(valid)) if len(valid) else repair)
            return np.array(out)

        _, _, _, _, infos = envs.step(actions(infos))  # untimed: the kernels load
        repairs = 0
        began = time.perf_counter()
        for _ in range(steps):
            chosen = actions(infos)
            repairs += int(np.sum(chosen == repair))
            _, _, _, _, infos = envs.step(chosen)
        elapsed = time.perf_counter() - began
        sizes = {}
        if mode == "sync":  # what one env's info weighs when a worker pickles it
            base = envs.envs[0].unwrapped
            for symbolic in (False, True):
                base.symbolic_info = symbolic
                sizes[symbolic] = len(pickle.dumps(base.step_info()))
        return elapsed, repairs, sizes
    finally:
        envs.close()


def print_vector_table(steps: int, seed: int) -> None:
    """The sync/async table (see the module docstring)."""
    print(f"# vector envs, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()}: {steps} steps of "
          f'gymnasium.make_vec("planexec/Delivery-v0", num_envs=2)')
    print()
    print("| vectorization_mode | seconds | ms per step | REPAIR actions | vs sync |")
    print("|---|---|---|---|---|")
    sync = None
    sizes: dict = {}
    for label, mode, kwargs in VECTOR_ROWS:
        elapsed, repairs, measured = vector_steps(mode, steps, seed, **kwargs)
        sync = elapsed if sync is None else sync
        sizes.update(measured)
        print(f"| {label} | {elapsed:.2f} | {1e3 * elapsed / steps:.1f} | {repairs} | "
              f"{elapsed / sync:.1f}x |")
    print()
    print(f"One env's info, pickled: {sizes[False]:,} bytes (symbolic_info=False), "
          f"{sizes[True]:,} bytes (symbolic_info=True).")


def warm_up(env, rng) -> None:
    """One untimed episode: the compiled kernels load from numba's on-disk cache (or compile,
    on a fresh checkout) at their first call."""
    obs, info = env.reset(seed=10**6)
    done = False
    while not done:
        if info["triggers"]:
            action = env.REPAIR
        else:
            action = int(rng.choice(np.flatnonzero(env.action_masks()[:env.REPAIR])))
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated


def multi_agent(episodes: int, seed: int):
    """Each robot picks uniformly among its valid dispatches and WAIT; all REPAIR on a
    trigger."""
    from planexec_env.envs.parallel import parallel_env

    env = parallel_env()
    rng = np.random.default_rng(seed)
    steps, spent, repairs = 0, 0.0, 0
    for ep in range(episodes):
        obs, infos = env.reset(seed=seed + ep)
        while env.agents:
            info = next(iter(infos.values()))
            if info["triggers"]:
                actions = {a: env.REPAIR for a in env.agents}
            else:
                actions = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"][:env.REPAIR])))
                           for a in env.agents}
            began = time.perf_counter()
            obs, rewards, terms, truncs, infos = env.step(actions)
            elapsed = time.perf_counter() - began
            if env.REPAIR in actions.values():
                repairs += 1
            else:
                steps += 1
                spent += elapsed
    return steps, spent, repairs


if __name__ == "__main__":
    main()
