"""DispatchParallelEnv for Ray RLlib (optional extra ``planexec[rllib]``).

RLlib's action-masking RL modules (``ActionMaskingTorchRLModule`` in RLlib's examples) read
each agent's observation as ``{"observations": Box, "action_mask": Box}``.
:class:`RLlibObservations` is a PettingZoo ParallelEnv wrapper that serves exactly that: the
agent's Dict observation flattened to one float32 vector (``gymnasium.spaces.flatten``, a
fixed order) and the mask as int8 0/1 (as PettingZoo's tests sample it). It needs no Ray;
:func:`rllib_env` wraps it in RLlib's ``ParallelPettingZooEnv`` and :func:`register` makes it a
named RLlib env::

    from planexec_env.envs.rllib import register
    register()                                  # "planexec/Delivery-v0"
    config = PPOConfig().environment("planexec/Delivery-v0", env_config={"task": "delivery_00"})

``env_config`` holds the keyword arguments of :func:`planexec_env.envs.parallel.parallel_env`
(or DispatchParallelEnv's, with ``tasks``). The name is the env's gymnasium and PettingZoo
id (RLlib looks a registered name up before anything else, so the slash is fine there);
``"planexec_delivery"``, its earlier name, still works with a DeprecationWarning.
"""

from __future__ import annotations

import warnings
from typing import Dict, cast

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import DELIVERY_ID
from .parallel import DispatchParallelEnv, parallel_env

ENV_NAME = DELIVERY_ID
"""The RLlib env name :func:`register` uses: ``planexec/Delivery-v0``."""
DEPRECATED_ENV_NAME = "planexec_delivery"


class RLlibObservations(ParallelEnv):
    """A DispatchParallelEnv whose observations RLlib's masking modules read.

    ## Observation Space
    Per agent ``Dict(observations=Box(-inf, inf, (k,), float32), action_mask=Box(0, 1, (n,),
    int8))``: ``observations`` is the agent's ``observation`` Dict of the wrapped env
    flattened; ``action_mask`` its ``action_mask`` (1 = allowed).

    ## Action Space, Rewards, Episode End
    Those of the wrapped env (unmasked actions are no-ops with a penalty there).
    ``metadata`` (its ``name`` included) is the wrapped env's.

    ## Arguments
    env: a :class:`~planexec_env.envs.parallel.DispatchParallelEnv` (``observation_mode="dict"``;
    with "flat" its observation is already the flat vector, and the mask is in ``info``).
    """

    def __init__(self, env) -> None:
        if getattr(env, "observation_mode", "dict") != "dict":
            raise ValueError("RLlibObservations wraps a DispatchParallelEnv with "
                             "observation_mode='dict' (it flattens the observation itself)")
        self.env = env
        self.metadata = dict(env.metadata)
        self.possible_agents = list(env.possible_agents)
        self.render_mode = getattr(env, "render_mode", None)
        self._spaces: Dict[str, spaces.Dict] = {}
        for agent in self.possible_agents:
            inner = env.observation_space(agent)
            flat = spaces.flatten_space(inner["observation"])
            n = inner["action_mask"].shape[0]
            self._spaces[agent] = spaces.Dict({
                "observations": spaces.Box(-np.inf, np.inf, flat.shape, np.float32),
                "action_mask": spaces.Box(0, 1, (n,), np.int8)})

    @property
    def agents(self):
        return self.env.agents

    def observation_space(self, agent: str) -> spaces.Space:
        return self._spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.env.action_space(agent)

    def _convert(self, agent: str, obs: dict) -> dict:
        inner = self.env.observation_space(agent)["observation"]
        # flatten's stub returns the union over every kind of space; a Box or Dict's is an array
        flat = cast(np.ndarray, spaces.flatten(inner, obs["observation"]))
        return {"observations": flat.astype(np.float32),
                "action_mask": np.asarray(obs["action_mask"], dtype=np.int8)}

    def reset(self, seed=None, options=None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return {a: self._convert(a, o) for a, o in obs.items()}, infos

    def step(self, actions):
        obs, rewards, terminations, truncations, infos = self.env.step(actions)
        return ({a: self._convert(a, o) for a, o in obs.items()}, rewards, terminations,
                truncations, infos)

    def state(self) -> np.ndarray:
        return self.env.state()

    def render(self):
        return self.env.render()

    def close(self):
        self.env.close()


def rllib_observations(**kwargs) -> RLlibObservations:
    """``parallel_env(**kwargs)`` (or ``DispatchParallelEnv(**kwargs)`` when ``tasks`` is
    given) with RLlib's observation layout (no Ray needed)."""
    env = DispatchParallelEnv(**kwargs) if "tasks" in kwargs else parallel_env(**kwargs)
    return RLlibObservations(env)


def rllib_env(env_config: dict):
    """The RLlib MultiAgentEnv: ``ParallelPettingZooEnv`` over :func:`rllib_observations`."""
    try:  # Ray is optional (planexec[rllib]) and loads only here and in register()
        from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    except ImportError:
        raise RuntimeError("the RLlib adapter needs Ray RLlib: pip install 'planexec[rllib]'"
                           ) from None
    return ParallelPettingZooEnv(rllib_observations(**dict(env_config)))


def _deprecated_rllib_env(env_config: dict):
    warnings.warn(f"the RLlib env name {DEPRECATED_ENV_NAME!r} is deprecated: use "
                  f"{ENV_NAME!r}", DeprecationWarning, stacklevel=2)
    return rllib_env(env_config)


def register(name: str = ENV_NAME) -> str:
    """Registers :func:`rllib_env` with Ray Tune under ``name`` (by default also under the
    deprecated ``"planexec_delivery"``, which warns); returns the name."""
    from ray.tune.registry import register_env

    register_env(name, rllib_env)
    if name == ENV_NAME:
        register_env(DEPRECATED_ENV_NAME, _deprecated_rllib_env)
    return name
