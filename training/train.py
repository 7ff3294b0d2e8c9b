"""Training learned dispatchers with sb3-contrib's MaskablePPO.

    config = TrainConfig(timesteps=50_000, n_envs=2, out="runs/ppo")
    train(config)            # runs/ppo/{model.zip, config.json, eval.csv, curves.png, tb/}

Single-agent: ``MultiInputPolicy`` on DispatchEnv's Dict observation, masks served by
``DispatchEnv.action_masks`` through the VecEnv (``SubprocVecEnv`` for ``n_envs > 1``).
Multi-agent (``multi_agent=True``): one parameter-shared policy for every robot of
DispatchParallelEnv through :class:`training.multiagent.SharedPolicyVecEnv`.

Policies: ``policy="mlp"`` (``MultiInputPolicy``) or ``"graph"``
(:class:`policies.graph_policy.PlanGraphPolicy`, with ``num_schemas`` from the layout), either
with ``policy_kwargs``. With ``bc_episodes > 0`` the policy first imitates RO
(:mod:`training.imitation`): RO's episodes on the training pool in the learner's env, cloned
for ``bc_epochs`` (actor and critic), optionally ``bc_dagger_rounds`` of DAgger; the cloned
model is evaluated on the validation pool (the ``timesteps = 0`` row of ``eval.csv``), the
epochs go to ``bc.csv`` and the summary to ``config.json``'s ``bc``; then PPO fine-tunes it.

Training tasks come from :func:`training.tasks.training_pool` (generated, never the paper
suite, which is held out for evaluation), laid out as the suite's env so that the model runs
on the suite. Every ``eval_freq`` steps the model is evaluated (deterministic, masked) on a
validation pool beside RO and RP on the same tasks and seeds; the rows go to ``eval.csv``
and TensorBoard. ``config.json`` records everything needed to rebuild the env: the layout,
the observation scales, the reward settings and the stochastic model.
"""

from __future__ import annotations

import csv
import json
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
from tqdm import tqdm

import baselines
from planexec_env.domains.delivery import resolve_stochastic
from planexec_env.envs import DispatchEnv, RewardConfig
from planexec_env.envs.dispatch import REPAIR_WHEN
from planexec_env.envs.observation import ObservationLayout
from planexec_env.envs.parallel import DispatchParallelEnv
from policies.learned import LearnedPolicy

from .evaluate import Episode, play_episode
from .imitation import (REPAIR_ROWS, behaviour_clone, cached_demonstrations,
                        collect_demonstrations)
from .memo import file_digest, remembered
from .tasks import suite_layout, training_pool


@dataclass
class TrainConfig:
    """A training run. ``ppo`` holds extra MaskablePPO keyword arguments."""

    out: str = "runs/maskable_ppo"
    timesteps: int = 50_000
    seed: int = 0
    n_envs: int = 1
    vec_env: str = "auto"           # "subproc" (one process per env), "dummy" (all in this
                                    # process: one batched forward for every env), or "auto":
                                    # subproc when n_envs > 1
    multi_agent: bool = False
    pool_size: int = 48
    validation_size: int = 6
    eval_freq: int = 10_000
    checkpoint_freq: int = 25_000
    stochastic: str = "default"
    max_steps: int = 400
    repair_when: str = "needed"     # DispatchEnv's: REPAIR only after a trigger or when stuck
    reward: Dict[str, float] = field(default_factory=dict)
    ppo: Dict[str, object] = field(default_factory=lambda: {
        "n_steps": 512, "batch_size": 128, "learning_rate": 3e-4, "gamma": 0.995,
        "ent_coef": 0.01})
    progress: bool = True
    policy: str = "mlp"             # "mlp": MultiInputPolicy; "graph": PlanGraphPolicy
    policy_kwargs: Dict[str, object] = field(default_factory=dict)
    bc_episodes: int = 0            # RO's episodes on the training pool to clone first (0: none)
    bc_epochs: int = 10
    bc_batch_size: int = 256
    bc_lr: float = 1e-3
    bc_value_coef: float = 0.5      # the critic fitted to RO's discounted returns (0: not)
    bc_dagger_rounds: int = 0       # DAgger rounds after cloning, bc_episodes each
    bc_repair_weight: float = 1.0   # the loss weight of RO's REPAIR rows (rare, and costly
                                    # to miss: a learner that never repairs waits instead)
    bc_repair_rows: str = "label"   # which rows get it: labelled REPAIR, or "offered": every
                                    # row whose mask offers REPAIR beside another action
    torch_threads: int = 1          # torch's intra-op threads (0: torch's default, one per
                                    # core). One: a second thread makes the single-sample
                                    # forwards of rollouts and DAgger 100x slower as soon as
                                    # anything else runs on the second core (benchmarks/
                                    # train_speed.py)
    update_threads: int = 0         # torch threads during PPO's updates only, when the envs
                                    # are idle (0: torch_threads)

    def __post_init__(self) -> None:
        # at construction, not hours later when the setting is first used
        choices = {"vec_env": ("auto", "subproc", "dummy"), "policy": POLICIES,
                   "repair_when": REPAIR_WHEN, "bc_repair_rows": REPAIR_ROWS}
        if self.torch_threads < 0 or self.update_threads < 0:
            raise ValueError("TrainConfig.torch_threads and update_threads must be >= 0")
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"TrainConfig.{name} must be one of {', '.join(allowed)}; "
                                 f"got {getattr(self, name)!r}")


