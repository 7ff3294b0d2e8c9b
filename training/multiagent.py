"""A parameter-shared policy over DispatchParallelEnv, as an SB3 VecEnv that serves masks.

Every agent of every parallel env is one slot of the VecEnv (``num_envs = n_envs x
agents``), so one MaskablePPO model learns from all robots' experience. Slot ``i * A + j`` is
agent ``j`` of env ``i``. Observations are each agent's ``observation`` Dict (the nested
``{"observation", "action_mask"}`` of PettingZoo is split: SB3 policies take flat Dicts) and
``env_method("action_masks")`` returns each agent's ``action_mask``, which is how
MaskablePPO asks for masks (SuperSuit's vec-env conversion does not forward it). When a
parallel episode ends, all its slots report done, with ``terminal_observation`` in their
infos, and the env is reset.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, List, Optional, Sequence

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from planexec_env.envs.parallel import DispatchParallelEnv


class SharedPolicyVecEnv(VecEnv):
    """``n_envs`` DispatchParallelEnvs over ``tasks``, one VecEnv slot per agent.

    Args:
        tasks: ``[(name, domain, problem)]`` for DispatchParallelEnv.
        env_kwargs: its other keyword arguments (layout, stochastic model, ...).
        n_envs: parallel envs (stepped in this process).
        seed: env ``i`` is reset first with ``seed + i``.
    """

    def __init__(self, tasks, env_kwargs: dict, n_envs: int = 1, seed: int = 0):
        self.envs = [DispatchParallelEnv(tasks, **env_kwargs) for _ in range(n_envs)]
        self.agents: List[str] = list(self.envs[0].possible_agents)
        first = self.agents[0]
        observation_space = self.envs[0].observation_space(first)["observation"]
        action_space = self.envs[0].action_space(first)
        super().__init__(n_envs * len(self.agents), observation_space, action_space)
        self.keys = list(observation_space.spaces)
        self._seeds: List[Optional[int]] = [seed + i for i in range(n_envs)]
        self._masks = np.ones((self.num_envs, action_space.n), dtype=bool)
        self._actions: Optional[np.ndarray] = None
        self._obs = OrderedDict((k, np.zeros((self.num_envs,) + space.shape, space.dtype))
                                for k, space in observation_space.spaces.items())

    def _slot(self, env: int, agent: int) -> int:
        return env * len(self.agents) + agent

    def _store(self, env: int, observations: dict) -> None:
        for j, agent in enumerate(self.agents):
            o = observations[agent]
            k = self._slot(env, j)
            for key in self.keys:
                self._obs[key][k] = o["observation"][key]
            self._masks[k] = o["action_mask"].astype(bool)

    def _copy_obs(self) -> OrderedDict:
        return OrderedDict((k, v.copy()) for k, v in self._obs.items())

    def reset(self):
        for i, env in enumerate(self.envs):
            observations, _ = env.reset(seed=self._seeds[i])
            self._seeds[i] = None
            self._store(i, observations)
        return self._copy_obs()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: List[dict] = [{} for _ in range(self.num_envs)]
        for i, env in enumerate(self.envs):
            joint = {agent: int(self._actions[self._slot(i, j)])
                     for j, agent in enumerate(self.agents)}
            observations, r, terms, truncs, env_infos = env.step(joint)
            ended = all(terms.values()) or all(truncs.values())
            self._store(i, observations)
            for j, agent in enumerate(self.agents):
                k = self._slot(i, j)
                rewards[k] = r[agent]
                info = dict(env_infos.get(agent, {}))
                if ended:
                    dones[k] = True
                    info["terminal_observation"] = OrderedDict(
                        (key, observations[agent]["observation"][key].copy())
                        for key in self.keys)
                    info["TimeLimit.truncated"] = bool(truncs[agent] and not terms[agent])
                infos[k] = info
            if ended:
                fresh, _ = env.reset()
                self._store(i, fresh)
        return self._copy_obs(), rewards, dones, infos

    def action_masks(self) -> np.ndarray:
        return self._masks.copy()

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        slots = self._indices(indices)
        if method_name == "action_masks":
            return [self._masks[k].copy() for k in slots]
        return [getattr(self.envs[k // len(self.agents)], method_name)(*method_args,
                                                                        **method_kwargs)
                for k in slots]

    def has_attr(self, attr_name: str) -> bool:
        return attr_name == "action_masks" or hasattr(self.envs[0], attr_name)

    def get_attr(self, attr_name: str, indices=None) -> List[Any]:
        return [getattr(self.envs[k // len(self.agents)], attr_name)
                for k in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for k in self._indices(indices):
            setattr(self.envs[k // len(self.agents)], attr_name, value)

    def env_is_wrapped(self, wrapper_class, indices=None) -> List[bool]:
        return [False for _ in self._indices(indices)]

    def seed(self, seed: Optional[int] = None) -> Sequence[None]:
        if seed is not None:
            self._seeds = [seed + i for i in range(len(self.envs))]
        return [None] * self.num_envs

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def _indices(self, indices) -> List[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)
