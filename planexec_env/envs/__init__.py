"""Gymnasium environments; registration of the ``planexec/...`` ids happens here only.

One name per env: ``planexec/Delivery-v0`` is the Robot Delivery env's gymnasium id, its
PettingZoo id and its RLlib env name (``planexec_Delivery-v0``, the same with an underscore,
as PettingZoo's ``metadata["name"]``: see :func:`pettingzoo_name`); ``planexec/Dispatch-v0``
is the any-domain env's gymnasium id.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence, Union

from gymnasium.envs.registration import register, registry

from .delivery import DeliveryEnv, delivery_kwargs
from .dispatch import DispatchEnv, PDDLDispatchEnv, RewardConfig, SymbolicView

DELIVERY_ID = "planexec/Delivery-v0"
"""The Robot Delivery env's one name: its gymnasium and PettingZoo id and RLlib env name."""
DISPATCH_ID = "planexec/Dispatch-v0"
"""The any-domain env's gymnasium id."""


def pettingzoo_name(env_id: str) -> str:
    """``metadata["name"]`` of the PettingZoo env registered as ``env_id``: the id with its
    namespace slash made an underscore (``planexec_Delivery-v0``).

    PettingZoo prints ``metadata["name"]`` as ``str(env)`` and uses it as a file name:
    ``pettingzoo.utils.save_observation`` saves into ``save_dir/str(env)``, and PettingZoo's
    SB3 tutorials save models as ``f"{env.metadata['name']}_{time}.zip"``; a slash there
    would make a sub-folder (or fail where the folder is missing). Everything else
    (gymnasium, PettingZoo's registry, RLlib) takes the id itself.
    """
    return env_id.replace("/", "_")


def make_delivery_env(suite: Optional[str] = "paper",
                      task: Union[None, str, Sequence[str]] = None,
                      generator: Optional[dict] = None, stochastic="default",
                      split: Optional[str] = None, **kwargs) -> DeliveryEnv:
    """The Robot Delivery env (``planexec/Delivery-v0`` without gymnasium's wrappers): the
    paper suite (all 39 tasks, or ``task=`` one of them or a list of their names: only those
    are compiled and planned), or the generator with its parameters
    (``generator={"machines": 3, "locations": 5, ...}``); ``suite="hard"`` with ``split``
    for the hard tier. See :class:`DeliveryEnv`."""
    return DeliveryEnv(suite, task, generator, stochastic, split, **kwargs)


def make_dispatch_env(domain: Union[str, Path], problem: Union[str, Path],
                      stochastic: Optional[str] = None, **kwargs) -> PDDLDispatchEnv:
    """Any PDDL2.1 domain and problem, with an optional stochastic model (TOML)
    (``planexec/Dispatch-v0`` without gymnasium's wrappers). See :class:`PDDLDispatchEnv`."""
    return PDDLDispatchEnv(domain, problem, stochastic, **kwargs)


def register_envs() -> None:
    """Registers ``planexec/Delivery-v0`` and ``planexec/Dispatch-v0`` with gymnasium
    (class entry points, gymnasium's passive env checker on) and ``planexec/Delivery-v0``
    with PettingZoo (parallel: the class; AEC: PettingZoo's conversion of it)."""
    if DELIVERY_ID not in registry:
        register(id=DELIVERY_ID, entry_point="planexec_env.envs.delivery:DeliveryEnv")
    if DISPATCH_ID not in registry:
        register(id=DISPATCH_ID, entry_point="planexec_env.envs.dispatch:PDDLDispatchEnv")
    try:  # PettingZoo's registry exists from 1.27 on
        from pettingzoo import aec_registry, parallel_registry
        from pettingzoo import register as pz_register
    except ImportError:
        return
    if DELIVERY_ID not in parallel_registry:
        pz_register("parallel", DELIVERY_ID,
                    entry_point="planexec_env.envs.parallel:DeliveryParallelEnv")
    if DELIVERY_ID not in aec_registry:
        pz_register("aec", DELIVERY_ID, entry_point="planexec_env.envs.parallel:env")


__all__ = ["DELIVERY_ID", "DISPATCH_ID", "DeliveryEnv", "DispatchEnv", "PDDLDispatchEnv",
           "RewardConfig", "SymbolicView", "delivery_kwargs", "make_delivery_env",
           "make_dispatch_env", "pettingzoo_name", "register_envs"]