def _env_kwargs(config: TrainConfig, layout: dict) -> dict:
    return dict(stochastic=str(resolve_stochastic(config.stochastic)), max_steps=config.max_steps,
                reward=RewardConfig(**config.reward), repair_when=config.repair_when, **layout)


def make_env(tasks, env_kwargs: dict, seed: int, monitor: Optional[str] = None):
    """One training env (a Monitor-wrapped DispatchEnv), seeded."""
    # torch, SB3 and sb3-contrib (2.5 s), tensorboard and matplotlib load where training or
    # plotting starts, not with this module
    from stable_baselines3.common.monitor import Monitor

    env = DispatchEnv(tasks, **env_kwargs)
    env.reset(seed=seed)
    return Monitor(env, filename=monitor)


class _EnvFactory:
    """Picklable env constructor for SubprocVecEnv."""

    def __init__(self, tasks, env_kwargs, seed, monitor):
        self.tasks, self.env_kwargs, self.seed, self.monitor = tasks, env_kwargs, seed, monitor

    def __call__(self):
        warnings.filterwarnings("ignore", message="pkg_resources is deprecated")
        return make_env(self.tasks, self.env_kwargs, self.seed, self.monitor)


POLICIES = ("mlp", "graph")


def policy_spec(config: TrainConfig, layout: dict):
    """The policy MaskablePPO builds and its keyword arguments."""
    if config.policy == "mlp":
        return "MultiInputPolicy", dict(config.policy_kwargs)
    if config.policy == "graph":
        try:
            from policies.graph_policy import PlanGraphPolicy
        except ImportError as error:
            raise ValueError(f"policy 'graph' needs policies.graph_policy.PlanGraphPolicy, "
                             f"which cannot be imported: {error}") from error
        return PlanGraphPolicy, {"num_schemas": len(layout["schemas"]),
                                 **config.policy_kwargs}
    raise ValueError(f"unknown policy {config.policy!r}; choose one of {', '.join(POLICIES)}")


def evaluate_model(model, tasks, env_kwargs: dict, seeds: Sequence[int],
                   multi_agent: bool = False) -> Dict[str, float]:
    """The model's masked deterministic episodes on ``tasks`` x ``seeds``: success rate,
    replans and actions per successful episode, invalid actions chosen."""
    if multi_agent:
        env = DispatchParallelEnv(tasks, **env_kwargs)
        policy = LearnedPolicy(model, {"train": {"multi_agent": True}})
    else:
        env = DispatchEnv(tasks, **env_kwargs)
        policy = LearnedPolicy(model).bind(env)
    return summarise([play_episode(policy, env, t, s) for t, _, _ in tasks for s in seeds])


def summarise(episodes: List[Episode]) -> Dict[str, float]:
    ok = [e.info for e in episodes if e.info["success"]]
    return {"episodes": len(episodes), "success": len(ok) / max(1, len(episodes)),
            "replans": float(np.mean([i["replans"] for i in ok])) if ok else float("nan"),
            "actions": float(np.mean([i["actions_executed"] for i in ok])) if ok
            else float("nan"),
            "invalid": int(sum(e.invalid for e in episodes))}


