"""MaskablePPO's training throughput with the plan-graph policy, and where its time goes.

    python benchmarks/train_speed.py [--timesteps 4096] [--settings 1:dummy,8:dummy,2:subproc]

For each setting (``n_envs:vec_env``) a fresh MaskablePPO with the shipped recipe's PPO
arguments (``benchmarks/train_pretrained.py``'s CONFIG) learns ``--timesteps`` env steps on
the generated training pool (validation and checkpoints off), after one untimed rollout that
loads the compiled kernels. The table splits the wall time into the rollouts (the policy's
forward passes and the VecEnv's steps; of the steps, the repairs: the planner) and the
updates (forward and backward passes). "steps/s" is env steps per second of learning, the
issue #20 target's measure (1,000 on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

warnings.filterwarnings("ignore")


def _timed(function, spent: dict, key: str):
    """``function``, its wall time added to ``spent[key]`` on every call."""
    def timed(*args, **kwargs):
        began = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            spent[key] += time.perf_counter() - began
    return timed


def measure(n_envs: int, vec_env: str, timesteps: int, ppo: dict, threads: int,
            update_threads: int = 0, hidden_dim: int = 64) -> dict:
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnvWrapper

    from policies.graph_policy import PlanGraphPolicy
    from training.tasks import suite_layout, training_pool
    from training.train import TrainConfig, _env_kwargs, _EnvFactory, updates_on_threads

    torch.set_num_threads(threads)
    layout = suite_layout()
    config = TrainConfig(policy="graph", n_envs=n_envs, reward={"deadline": 5.0})
    pool = training_pool(config.pool_size, seed=0, layout=layout)
    env_kwargs = _env_kwargs(config, layout)
    factories = [_EnvFactory(pool, env_kwargs, i, None) for i in range(n_envs)]
    venv = SubprocVecEnv(factories) if vec_env == "subproc" else DummyVecEnv(factories)

    from planexec_env.sim.repair import ReplanRepairer

    spent = {"rollout": 0.0, "update": 0.0, "env": 0.0, "repairs": 0.0}

    class Timed(VecEnvWrapper):
        """Times step_wait and counts the env steps."""

        steps = 0

        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            Timed.steps += self.num_envs
            return _timed(self.venv.step_wait, spent, "env")()

    repair = ReplanRepairer.repair   # timed in this process only (not in SubprocVecEnv's)
    ReplanRepairer.repair = _timed(repair, spent, "repairs")  # type: ignore[method-assign]
    model = MaskablePPO(PlanGraphPolicy, Timed(venv), seed=0, verbose=0,
                        policy_kwargs={"num_schemas": len(layout["schemas"]),
                                       "hidden_dim": hidden_dim}, **ppo)
    if update_threads and update_threads != threads:  # the envs are idle during the updates
        updates_on_threads(model, update_threads)
    model.learn(model.n_steps * n_envs)  # warm-up: kernels, caches
    model.collect_rollouts = _timed(model.collect_rollouts, spent,  # type: ignore[method-assign]
                                    "rollout")
    model.train = _timed(model.train, spent, "update")  # type: ignore[method-assign]
    spent.update(rollout=0.0, update=0.0, env=0.0, repairs=0.0)
    Timed.steps = 0
    began = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    wall = time.perf_counter() - began
    venv.close()
    ReplanRepairer.repair = repair  # type: ignore[method-assign]
    if vec_env == "subproc":
        spent["repairs"] = float("nan")
    return {"setting": f"{n_envs}:{vec_env}", "steps": Timed.steps, "wall": wall, **spent}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=4096)
    parser.add_argument("--settings", default="1:dummy,8:dummy,2:subproc")
    parser.add_argument("--n-steps", type=int, default=None,
                        help="PPO n_steps per env (default: the recipe's)")
    parser.add_argument("--n-epochs", type=int, default=None)
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--update-threads", type=int, default=0,
                        help="torch threads during PPO's updates only (0: --threads)")
    parser.add_argument("--hidden-dim", type=int, default=64,
                        help="the plan-graph network's width (the shipped models: 64)")
    args = parser.parse_args()
    import sys
    sys.path.insert(0, os.path.dirname(__file__))
    from train_pretrained import CONFIG

    rows = []
    for setting in args.settings.split(","):
        n, vec = setting.split(":")
        ppo = dict(CONFIG["ppo"])
        for key, value in (("n_steps", args.n_steps), ("n_epochs", args.n_epochs),
                           ("batch_size", args.batch_size)):
            if value is not None:
                ppo[key] = value
        if int(n) * ppo["n_steps"] < ppo["batch_size"]:
            ppo["batch_size"] = int(n) * ppo["n_steps"]
        rows.append((measure(int(n), vec, args.timesteps, ppo, args.threads,
                             args.update_threads, args.hidden_dim), ppo))
    print(f"{platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, "
          f"{args.threads} torch thread(s), {args.update_threads or args.threads} in updates, "
          f"hidden_dim {args.hidden_dim}")
    print("| n_envs:vec_env | n_steps, batch, epochs | env steps | steps/s | rollouts s "
          "(env.step s, of it repairs s) | updates s |")  # repairs: nan in subprocesses
    print("|---|---|---:|---:|---|---:|")
    for row, ppo in rows:
        print(f"| {row['setting']} | {ppo['n_steps']}, {ppo['batch_size']}, "
              f"{ppo.get('n_epochs', 10)} | {row['steps']} | {row['steps'] / row['wall']:.0f} | "
              f"{row['rollout']:.1f} ({row['env']:.1f}, {row['repairs']:.1f}) | "
              f"{row['update']:.1f} |")


if __name__ == "__main__":
    main()
