"""Two floors for a benchmark that ranks dispatchers: ``random`` and ``greedy``.

Neither is in any of the papers. A dispatcher that does not beat them is not dispatching: they
read nothing but the env's action mask and its replanning triggers.

- :class:`RandomPolicy` (``random``): uniform over the valid dispatches (the plan nodes the
  mask allows) and WAIT (when valid); REPAIR when a replanning trigger is raised or nothing
  else is valid.
- :class:`GreedyPolicy` (``greedy``): the first dispatchable node in plan order (the lowest
  node index the mask allows), else WAIT, REPAIR when a trigger is raised or nothing else is
  valid.

Both REPAIR only when the mask allows it (with ``repair_when="needed"`` a trigger raised before
the last dispatch no longer does), so neither ever takes a masked-out action.
"""

from __future__ import annotations

import zlib
from typing import Optional

import numpy as np


class _Floor:
    """What both floors share: the env, the trigger rule and the valid actions."""

    name = ""

    def __init__(self, env, repair_on_trigger: bool = True):
        self.env = env
        self.repair_on_trigger = bool(repair_on_trigger)

    def reset(self) -> None:
        pass

    def _repair_now(self, mask: np.ndarray) -> bool:
        return self.repair_on_trigger and bool(self.env.executor.triggers) and bool(
            mask[self.env.REPAIR])

    def act(self, obs, info: dict) -> int:
        env = self.env
        mask = env.action_masks()
        if self._repair_now(mask):
            return env.REPAIR
        nodes = np.flatnonzero(mask[:env.WAIT])
        choice = self.choose(nodes, bool(mask[env.WAIT]))
        return env.REPAIR if choice is None else choice

    def choose(self, nodes: np.ndarray, wait: bool) -> Optional[int]:
        """The action among ``nodes`` (valid dispatches) and WAIT (when ``wait``); None: no
        choice (REPAIR, the only action left)."""
        raise NotImplementedError


class GreedyPolicy(_Floor):
    """``greedy``, a floor (not in any paper): the first dispatchable node in plan order.

    The lowest node index the mask allows (the plan graph numbers its nodes in the plan's
    order), else WAIT; REPAIR when a replanning trigger was raised since the plan was installed
    (``info["triggers"] > 0``; the policy reads the env's executor) and the mask allows it, or
    when nothing else is valid.

    Args:
        env: the DispatchEnv (a wrapped env is unwrapped by ``baselines.make``).
        repair_on_trigger: False: never REPAIR on a trigger, only when it is the sole valid
            action (a dispatcher that never asks for a repair).
    """

    name = "greedy"

    def choose(self, nodes: np.ndarray, wait: bool) -> Optional[int]:
        if len(nodes):
            return int(nodes[0])
        return self.env.WAIT if wait else None


class RandomPolicy(_Floor):
    """``random``, a floor (not in any paper): uniform over the valid dispatches and WAIT.

    REPAIR when a replanning trigger was raised since the plan was installed and the mask
    allows it, or when nothing else is valid.

    Its draws come from its own ``numpy.random.Generator``, never from the env's
    ``np_random`` (drawing from that would change the world's draws, and policies would no
    longer meet the same world for a seed). The generator is reseeded on the first
    :meth:`act` of each episode (a new executor: ``env.reset`` builds one) from
    ``(seed, env.np_random_seed, task name)``: gymnasium's ``np_random_seed`` is the seed
    of the env's last seeded ``reset`` (an env reset without a seed keeps it, so such
    episodes repeat the policy's draws, not the world's). An episode is thus a function of
    the env's reset seed, the task and ``seed`` alone.

    Args:
        env: the DispatchEnv.
        seed: mixed into every episode's seed (default 0), to vary the floor for one env seed.
        repair_on_trigger: as :class:`GreedyPolicy`'s.
    """

    name = "random"

    def __init__(self, env, seed: int = 0, repair_on_trigger: bool = True):
        super().__init__(env, repair_on_trigger)
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self._episode = None   # the executor the generator was last seeded for

    def reset(self) -> None:
        self._episode = None

    def act(self, obs, info: dict) -> int:
        executor = self.env.executor
        if executor is not self._episode:  # the first decision of an episode
            self._episode = executor   # held, so its id is never reused by a later one
            self.rng = np.random.default_rng(self.episode_seed())
        return super().act(obs, info)

    def episode_seed(self) -> np.random.SeedSequence:
        """The seed of the current episode's draws: ``(seed, env seed, task name)``."""
        env_seed = int(self.env.np_random_seed)
        env_seed = env_seed if env_seed >= 0 else (1 << 64) - env_seed  # SeedSequence: >= 0
        task = zlib.crc32(str(self.env.task_name).encode())
        return np.random.SeedSequence([self.seed & (1 << 64) - 1, env_seed, task])

    def choose(self, nodes: np.ndarray, wait: bool) -> Optional[int]:
        options = len(nodes) + int(wait)
        if not options:
            return None
        k = int(self.rng.integers(options))
        return int(nodes[k]) if k < len(nodes) else self.env.WAIT


__all__ = ["GreedyPolicy", "RandomPolicy"]