def baseline_scores(tasks, env_kwargs: dict, seeds: Sequence[int]) -> Dict[str, Dict]:
    """RO's and RP's scores on ``tasks`` x ``seeds`` (computed once per code, tasks and
    settings: :mod:`training.memo`)."""
    def compute():
        env = DispatchEnv(tasks, **dict(env_kwargs, repair_when="always"))
        out = {}
        for name in ("ro", "rp"):
            policy = baselines.make(name, env)
            out[name] = summarise([play_episode(policy, env, t, s) for t, _, _ in tasks
                                   for s in seeds])
        return out

    key = [[t[0] for t in tasks], file_digest(p for t in tasks for p in t[1:]),
           sorted(env_kwargs.items()), list(seeds)]
    return remembered("baseline_scores", key, compute)


EVAL_COLUMNS = ["timesteps", "seconds", "success", "replans", "actions", "invalid",
                "ro_success", "ro_replans", "rp_success", "rp_replans"]


def _eval_row(path: Path, timesteps: int, seconds: float, score: dict, baseline: dict) -> None:
    with open(path, "a", newline="") as f:
        csv.writer(f).writerow([timesteps, round(seconds, 1), score["success"],
                                score["replans"], score["actions"], score["invalid"],
                                baseline["ro"]["success"], baseline["ro"]["replans"],
                                baseline["rp"]["success"], baseline["rp"]["replans"]])


