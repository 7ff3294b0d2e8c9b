"""Learned dispatchers: a saved MaskablePPO model as a :class:`~policies.Policy`.

``policies.load("runs/x")`` (the run folder, or its ``model.zip``) reads the model and the
``config.json`` saved beside it (layout, observation scales, reward and stochastic settings),
so that an evaluation builds the env the model was trained for (:attr:`LearnedPolicy.env_kwargs`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Dict, Optional, Sequence, Union

import numpy as np


class LearnedPolicy:
    """A MaskablePPO model acting through ``env.step`` with the env's action mask.

    ``bind(env)`` attaches the (unwrapped) DispatchEnv whose masks it reads; ``act`` is then
    the model's deterministic masked choice. A multi-agent model (``multi_agent``) is bound to
    a DispatchParallelEnv, and the parameter-shared model acts for every agent
    (:meth:`act_parallel`). ``fit(env)`` binds a plan-graph model to an env of another size.
    """

    name = "learned"

    def __init__(self, model, config: Optional[dict] = None, path: Optional[str] = None):
        self.model = model
        self.config = config or {}
        self.path = path
        self.env = None

    @property
    def env_kwargs(self) -> Dict[str, object]:
        """The env settings the model was trained with: the layout (observation and action
        spaces) and when REPAIR is allowed."""
        kwargs = dict(self.config.get("layout", {}))
        if kwargs:  # models saved before the plan-graph keys were trained without them
            kwargs.setdefault("max_edges", 0)
        if "repair_when" in self.config.get("env", {}):
            kwargs["repair_when"] = self.config["env"]["repair_when"]
        return kwargs

    @property
    def multi_agent(self) -> bool:
        return bool(self.config.get("train", {}).get("multi_agent", False))

    def make_env(self, tasks: Optional[Sequence] = None, *, layout: bool = True, **kwargs):
        """A new env of the kind the model acts in (a DispatchParallelEnv for a multi-agent
        model, a DispatchEnv otherwise) with the model's :attr:`env_kwargs` under ``kwargs``.

        Args:
            tasks: compiled tasks (``DispatchEnv``'s first argument); ``None``: the Delivery
                suite or generator, from ``kwargs`` (``make_delivery_env``'s arguments).
            layout: ``False`` keeps only the model's action schemas and its settings
                (``repair_when``): the env sizes its spaces to its own tasks, and
                :meth:`fit` then resizes a plan-graph model onto them.
        """
        from planexec_env.envs import DispatchEnv, make_delivery_env
        from planexec_env.envs.parallel import DispatchParallelEnv, parallel_env

        own = self.env_kwargs
        if not layout:
            own = {k: v for k, v in own.items() if k in ("schemas", "repair_when")}
        kwargs = {**own, **kwargs}
        if tasks is None:
            return (parallel_env if self.multi_agent else make_delivery_env)(**kwargs)
        return (DispatchParallelEnv if self.multi_agent else DispatchEnv)(tasks, **kwargs)

    def bind(self, env) -> "LearnedPolicy":
        """Binds the policy to ``env``: a DispatchEnv (a wrapped env is unwrapped: the policy
        reads its action masks) for a single-agent model, a DispatchParallelEnv for a
        multi-agent one."""
        env = getattr(env, "unwrapped", env)
        observation_space, _ = self._spaces_of(env)
        if observation_space != self.model.observation_space:
            raise ValueError(f"the env's observation space differs from the model's "
                             f"({self.path or 'in memory'}); build the env with "
                             f"policy.env_kwargs, or fit(env) a plan-graph model")
        self.env = env
        return self

    def fit(self, env) -> "LearnedPolicy":
        """Binds the policy to ``env`` of any layout (more nodes, edges or robots than it
        was trained on): a :class:`~policies.graph_policy.PlanGraphPolicy` keeps its weights
        on ``env``'s spaces (:func:`~policies.graph_policy.resize`)."""
        from policies.graph_policy import resize

        env = getattr(env, "unwrapped", env)
        observation_space, action_space = self._spaces_of(env)
        if observation_space != self.model.observation_space:
            self.model = resize(self.model, observation_space, action_space)
        return self.bind(env)

    def _spaces_of(self, env):
        """(observation space, action space) of one agent of ``env``, as the model sees them."""
        is_parallel = callable(env.observation_space)  # PettingZoo: a space per agent
        if is_parallel != self.multi_agent:
            kind = "multi-agent" if self.multi_agent else "single-agent"
            wanted = "DispatchParallelEnv" if self.multi_agent else "DispatchEnv"
            raise ValueError(f"a {kind} model ({self.path or 'in memory'}) runs in a "
                             f"{wanted}, not in {type(env).__name__}")
        if not is_parallel:
            return model_view(env.observation_space, self.model.observation_space), \
                env.action_space
        agent = env.possible_agents[0]
        return env.observation_space(agent)["observation"], env.action_space(agent)

    def reset(self) -> None:
        pass

    def act(self, obs, info: dict) -> int:
        if self.env is None:
            raise RuntimeError("bind(env) before act()")
        if self.multi_agent:  # a shared per-agent model driving the single-agent env
            raise ValueError("a multi-agent model acts through act_parallel")
        mask = self.env.action_masks().astype(bool)
        keys = self.model.observation_space.spaces
        if isinstance(obs, dict) and len(obs) != len(keys):  # a model without the mask key
            obs = {k: obs[k] for k in keys}
        action, _ = self.model.predict(obs, action_masks=mask, deterministic=True)
        return int(action)

    def act_parallel(self, observations: dict) -> Dict[str, int]:
        """Joint action: each agent's own observation and mask through the shared model, in
        one batch; an agent whose mask allows one action takes it without a forward pass."""
        actions, asking = {}, []
        for agent, o in observations.items():
            allowed = np.flatnonzero(o["action_mask"])
            if len(allowed) == 1:
                actions[agent] = int(allowed[0])
            else:
                asking.append(agent)
        if asking:
            batch = {key: np.stack([observations[a]["observation"][key] for a in asking])
                     for key in observations[asking[0]]["observation"]}
            masks = np.stack([observations[a]["action_mask"] for a in asking]).astype(bool)
            chosen, _ = self.model.predict(batch, action_masks=masks, deterministic=True)
            actions.update({a: int(c) for a, c in zip(asking, chosen)})
        return {agent: actions[agent] for agent in observations}


def model_view(env_space, model_space):
    """The part of a single-agent env's Dict observation space a model reads: all of it, or,
    for a model saved before the observation had an ``action_mask`` key (the shipped ones),
    all of it but that key (the node features hold the mask too)."""
    from gymnasium import spaces

    if isinstance(env_space, spaces.Dict) and isinstance(model_space, spaces.Dict) and \
            "action_mask" in env_space.spaces and "action_mask" not in model_space.spaces:
        return spaces.Dict({k: s for k, s in env_space.spaces.items() if k != "action_mask"})
    return env_space


def model_file(path: Union[str, Path]) -> Path:
    """The model of a run folder (its ``model.zip``), or ``path`` itself if it is a file."""
    path = Path(path)
    return path / "model.zip" if path.is_dir() else path


def load(path: Union[str, Path]) -> LearnedPolicy:
    """The learned policy saved in a run folder (``model.zip`` + ``config.json``)."""
    from sb3_contrib import MaskablePPO  # torch and SB3 (2.5 s) load with the first model

    model = model_file(path)
    if not model.exists():
        raise ValueError(f"{model}: no such model file")
    config_file = model.parent / "config.json"
    config = json.loads(config_file.read_text()) if config_file.exists() else {}
    return LearnedPolicy(MaskablePPO.load(model, device="cpu"), config, str(model))


