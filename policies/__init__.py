"""What the evaluation runner calls on a policy: ``reset()`` before each episode and
``act(obs, info) -> action`` each step, acting only through ``env.step``.

Scripted baselines read the env they are bound to (its executor: plan graph, belief, world;
``env.symbolic()`` is the same as a view), never ``info``, so they work with the default
``symbolic_info=False``; learned policies read ``obs``. A policy that serves every agent of a
:class:`DispatchParallelEnv` at once (a parameter-shared multi-agent model) is a
:class:`ParallelPolicy`. A policy loaded from a file
(:func:`load`) is a :class:`LoadedPolicy`: it says which env it needs and is bound to one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, Protocol, runtime_checkable

from .learned import load as _load


@runtime_checkable
class Policy(Protocol):
    """A dispatcher over a DispatchEnv (``baselines.make(name, env)`` returns one)."""

    name: str

    def reset(self) -> None: ...

    def act(self, obs: Any, info: dict) -> int: ...


@runtime_checkable
class ParallelPolicy(Protocol):
    """A dispatcher for all agents of a DispatchParallelEnv; ``multi_agent`` is True."""

    multi_agent: bool

    def reset(self) -> None: ...

    def act_parallel(self, observations: Dict[str, Any]) -> Dict[str, int]: ...


@runtime_checkable
class LoadedPolicy(Protocol):
    """A policy from a file: ``env_kwargs`` are the env settings it was trained with (build the
    env it runs in with them), ``multi_agent`` whether it needs the parallel env, and
    ``bind(env)`` returns it bound to that env (a :class:`Policy`)."""

    env_kwargs: Dict[str, Any]
    multi_agent: bool

    def bind(self, env) -> Policy: ...


def load(path):
    """A learned policy from a run folder or model file (see :mod:`policies.learned`)."""
    return _load(path)


#: The shipped pretrained dispatcher (``planexec eval --policies learned``): a run folder;
#: the shared multi-agent policy (it runs in the PettingZoo env)
PRETRAINED = Path(__file__).parent / "pretrained" / "graph"
#: The shipped single-agent version of its recipe (``--policies learned_single``)
PRETRAINED_SINGLE = Path(__file__).parent / "pretrained" / "graph_single"
#: The shipped models by their policy names in ``planexec eval``
SHIPPED = {"learned": PRETRAINED, "learned_single": PRETRAINED_SINGLE}


def __getattr__(name: str):
    if name == "PlanGraphPolicy":  # imported on first use: it needs torch and SB3
        from .graph_policy import PlanGraphPolicy

        return PlanGraphPolicy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["LoadedPolicy", "ParallelPolicy", "PlanGraphPolicy", "Policy", "PRETRAINED",
           "PRETRAINED_SINGLE", "SHIPPED", "load"]