def _callbacks(config: TrainConfig, out: Path, validation, env_kwargs, baseline):
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

    class EvalVersusBaselines(BaseCallback):
        """Every eval_freq steps: the model on the validation pool, beside RO and RP."""

        def __init__(self):
            super().__init__()
            self.next_eval = config.eval_freq
            self.path = out / "eval.csv"
            if not self.path.exists():  # train() starts it (a BC row may come first)
                with open(self.path, "w", newline="") as f:
                    csv.writer(f).writerow(EVAL_COLUMNS)
            self.began = time.perf_counter()

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                self.next_eval += config.eval_freq
                self.evaluate()
            return True

        def evaluate(self):
            score = evaluate_model(self.model, validation, env_kwargs, seeds=(0, 1),
                                   multi_agent=config.multi_agent)
            for key in ("success", "replans", "actions", "invalid"):
                self.logger.record(f"eval/{key}", score[key])
            _eval_row(self.path, self.num_timesteps, time.perf_counter() - self.began, score,
                      baseline)

        def _on_training_end(self) -> None:
            self.evaluate()

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=config.timesteps, unit="step", disable=not config.progress,
                            dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.n = min(self.num_timesteps, config.timesteps)
            self.bar.refresh()
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    per_env = max(1, config.checkpoint_freq // max(1, config.n_envs))
    return CallbackList([EvalVersusBaselines(), Progress(),
                         CheckpointCallback(per_env, str(out / "checkpoints"), "model")])


def updates_on_threads(model, threads: int) -> None:
    """Runs ``model``'s PPO updates (``model.train``) on ``threads`` torch threads, and its
    rollouts on the threads it had: the envs are idle during the updates, so a second core
    helps the batched backward passes there, while it slows the single-sample forwards of
    the rollouts (``TrainConfig.torch_threads``)."""
    import torch

    update = model.train

    def update_with_threads(*args, **kwargs):
        before = torch.get_num_threads()
        torch.set_num_threads(threads)
        try:
            return update(*args, **kwargs)
        finally:
            torch.set_num_threads(before)
    model.train = update_with_threads


def train(config: TrainConfig, callbacks: Sequence = ()):
    """Trains, saves ``model.zip`` and ``config.json`` in ``config.out``; returns the model.
    ``callbacks``: more SB3 callbacks (tests count the invalid actions chosen)."""
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if config.torch_threads > 0:
        torch.set_num_threads(config.torch_threads)

    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    layout = suite_layout()
    pool = training_pool(config.pool_size, seed=config.seed, layout=layout)
    names = {t[0] for t in pool}
    validation = [t for t in training_pool(config.validation_size + 4, seed=config.seed + 1000,
                                           layout=layout) if t[0] not in names]
    validation = validation[:config.validation_size]
    env_kwargs = _env_kwargs(config, layout)
    saved = {"train": asdict(config), "layout": layout,
             "env": {k: (asdict(v) if k == "reward" else v) for k, v in env_kwargs.items()
                     if k not in layout},
             "observation_scales": _scales(), "training_tasks": [t[0] for t in pool],
             "validation_tasks": [t[0] for t in validation]}
    (out / "config.json").write_text(json.dumps(saved, indent=2, default=str))

    if config.multi_agent:
        from .multiagent import SharedPolicyVecEnv  # imports SB3

        venv = SharedPolicyVecEnv(pool, env_kwargs, n_envs=config.n_envs, seed=config.seed)
    else:
        factories = [_EnvFactory(pool, env_kwargs, config.seed + i,
                                 str(out / f"monitor_{i}")) for i in range(config.n_envs)]
        subproc = config.vec_env == "subproc" or (config.vec_env == "auto" and config.n_envs > 1)
        venv = SubprocVecEnv(factories) if subproc else DummyVecEnv(factories)
    try:
        import tensorboard  # noqa: F401
        tb = str(out / "tb")
    except ImportError:
        tb = None
    policy, policy_kwargs = policy_spec(config, layout)
    ppo = dict(config.ppo)
    if policy_kwargs:
        ppo["policy_kwargs"] = {**policy_kwargs, **ppo.get("policy_kwargs", {})}
    model = MaskablePPO(policy, venv, seed=config.seed, verbose=0, tensorboard_log=tb, **ppo)
    if config.update_threads > 0:
        updates_on_threads(model, config.update_threads)
    baseline = baseline_scores(validation, env_kwargs, seeds=(0, 1))
    with open(out / "eval.csv", "w", newline="") as f:
        csv.writer(f).writerow(EVAL_COLUMNS)
    if config.bc_episodes > 0:
        saved["bc"] = imitate(config, model, pool, validation, env_kwargs, baseline, out)
        (out / "config.json").write_text(json.dumps(saved, indent=2, default=str))
    callback = _callbacks(config, out, validation, env_kwargs, baseline)
    callback.callbacks.extend(callbacks)
    model.learn(config.timesteps, callback=callback)
    model.save(out / "model.zip")
    venv.close()
    plot_curves(out)
    return model


def train_command(*, env: str = "planexec/Delivery-v0", algo: str = "maskable-ppo",
                  out: str = "runs/maskable_ppo", timesteps: int = 50_000, seed: int = 0,
                  n_envs: int = 1, vec_env: str = "auto", multi_agent: bool = False,
                  pool_size: int = 48,
                  eval_freq: int = 10_000, reward_time: Optional[float] = None,
                  policy: str = "mlp", bc_episodes: int = 0, progress: bool = True) -> int:
    """``planexec train``: :func:`train` with these settings (``reward_time``: the reward per
    simulated time unit, None for RewardConfig's), then where the model went. ValueError for
    an env or algorithm other than the only ones there are."""
    if env != "planexec/Delivery-v0":
        raise ValueError(f"--env {env}: training tasks come from the Robot Delivery "
                         f"generator; the only id is planexec/Delivery-v0")
    if algo != "maskable-ppo":
        raise ValueError(f"--algo {algo}: the only algorithm is maskable-ppo")
    train(TrainConfig(out=out, timesteps=timesteps, seed=seed, n_envs=n_envs, vec_env=vec_env,
                      multi_agent=multi_agent, pool_size=pool_size, eval_freq=eval_freq,
                      reward={} if reward_time is None else {"time": reward_time},
                      progress=progress, policy=policy, bc_episodes=bc_episodes))
    print(f"planexec train: model and config in {out}; evaluate with "
          f"planexec eval --policies ro,rp,learned:{out}")
    return 0


BC_SEED_BASE = 1_000_003  # demonstration env seeds: apart from the training envs' seeds


def imitate(config: TrainConfig, model, pool, validation, env_kwargs: dict, baseline: dict,
            out: Path) -> Dict[str, object]:
    """The BC phase: RO's demonstrations on the training pool (cached), cloned into
    ``model``, DAgger rounds if asked, the cloned model on the validation pool (an
    ``eval.csv`` row at 0 timesteps); ``bc.csv`` holds the epochs. Returns the summary."""
    began = time.perf_counter()
    gamma = float(config.ppo.get("gamma", 0.99))
    per_task = -(-config.bc_episodes // len(pool))
    seeds = [BC_SEED_BASE * (config.seed + 1) + r for r in range(per_task)]
    demos = cached_demonstrations(pool, env_kwargs, seeds, "ro", episodes=config.bc_episodes,
                                  multi_agent=config.multi_agent, gamma=gamma,
                                  progress=config.progress)
    clone = dict(epochs=config.bc_epochs, batch_size=config.bc_batch_size, lr=config.bc_lr,
                 value_coef=config.bc_value_coef, fit_value=config.bc_value_coef > 0,
                 repair_weight=config.bc_repair_weight, repair_rows=config.bc_repair_rows,
                 seed=config.seed)
    history = [dict(row, round=0) for row in behaviour_clone(model, demos, **clone)]
    rounds = [demos.stats]
    for r in range(1, config.bc_dagger_rounds + 1):
        more_seeds = [BC_SEED_BASE * (config.seed + 1) + per_task * r + k
                      for k in range(per_task)]
        more = collect_demonstrations(pool, env_kwargs, more_seeds, "ro",
                                      episodes=config.bc_episodes,
                                      multi_agent=config.multi_agent, gamma=gamma,
                                      learner=model, seed=config.seed + r)
        rounds.append(more.stats)
        demos = demos + more
        history += [dict(row, round=r) for row in behaviour_clone(model, demos, **clone)]
    with open(out / "bc.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, ["round", "epoch", "loss", "policy_loss", "value_loss",
                                    "accuracy", "choice_accuracy"])
        writer.writeheader()
        writer.writerows(history)
    score = evaluate_model(model, validation, env_kwargs, seeds=(0, 1),
                           multi_agent=config.multi_agent)
    _eval_row(out / "eval.csv", 0, time.perf_counter() - began, score, baseline)
    last = history[-1] if history else {}
    return {"episodes": config.bc_episodes, "rows": len(demos),
            "demonstrations": rounds, "epochs": config.bc_epochs,
            "dagger_rounds": config.bc_dagger_rounds,
            "loss": last.get("loss"), "accuracy": last.get("accuracy"),
            "choice_accuracy": last.get("choice_accuracy"), "validation": score,
            "ro_validation": baseline["ro"]}


def _scales() -> Dict[str, float]:
    fields = ObservationLayout.__dataclass_fields__
    return {k: fields[k].default for k in ("time_scale", "value_scale")}


def plot_curves(out: Path) -> None:
    """curves.png: validation success and replans against training steps, RO/RP as lines,
    and, after cloning (``bc.csv``), the cloning accuracy per epoch."""
    path = out / "eval.csv"
    if not path.exists():
        return
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    clone_rows = []
    if (out / "bc.csv").exists():
        with open(out / "bc.csv") as f:
            clone_rows = list(csv.DictReader(f))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [int(r["timesteps"]) for r in rows]
    panels = 3 if clone_rows else 2
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 3.6))
    for ax, key, title in ((axes[0], "success", "validation success rate"),
                           (axes[1], "replans", "replans per successful episode")):
        ax.plot(steps, [float(r[key]) for r in rows], marker="o", label="learned")
        for base, style in (("ro", "--"), ("rp", ":")):
            ax.axhline(float(rows[0][f"{base}_{key}"]), linestyle=style, color="k",
                       label=base.upper())
        ax.set_xlabel("training steps")
        ax.set_title(title, fontsize=10)
    axes[0].set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    if clone_rows:
        epochs = list(range(1, len(clone_rows) + 1))
        for key, label in (("accuracy", "all rows"), ("choice_accuracy", "rows with a choice")):
            axes[2].plot(epochs, [float(r[key]) for r in clone_rows], marker="o", label=label)
        axes[2].set_xlabel("cloning epoch (all rounds)")
        axes[2].set_title("agreement with RO on the demonstrations", fontsize=10)
        axes[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=110)
    plt.close(fig)
