"""Minari datasets of a policy's episodes on a suite: ``planexec dataset``.

    planexec dataset --policy ro --suite paper --episodes 78 --out datasets

Each episode is the one ``planexec eval`` plays for the same key: the suite's tasks in
order, run after run (episode ``i`` is task ``i mod T`` of run ``i div T``), each reset with
:func:`~training.evaluate.episode_seed` of ``(seed, task, run)``, in the env that eval builds
for the policy (its repairer and settings). Minari's ``DataCollector`` records them with
their infos (``record_infos=True``: numbers only, the same keys every step), so a dataset
holds per step the Dict observation (its ``action_mask`` key included), the action, the
reward, ``terminated``, ``truncated`` and the info (``action_mask``, ``triggers``,
``replans``, ``success``, the four ``replan_causes_<cause>`` ints, ...); each episode
keeps its seed and ``options`` (``{"task": name}``) as Minari episode metadata.
The same arguments write the same dataset.

The dataset goes to ``out/<dataset id>`` (Minari's ``MINARI_DATASETS_PATH`` layout: load it
with ``MINARI_DATASETS_PATH=out`` and ``minari.load_dataset(id)``), or, without ``out``, to
Minari's own root (``MINARI_DATASETS_PATH``, else ``~/.minari/datasets``). Its env spec is
``planexec/Delivery-v0`` with the episodes' arguments, so ``dataset.recover_environment()``
makes the env again.

Minari (``pip install "minari[create,hdf5]"``, in the test extra) is imported only here.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import warnings
from pathlib import Path
from typing import Iterator, List, Optional, Sequence

import gymnasium as gym
from tqdm import tqdm

import baselines
from planexec_env.envs import DELIVERY_ID
from planexec_env.errors import PlanexecError

from .evaluate import (EpisodeKey, EvalConfig, _learned, check_config, episode_seed,
                       is_learned, make_policy, planexec_version)

AUTHOR = "planexec"


def default_dataset_id(policy: str, suite: str = "paper", split: Optional[str] = None) -> str:
    """``planexec/delivery-<suite>[-<split>]/<policy>-v0``: the suite's name (a folder's
    last part) and the policy's, with characters Minari's ids do not take made ``-``."""
    suite_name = suite if suite in ("paper", "hard") else Path(suite).name or "suite"
    if split:
        suite_name += f"-{split}"
    return f"planexec/delivery-{_id_part(suite_name)}/{_id_part(policy)}-v0"


def _id_part(text: str) -> str:
    return re.sub(r"[^-\w]+", "-", text).strip("-") or "x"


def episode_keys(config: EvalConfig, episodes: int) -> List[EpisodeKey]:
    """The first ``episodes`` of eval's run-major order over ``config``'s tasks."""
    names = [e.name for e in config.entries()]
    runs = math.ceil(episodes / len(names))
    return [(task, config.policies[0], run) for run in range(runs) for task in names][:episodes]


@contextlib.contextmanager
def _datasets_root(out: Optional[str]) -> Iterator[None]:
    """Minari reads its root from ``MINARI_DATASETS_PATH`` on every call: set it to ``out``
    for the block (and put it back after)."""
    if out is None:
        yield
        return
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(out).resolve())
    try:
        yield
    finally:
        if before is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def _env_kwargs(config: EvalConfig, policy: str, tasks: Sequence[str]) -> dict:
    """``gym.make`` arguments of the env eval runs ``policy`` in (JSON-able: Minari stores
    them as the dataset's env spec); a baseline's repairer is installed by
    ``baselines.make``, as it does on any env."""
    if is_learned(policy):
        if _learned(policy).multi_agent:
            raise ValueError(f"policy {policy!r} is a multi-agent model: a Minari dataset "
                             f"records one agent's episodes (use a single-agent policy)")
        own = dict(_learned(policy).env_kwargs)
    else:
        own = dict(baselines.spec(policy).env_kwargs)
    kwargs = dict(suite=config.suite, task=list(tasks), split=config.split,
                  stochastic=config.stochastic, planner=config.planner,
                  initial_planner=config.initial_planner,
                  plan_time_limit=config.plan_time_limit, max_steps=config.max_steps,
                  time_limit=config.time_limit)
    kwargs.update(own)
    return kwargs


def collect_dataset(config: EvalConfig, episodes: int, dataset_id: Optional[str] = None,
                    out: Optional[str] = None, progress: bool = False):
    """Plays ``episodes`` episodes of ``config.policies[0]`` (see the module docstring) into
    a new Minari dataset and returns it (a ``minari.MinariDataset``). Raises ValueError for
    a bad configuration, a malformed id or an id that exists already."""
    try:
        import minari
        from minari.dataset.minari_dataset import parse_dataset_id
        from minari.storage import get_dataset_path
    except ImportError:
        raise PlanexecError('planexec dataset needs Minari: pip install "minari[create,hdf5]"'
                            ) from None
    if len(config.policies) != 1:
        raise ValueError(f"a dataset records one policy, got {', '.join(config.policies)}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes: must be a positive integer, got {episodes!r}")
    check_config(config)
    policy_name = config.policies[0]
    dataset_id = dataset_id or default_dataset_id(policy_name, config.suite, config.split)
    parse_dataset_id(dataset_id)  # a malformed id raises ValueError here
    keys = episode_keys(config, episodes)
    tasks = sorted({task for task, _, _ in keys})
    with _datasets_root(out):
        if get_dataset_path(dataset_id).exists():
            raise ValueError(f"dataset {dataset_id!r} exists already in "
                             f"{get_dataset_path()}: choose another --dataset-id or --out")
        env = gym.make(DELIVERY_ID, **_env_kwargs(config, policy_name, tasks))
        policy = make_policy(policy_name, env, config.policy_options.get(policy_name))
        collector = minari.DataCollector(env, record_infos=True)
        try:
            for task, _, run in tqdm(keys, desc=f"dataset {policy_name}", unit="episode",
                                     disable=not progress):
                obs, info = collector.reset(seed=episode_seed(config.seed, task, run),
                                            options={"task": task})
                policy.reset()
                while True:
                    action = policy.act(obs, info)
                    obs, _, terminated, truncated, info = collector.step(action)
                    if terminated or truncated:
                        break
            with warnings.catch_warnings():  # the fields given no value are said None
                warnings.filterwarnings("ignore", message=r".*is set to None",
                                        category=UserWarning)
                dataset = collector.create_dataset(
                    dataset_id, algorithm_name=policy_name,
                    author=f"{AUTHOR} {planexec_version()}",
                    description=_description(config, policy_name, episodes))
        finally:
            collector.close()
    return dataset


def _description(config: EvalConfig, policy: str, episodes: int) -> str:
    what = baselines.BASELINES[policy].description if policy in baselines.BASELINES \
        else "a learned dispatcher"
    suite = config.suite + (f" ({config.split})" if config.split else "")
    return (f"{episodes} episodes of {policy} ({what}) on planexec/Delivery-v0, suite "
            f"{suite}, seed {config.seed}: eval's episodes (task i mod T of run i div T, "
            f"seeded by (seed, task, run)); observations with the action mask, infos "
            f"recorded; written by planexec dataset")


def dataset_command(*, policy: str = "ro", suite: str = "paper", split: Optional[str] = None,
                    episodes: int = 39, seed: int = 0, tasks: Optional[Sequence[str]] = None,
                    dataset_id: Optional[str] = None, out: Optional[str] = None,
                    stochastic: str = "default", planner: str = "portfolio",
                    initial_planner: str = "reference", time_limit: float = 30.0,
                    progress: bool = True) -> int:
    """``planexec dataset``: :func:`collect_dataset`, then one line saying what was written."""
    config = EvalConfig(suite=suite, split=split, policies=(policy,), runs=1, seed=seed,
                        tasks=tuple(tasks) if tasks else None, stochastic=stochastic,
                        planner=planner, initial_planner=initial_planner,
                        plan_time_limit=time_limit)
    dataset = collect_dataset(config, episodes, dataset_id, out, progress=progress)
    successes = sum(bool(e.infos["success"][-1]) for e in dataset.iterate_episodes())
    print(f"{dataset.id}: {dataset.total_episodes} episodes, "
          f"{dataset.total_steps} steps, {successes} reached the goal; in "
          f"{dataset.storage.data_path.parent}")
    return 0
