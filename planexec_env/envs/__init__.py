"""Gymnasium environments; registration of the ``planexec/...`` ids happens here only."""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence, Union

from .dispatch import DispatchEnv, RewardConfig, SymbolicView


def make_delivery_env(suite: Optional[str] = "paper",
                      task: Union[None, str, Sequence[str]] = None,
                      generator: Optional[dict] = None, stochastic="default", **kwargs):
    """The Robot Delivery env: the paper suite (all 39 tasks, or ``task=`` one of them or a
    list of their names: only those are compiled and planned), or the generator with its
    parameters (``generator={"machines": 3, "locations": 5, ...}``)."""
    return DispatchEnv(**delivery_kwargs(suite, task, generator, stochastic, **kwargs))


def delivery_kwargs(suite: Optional[str] = "paper",
                    task: Union[None, str, Sequence[str]] = None,
                    generator: Optional[dict] = None, stochastic="default", **kwargs) -> dict:
    """DispatchEnv arguments for the Robot Delivery domain (see make_delivery_env)."""
    from ..domains.delivery import DOMAIN_FILE, generate, resolve_stochastic
    from ..domains.delivery.suite import load_suite

    stochastic = resolve_stochastic(stochastic)
    tasks = None
    gen = None
    if generator is not None:
        import tempfile

        folder = Path(tempfile.mkdtemp(prefix="planexec-generated-"))
        params = dict(generator)

        def gen(seed: int):
            problem = generate(seed, **params)
            path = folder / f"{problem.name}.pddl"
            if not path.exists():
                path.write_text(problem.to_pddl())
            return problem.name, str(DOMAIN_FILE), str(path)
    else:
        entries = load_suite(suite)
        if task is not None:
            wanted = [task] if isinstance(task, str) else list(task)
            unknown = sorted(set(wanted) - {e.name for e in entries})
            if unknown:
                raise ValueError(f"no task {', '.join(map(repr, unknown))} in suite {suite!r}")
            entries = [e for e in entries if e.name in set(wanted)]
        tasks = [(e.name, str(DOMAIN_FILE), e.problem_file) for e in entries]
    return dict(tasks=tasks, generator=gen, stochastic=stochastic, **kwargs)


def make_dispatch_env(domain: str, problem: str, stochastic: Optional[str] = None, **kwargs):
    """Any PDDL2.1 domain and problem, with an optional stochastic model (TOML)."""
    return DispatchEnv([(Path(problem).stem, str(domain), str(problem))],
                       stochastic=stochastic, **kwargs)


def register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    # gymnasium's passive env checker stays on (it checks the spaces and the first reset and
    # step); the entry points are factories: Delivery-v0 resolves the suite and its tasks
    if "planexec/Delivery-v0" not in registry:
        register(id="planexec/Delivery-v0", entry_point="planexec_env.envs:make_delivery_env")
    if "planexec/Dispatch-v0" not in registry:
        register(id="planexec/Dispatch-v0", entry_point="planexec_env.envs:make_dispatch_env")
    try:  # PettingZoo's registry exists from 1.27 on
        from pettingzoo import aec_registry, parallel_registry
        from pettingzoo import register as pz_register
    except ImportError:
        return
    if "planexec/Delivery-v0" not in parallel_registry:
        pz_register("parallel", "planexec/Delivery-v0",
                    entry_point="planexec_env.envs.parallel:parallel_env")
    if "planexec/Delivery-v0" not in aec_registry:
        pz_register("aec", "planexec/Delivery-v0", entry_point="planexec_env.envs.parallel:env")


__all__ = ["DispatchEnv", "RewardConfig", "SymbolicView", "delivery_kwargs",
           "make_delivery_env", "make_dispatch_env", "register_envs"]
