"""Imitation of a scripted dispatcher (RO), before MaskablePPO fine-tuning (issue #20).

    demos = collect_demonstrations(pool, env_kwargs, seeds=range(2))      # RO's episodes
    history = behaviour_clone(model, demos, epochs=10, batch_size=256, lr=1e-3)
    more = collect_demonstrations(pool, env_kwargs, seeds=[7], learner=model)  # DAgger
    history = behaviour_clone(model, demos + more, epochs=10)

Demonstrations are played in the learner's env (``env_kwargs``, as training builds it:
``repair_when="needed"``, REPAIR offered only after a trigger or when nothing can be dispatched
and nothing runs); the teacher decides from the env's symbolic state (its executor), not from
``info``. Per step they hold what the learner sees (the Dict observation), the
learner's mask (``env.action_masks()``) and the teacher's label.

RO may ask REPAIR where the learner's mask forbids it (its search found no valid order, but
no trigger was raised since the last dispatch). Then the learner-feasible substitute is
executed and recorded as the label: WAIT if the mask offers it (an action ends, and the state
is judged again), else RP's plan-order choice (:meth:`PlanOrderPolicy.next_plan_action`),
else the first allowed action. ``stats["mismatch"]`` counts these by the kind of action the
teacher wanted and ``teacher_actions`` keeps the teacher's own choice; on the default pool it
is under 1% of the steps, all REPAIR.

Multi-agent (``multi_agent=True``: the PettingZoo :class:`DispatchParallelEnv`, one policy
shared by every robot): the teacher's single action becomes a joint action the way the
parallel env executes it: a dispatched node goes to the agent that owns it and the others
WAIT (an agent's WAIT is only carried out when nobody dispatched); WAIT is everybody's WAIT;
REPAIR is everybody's REPAIR (one repair happens). Since the parallel env carries out every
agent's dispatch in one step, a run of teacher dispatches at one clock time may be done at
once: by default (``joint_labels="instant"``) an agent labelled WAIT gets instead its own node
that the teacher dispatches later in that run, if its mask allows it already (on the default
pool 3% of the rows; with "sequential" labels, WAIT there and the node one step later,
cloning reaches 0.80 accuracy on the rows with a choice, 0.96 with "instant" ones). A row
per agent and step; an agent's
label that its own mask does not allow (a WAIT while WAIT is masked because the team has
nothing to wait for) has ``valid = False`` and is left out of cloning.

DAgger: with ``learner=model`` the learner's (masked, deterministic) actions are executed
(the teacher's with probability ``beta``) and every state is labelled by the teacher, which
can judge any state since it reads only the env's symbolic state.

Datasets are stacked numpy arrays (:class:`Demonstrations`), saved with ``np.savez_compressed``;
:func:`cached_demonstrations` keeps teacher-only datasets on disk keyed by the code digest,
tasks, settings and seeds. Everything is seeded (env seeds, ``numpy.random.Generator``,
``torch.manual_seed``); no wall-clock value enters a dataset or a cloning result.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from tqdm import tqdm

import baselines
from baselines.dispatchers import PlanOrderPolicy
from planexec_env.envs import DispatchEnv
from planexec_env.envs.parallel import DispatchParallelEnv

from .evaluate import code_sha
from .memo import _folder, file_digest

#: behaviour_clone's ``repair_rows``: the rows labelled REPAIR, or every row offering it
REPAIR_ROWS = ("label", "offered")

@dataclass
class Demonstrations:
    """Stacked steps: ``obs[key]`` (N, ...) in the shape and dtype of the env's observation
    space, ``masks`` (N, A) bool (the learner's), ``actions`` (N,) the labels (the
    learner-feasible teacher action), ``teacher_actions`` (N,) what the teacher itself chose,
    ``valid`` (N,) whether the label is allowed by the mask (rows that are not are left out
    of cloning), ``returns`` (N,) the discounted return from the step on (the executed
    trajectory's rewards, ``gamma``),
    ``episode`` (N,) the episode index of the row, ``agent`` (N,) the agent index (0 for
    single-agent), and ``stats``: episodes, steps, teacher successes, mismatches."""

    obs: Dict[str, np.ndarray]
    masks: np.ndarray
    actions: np.ndarray
    teacher_actions: np.ndarray
    valid: np.ndarray
    returns: np.ndarray
    episode: np.ndarray
    agent: np.ndarray
    stats: Dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    def __add__(self, other: "Demonstrations") -> "Demonstrations":
        """Both datasets' rows (DAgger aggregation); episode indices stay distinct."""
        if set(self.obs) != set(other.obs):
            raise ValueError("datasets of different observation spaces")
        shift = int(self.episode.max()) + 1 if len(self) else 0
        stats = {"episodes": self.stats.get("episodes", 0) + other.stats.get("episodes", 0),
                 "parts": [self.stats, other.stats]}
        return Demonstrations(
            {k: np.concatenate([self.obs[k], other.obs[k]]) for k in self.obs},
            np.concatenate([self.masks, other.masks]),
            np.concatenate([self.actions, other.actions]),
            np.concatenate([self.teacher_actions, other.teacher_actions]),
            np.concatenate([self.valid, other.valid]),
            np.concatenate([self.returns, other.returns]),
            np.concatenate([self.episode, other.episode + shift]),
            np.concatenate([self.agent, other.agent]), stats)

    def save(self, path: Union[str, Path]) -> Path:
        """``np.savez_compressed`` of the arrays (observation keys as ``obs.KEY``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"obs.{k}": v for k, v in self.obs.items()}
        arrays.update(masks=self.masks, actions=self.actions,
                      teacher_actions=self.teacher_actions, valid=self.valid,
                      returns=self.returns, episode=self.episode, agent=self.agent,
                      stats=np.array(json.dumps(self.stats, sort_keys=True)))
        temporary = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        np.savez_compressed(temporary, **arrays)
        os.replace(temporary, path)
        return path

    @classmethod
    def load(cls, path: Union[str, Path]) -> "Demonstrations":
        with np.load(path, allow_pickle=False) as data:
            obs = {k[4:]: data[k] for k in data.files if k.startswith("obs.")}
            return cls(obs, data["masks"], data["actions"], data["teacher_actions"],
                       data["valid"], data["returns"], data["episode"], data["agent"],
                       json.loads(str(data["stats"])))


class _Builder:
    """Rows as they are recorded, one list per column; episode returns filled at the end."""

    def __init__(self, space):
        self.keys = list(space.spaces)
        self.dtypes = {k: space[k].dtype for k in self.keys}
        self.obs: Dict[str, List[np.ndarray]] = {k: [] for k in self.keys}
        self.masks: List[np.ndarray] = []
        self.actions: List[int] = []
        self.teacher: List[int] = []
        self.agent: List[int] = []
        self.episode: List[int] = []
        self.returns: List[float] = []
        self._open: Dict[int, List[Tuple[int, float]]] = {}  # agent -> [(row, reward)]

    def add(self, obs: dict, mask: np.ndarray, action: int, teacher: int, agent: int,
            episode: int) -> int:
        for k in self.keys:
            self.obs[k].append(np.array(obs[k], dtype=self.dtypes[k]))
        self.masks.append(np.asarray(mask).astype(bool))
        self.actions.append(int(action))
        self.teacher.append(int(teacher))
        self.agent.append(agent)
        self.episode.append(episode)
        self.returns.append(0.0)
        self._open.setdefault(agent, []).append([len(self.actions) - 1, 0.0])
        return len(self.actions) - 1

    def reward(self, agent: int, value: float) -> None:
        """The reward that followed the agent's last row."""
        self._open[agent][-1][1] = float(value)

    def end_episode(self, gamma: float) -> None:
        for rows in self._open.values():
            ret = 0.0
            for row, reward in reversed(rows):
                ret = reward + gamma * ret
                self.returns[row] = ret
        self._open = {}

    def build(self, space, n_actions: int, stats: dict) -> Demonstrations:
        n = len(self.actions)
        obs = {k: (np.stack(self.obs[k]) if n else
                   np.zeros((0,) + space[k].shape, self.dtypes[k])) for k in self.keys}
        masks = np.stack(self.masks) if n else np.zeros((0, n_actions), bool)
        actions = np.asarray(self.actions, dtype=np.int64)
        valid = masks[np.arange(n), actions] if n else np.zeros(0, bool)
        stats = dict(stats, rows=n, valid_rows=int(valid.sum()))
        return Demonstrations(obs, masks, actions, np.asarray(self.teacher, dtype=np.int64),
                              valid, np.asarray(self.returns, dtype=np.float32),
                              np.asarray(self.episode, dtype=np.int32),
                              np.asarray(self.agent, dtype=np.int16), stats)


def _substitute(env, mask: np.ndarray) -> int:
    """A learner-feasible action in place of a teacher action the mask forbids: WAIT, else
    RP's plan-order choice, else the first allowed action."""
    if mask[env.WAIT]:
        return env.WAIT
    choice = PlanOrderPolicy.next_plan_action(env, env.executor)
    if mask[choice]:
        return int(choice)
    allowed = np.flatnonzero(mask)
    return int(allowed[0]) if allowed.size else env.WAIT


def _kind(env, action: int) -> str:
    return "repair" if action == env.REPAIR else "wait" if action == env.WAIT else "node"


def _learner_action(model, obs: dict, mask: np.ndarray) -> int:
    action, _ = model.predict(obs, action_masks=mask.astype(bool), deterministic=True)
    return int(action)


def collect_demonstrations(tasks, env_kwargs: dict, seeds: Sequence[int], teacher: str = "ro",
                           *, episodes: Optional[int] = None, multi_agent: bool = False,
                           gamma: float = 0.995, learner=None, beta: float = 0.0,
                           seed: int = 0, teacher_options: Optional[dict] = None,
                           joint_labels: str = "instant",
                           progress: bool = False) -> Demonstrations:
    """The teacher's episodes on ``tasks`` x ``seeds`` (seed-major: every task's first seed,
    then the second, ...; ``episodes`` keeps the first that many) in the learner's env.

    Args:
        tasks: ``[(name, domain, problem)]``.
        env_kwargs: the learner env's keyword arguments.
        seeds: env seeds of each task's episodes.
        teacher: a baseline name (``baselines.make``), "ro" by default.
        multi_agent: play the parallel env, a row per agent (see the module docstring).
        joint_labels: multi-agent labels: "sequential" (the dispatching agent gets its node,
            the others WAIT) or "instant" (besides, an agent's WAIT becomes its own node that
            the teacher dispatches later at the same clock time, if its mask allows it now).
        gamma: the discount of ``returns`` (PPO's, so that the critic can be fitted).
        learner: a MaskablePPO model for DAgger: its actions are executed (the teacher's with
            probability ``beta``, drawn from ``numpy.random.default_rng(seed)``), the teacher
            labels.
        teacher_options: keyword arguments of the teacher policy.

    ``stats``: episodes, steps (decisions; rows are steps x agents in the parallel env),
    success and replans of the executed episodes (the teacher's; with a learner, the mixed
    ones), ``invalid_executed`` (0 unless a learner chose outside its mask), ``clock_limited``
    (teacher decisions or planner calls cut by a wall-clock safety net: 0 means the dataset
    is a function of code, tasks, settings and seeds), ``mismatch`` (teacher actions the
    learner's mask forbids, by kind) and ``mismatch_share`` (of the steps).
    """
    if joint_labels not in ("instant", "sequential"):
        raise ValueError(f"joint_labels must be 'instant' or 'sequential', got "
                         f"{joint_labels!r}")
    pairs = [(t[0], int(s)) for s in seeds for t in tasks]
    if episodes is not None:
        pairs = pairs[:episodes]
    rng = np.random.default_rng(seed)
    if multi_agent:
        penv = DispatchParallelEnv(tasks, **env_kwargs)
        base = penv.dispatch_env
        space = penv.observation_space(penv.possible_agents[0])["observation"]
    else:
        penv = None
        base = DispatchEnv(tasks, **env_kwargs)
        space = base.observation_space
    policy = baselines.make(teacher, base, **(teacher_options or {}))
    builder = _Builder(space)
    mismatch: Counter = Counter()
    stats = Counter()
    bar = None
    if progress:
        bar = tqdm(total=len(pairs), unit="episode", dynamic_ncols=True)
    for e, (name, env_seed) in enumerate(pairs):
        policy.reset()
        if multi_agent:
            info = _play_parallel(penv, base, policy, builder, e, name, env_seed, mismatch,
                                  stats, learner, beta, rng, joint_labels)
        else:
            info = _play_single(base, base, policy, builder, e, name, env_seed, mismatch,
                                stats, learner, beta, rng)
        builder.end_episode(gamma)
        stats["episodes"] += 1
        stats["success"] += bool(info["success"])
        stats["replans"] += int(info["replans"])
        stats["clock_limited"] += int(info["clock_limited"])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    summary = {"teacher": teacher, "multi_agent": multi_agent, "dagger": learner is not None,
               "beta": beta if learner is not None else 1.0, "gamma": gamma,
               "episodes": stats["episodes"], "steps": stats["steps"],
               "success": stats["success"] / max(1, stats["episodes"]),
               "replans": stats["replans"] / max(1, stats["episodes"]),
               "invalid_executed": stats["invalid"],
               "clock_limited": stats["clock_limited"],
               "mismatch": dict(sorted(mismatch.items())),
               "relabelled": stats["relabelled"],
               "mismatch_share": sum(mismatch.values()) / max(1, stats["steps"])}
    n_actions = base.action_space.n
    return builder.build(space, n_actions, summary)


def _play_single(env, base, policy, builder, e, name, env_seed, mismatch, stats, learner,
                 beta, rng) -> dict:
    obs, info = env.reset(seed=env_seed, options={"task": name})
    while True:
        mask = env.action_masks()
        wanted = int(policy.act(obs, info))
        label = wanted
        if not mask[wanted]:
            mismatch[_kind(env, wanted)] += 1
            label = _substitute(env, mask)
        builder.add(obs, mask, label, wanted, 0, e)
        action = label
        if learner is not None and not (beta > 0 and rng.random() < beta):
            action = _learner_action(learner, obs, mask)
        obs, reward, terminated, truncated, info = env.step(action)
        builder.reward(0, reward)
        stats["steps"] += 1
        stats["invalid"] += bool(info["invalid_action"])
        if terminated or truncated:
            return info


def _play_parallel(penv, base, policy, builder, e, name, env_seed, mismatch, stats, learner,
                   beta, rng, joint_labels: str = "instant") -> dict:
    agents = list(penv.possible_agents)
    observations, infos = penv.reset(seed=env_seed, options={"task": name})
    info = infos[agents[0]]
    steps: List[Tuple[List[int], float, int]] = []  # (rows by agent, clock, teacher action)
    while penv.agents:
        mask = base.action_masks()
        wanted = int(policy.act(None, info))  # the scripted teachers read the env
        executed = wanted
        if not mask[wanted]:
            mismatch[_kind(base, wanted)] += 1
            executed = _substitute(base, mask)
        joint = _joint_labels(penv, observations, executed, mismatch)
        rows = [builder.add(observations[a]["observation"], observations[a]["action_mask"],
                            joint[a], wanted if joint[a] == executed else penv.WAIT, j, e)
                for j, a in enumerate(agents)]
        steps.append((rows, float(base.executor.now), executed))
        actions = joint
        if learner is not None and not (beta > 0 and rng.random() < beta):
            actions = {a: _learner_action(learner, observations[a]["observation"],
                                          observations[a]["action_mask"]) for a in agents}
        observations, rewards, _, _, infos = penv.step(actions)
        for j, agent in enumerate(agents):
            builder.reward(j, rewards[agent])
        info = infos[agents[0]]
        stats["steps"] += 1
        stats["invalid"] += sum(bool(i.get("invalid_action")) for i in infos.values())
    if joint_labels == "instant":
        stats["relabelled"] += _same_instant_labels(builder, steps, penv.WAIT)
    return info


def _same_instant_labels(builder, steps, wait: int) -> int:
    """Within a run of consecutive teacher dispatches at one clock time, an agent labelled
    WAIT gets its own node that the teacher dispatches later in the run, if its mask allows
    it now: the parallel env carries out all agents' dispatches in one step, so the shared
    policy may dispatch what the teacher dispatched one after the other at that instant.
    Returns how many labels changed."""
    changed = 0
    start = 0
    while start < len(steps):
        end = start
        while end < len(steps) and steps[end][2] < wait and steps[end][1] == steps[start][1]:
            end += 1
        for s in range(start, end):
            for j, row in enumerate(steps[s][0]):
                if builder.actions[row] != wait:
                    continue
                later = next((builder.actions[steps[t][0][j]] for t in range(s + 1, end)
                              if builder.actions[steps[t][0][j]] < wait), None)
                if later is not None and builder.masks[row][later]:
                    builder.actions[row] = int(later)
                    changed += 1
        start = max(end, start + 1)
    return changed


def _joint_labels(penv, observations: dict, action: int, mismatch: Counter) -> Dict[str, int]:
    """The single-agent ``action`` as the parallel env's joint action (module docstring)."""
    agents = list(penv.possible_agents)
    if action in (penv.WAIT, penv.REPAIR):
        return {a: action for a in agents}
    owners = [a for a in agents if observations[a]["observation"]["owned"][action] > 0]
    if not owners:  # a node of nobody: the parallel env cannot dispatch it
        mismatch["unowned_node"] += 1
        return {a: penv.WAIT for a in agents}
    return {a: (action if a == owners[0] else penv.WAIT) for a in agents}


def cached_demonstrations(tasks, env_kwargs: dict, seeds: Sequence[int], teacher: str = "ro",
                          **kwargs) -> Demonstrations:
    """:func:`collect_demonstrations` (teacher only, no learner), read back from the planexec
    cache when the code, the tasks' files, the settings and the seeds are the same."""
    if kwargs.get("learner") is not None:
        raise ValueError("DAgger datasets depend on the learner: collect them directly")
    key = [code_sha(), [t[0] for t in tasks], file_digest(p for t in tasks for p in t[1:]),
           sorted(env_kwargs.items()), [int(s) for s in seeds], teacher,
           sorted((k, v) for k, v in kwargs.items() if k != "progress")]
    text = json.dumps(key, sort_keys=True, default=str)
    path = _folder("demonstrations") / f"{hashlib.sha256(text.encode()).hexdigest()}.npz"
    try:
        return Demonstrations.load(path)
    except (OSError, ValueError, KeyError):
        pass
    demos = collect_demonstrations(tasks, env_kwargs, seeds, teacher, **kwargs)
    demos.save(path)
    return demos


def behaviour_clone(model, dataset: Demonstrations, epochs: int = 10, batch_size: int = 256,
                    lr: float = 1e-3, *, value_coef: float = 0.5, fit_value: bool = True,
                    ent_coef: float = 0.0, max_grad_norm: Optional[float] = None,
                    repair_weight: float = 1.0, repair_rows: str = "label", seed: int = 0,
                    progress: bool = False) -> List[Dict[str, float]]:
    """Supervised cloning of ``dataset``'s labels into ``model.policy`` (any sb3-contrib
    MaskableActorCriticPolicy: only ``evaluate_actions`` and ``get_distribution`` are used).

    Each epoch minimises ``-log pi(label | obs, mask)`` over shuffled minibatches of the valid
    rows (a mean weighted 1 per row, ``repair_weight`` for a row whose label is REPAIR, the
    last action, or with ``repair_rows="offered"`` for every row whose mask offers REPAIR
    beside another action, whatever its label: the states where repairing or not is decided,
    so that the teacher's "retry, do not repair" weighs as much as its REPAIR; Adam, its own
    optimizer: PPO's is untouched), plus ``value_coef`` times the squared error of the value
    head to the teacher's discounted returns when ``fit_value`` (so that PPO fine-tuning
    starts from a critic of the cloned behaviour), minus ``ent_coef`` times the entropy.
    Returns one dict per epoch: ``loss``, ``policy_loss``, ``value_loss`` (minibatch
    means over the epoch), ``accuracy``: after the epoch, the share of valid rows whose
    argmax masked action (the policy's deterministic choice) is the label, and
    ``choice_accuracy``: the same over the rows whose mask allows more than one action (where
    the mask alone does not decide; NaN if there is none)."""
    import torch as th  # torch (2.5 s) loads with the first cloning, not with this module

    if epochs < 0 or batch_size < 1 or not lr > 0 or not repair_weight > 0:
        raise ValueError("epochs >= 0, batch_size >= 1, lr > 0 and repair_weight > 0 are "
                         "needed")
    if repair_rows not in REPAIR_ROWS:
        raise ValueError(f"repair_rows must be 'label' or 'offered', got {repair_rows!r}")
    policy = model.policy
    device = policy.device
    keep = np.flatnonzero(dataset.valid)
    if keep.size == 0:
        raise ValueError("the dataset has no row whose label its mask allows")
    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    obs = {k: th.as_tensor(v[keep], device=device) for k, v in dataset.obs.items()}
    masks = th.as_tensor(dataset.masks[keep], device=device)
    actions = th.as_tensor(dataset.actions[keep], device=device)
    returns = th.as_tensor(dataset.returns[keep], dtype=th.float32, device=device)
    repair = dataset.masks.shape[1] - 1
    if repair_rows == "label":
        heavy = actions == repair
    else:
        heavy = masks[:, repair].bool() & (masks.sum(dim=1) > 1)
    weights = th.where(heavy, th.tensor(float(repair_weight), device=device),
                       th.tensor(1.0, device=device))
    optimizer = th.optim.Adam(policy.parameters(), lr=lr)
    n = keep.size
    history = []
    for epoch in range(epochs):
        policy.set_training_mode(True)
        order = rng.permutation(n)
        sums = np.zeros(3)
        batches = 0
        for start in range(0, n, batch_size):
            idx = th.as_tensor(order[start:start + batch_size], device=device)
            batch = {k: v[idx] for k, v in obs.items()}
            values, log_prob, entropy = policy.evaluate_actions(batch, actions[idx],
                                                                action_masks=masks[idx])
            w = weights[idx]
            policy_loss = -(w * log_prob).sum() / w.sum()
            value_loss = th.mean((values.flatten() - returns[idx]) ** 2)
            loss = policy_loss + (value_coef * value_loss if fit_value else 0.0)
            if ent_coef and entropy is not None:
                loss = loss - ent_coef * entropy.mean()
            optimizer.zero_grad()
            loss.backward()
            if max_grad_norm is not None:
                th.nn.utils.clip_grad_norm_(policy.parameters(), max_grad_norm)
            optimizer.step()
            sums += [loss.item(), policy_loss.item(), value_loss.item()]
            batches += 1
        accuracy, choice = clone_accuracy(policy, obs, masks, actions, choices=True)
        row = {"epoch": epoch + 1, "loss": float(sums[0] / batches),
               "policy_loss": float(sums[1] / batches), "value_loss": float(sums[2] / batches),
               "accuracy": accuracy, "choice_accuracy": choice}
        history.append(row)
        if progress:
            print(f"bc epoch {row['epoch']}: loss {row['loss']:.4f} "
                  f"accuracy {row['accuracy']:.3f}", flush=True)
    policy.set_training_mode(False)
    return history


def clone_accuracy(policy, obs, masks=None, actions=None, batch_size: int = 1024,
                   choices: bool = False):
    """The share of rows whose argmax masked action is ``actions`` (tensors on the policy's
    device, or a :class:`Demonstrations`' valid rows when ``obs`` is one); with ``choices``,
    ``(accuracy, accuracy over the rows with more than one allowed action)``."""
    import torch as th

    if isinstance(obs, Demonstrations):
        keep = np.flatnonzero(obs.valid)
        device = policy.device
        obs, masks, actions = ({k: th.as_tensor(v[keep], device=device)
                                for k, v in obs.obs.items()},
                               th.as_tensor(obs.masks[keep], device=device),
                               th.as_tensor(obs.actions[keep], device=device))
    policy.set_training_mode(False)
    n = int(actions.shape[0])
    right = right_choice = n_choice = 0
    with th.no_grad():
        for start in range(0, n, batch_size):
            batch = {k: v[start:start + batch_size] for k, v in obs.items()}
            m = masks[start:start + batch_size]
            dist = policy.get_distribution(batch, action_masks=m)
            hit = dist.mode() == actions[start:start + batch_size]
            several = m.sum(dim=1) > 1
            right += int(hit.sum())
            right_choice += int((hit & several).sum())
            n_choice += int(several.sum())
    accuracy = right / max(1, n)
    if not choices:
        return accuracy
    return accuracy, (right_choice / n_choice if n_choice else float("nan"))


__all__ = ["Demonstrations", "behaviour_clone", "cached_demonstrations", "clone_accuracy",
           "collect_demonstrations"]
