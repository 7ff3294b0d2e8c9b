"""The action mask of a VecEnv's ``info`` for sb3-contrib's MaskablePPO.

MaskablePPO asks its VecEnv for ``env_method("action_masks")``. PettingZoo's shared-policy
route to Stable-Baselines3 (SuperSuit's ``pettingzoo_env_to_vec_env_v1`` and
``concat_vec_envs_v1(..., base_class="stable_baselines3")``, as in PettingZoo's SB3
tutorials) makes a VecEnv with one slot per agent whose ``env_method`` reaches no env, so
the mask has to come from what the VecEnv returns: each agent's ``info["action_mask"]``
(:class:`~planexec_env.envs.parallel.DispatchParallelEnv` puts it there with
``observation_mode="flat"``, the mode SuperSuit's wrappers need; in "dict" mode the mask is
in the observation only). :class:`VecActionMasks` keeps the masks of the last
``reset``/``step`` and serves them::

    import supersuit as ss
    from sb3_contrib import MaskablePPO
    from planexec_env.envs.parallel import parallel_env
    from planexec_env.envs.sb3 import VecActionMasks

    env = parallel_env(task="delivery_00", observation_mode="flat")   # Box per agent
    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 2,
                                base_class="stable_baselines3")
    model = MaskablePPO("MlpPolicy", VecActionMasks(vec), n_steps=64, seed=0)

It also makes ``seed`` work there: SuperSuit's SB3 wrapper forwards ``seed()`` to a
Gymnasium vector env that has no such method (an ``AttributeError`` as soon as an SB3
algorithm gets ``seed=``); :class:`VecActionMasks` keeps the seed and passes it to the next
``reset``, which seeds env ``i`` with ``seed + i``.

When an episode ends, SuperSuit's vector env resets it at once and the step's ``info`` holds
the new episode's entries, its mask among them: the mask served is always that of the
observation the VecEnv returned.
"""

from __future__ import annotations

from typing import Any, List, Optional, Sequence

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

MASK_KEY = "action_mask"


class VecActionMasks(VecEnvWrapper):
    """A VecEnv wrapper whose ``action_masks()`` (and ``env_method("action_masks")``, which
    MaskablePPO calls) are the ``info["action_mask"]`` of the last ``reset`` or ``step``.

    ## Arguments
    venv: an SB3 VecEnv whose every ``info`` (``reset_infos`` after ``reset``) holds an
    ``action_mask`` array over the action space; SuperSuit's
    ``concat_vec_envs_v1(..., base_class="stable_baselines3")`` of a planexec parallel env
    (see the module's example).
    """

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self._masks: Optional[np.ndarray] = None
        self._pending_seed: Optional[int] = None

    def _store(self, infos: Sequence[dict]) -> None:
        try:
            self._masks = np.stack([np.asarray(info[MASK_KEY], dtype=bool) for info in infos])
        except KeyError:
            raise KeyError(f"VecActionMasks: an info has no {MASK_KEY!r} entry") from None

    def seed(self, seed: Optional[int] = None) -> Sequence[None]:
        """Keeps ``seed`` for the next :meth:`reset` (env ``i`` gets ``seed + i``)."""
        self._pending_seed = seed
        return [None] * self.num_envs

    def reset(self):
        seed, self._pending_seed = self._pending_seed, None
        inner = getattr(self.venv, "venv", None)
        if seed is not None and inner is not None and not isinstance(inner, VecEnv) \
                and hasattr(self.venv, "reset_infos"):
            # SuperSuit's SB3 wrapper over a Gymnasium vector env: seed that env's reset
            obs, infos = inner.reset(seed=seed)
            self.venv.reset_infos = list(infos)
        else:
            if seed is not None:
                self.venv.seed(seed)
            obs = self.venv.reset()
        self._store(self.venv.reset_infos)
        return obs

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._store(infos)
        return obs, rewards, dones, infos

    def action_masks(self) -> np.ndarray:
        """Bool ``(num_envs, n_actions)``: the masks of the observations last returned."""
        if self._masks is None:
            raise RuntimeError("VecActionMasks.action_masks() before reset()")
        return self._masks.copy()

    def env_method(self, method_name: str, *method_args, indices=None,
                   **method_kwargs) -> List[Any]:
        if method_name == "action_masks":
            masks = self.action_masks()
            return [masks[i] for i in self._get_indices(indices)]
        return self.venv.env_method(method_name, *method_args, indices=indices,
                                    **method_kwargs)

    def has_attr(self, attr_name: str) -> bool:
        return attr_name == "action_masks" or self.venv.has_attr(attr_name)
