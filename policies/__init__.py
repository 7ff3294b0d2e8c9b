"""The Policy protocol (DESIGN.md): ``act(obs, info) -> action``, acting only through env.step.

Scripted baselines read ``info["symbolic"]`` (plan graph, belief, executor); learned policies
read ``obs``.
"""

from __future__ import annotations

from typing import Any, Protocol


class Policy(Protocol):
    name: str

    def reset(self) -> None: ...

    def act(self, obs: Any, info: dict) -> int: ...


def load(path):
    """A learned policy from a run folder or model file (see :mod:`policies.learned`)."""
    from .learned import load as _load

    return _load(path)


__all__ = ["Policy", "load"]
