"""The papers' algorithms as baseline policies; ``baselines.make(name, env)``."""

from __future__ import annotations

from .dispatchers import MaxProbabilityPolicy, PlanOrderPolicy

BASELINES = {"ro": MaxProbabilityPolicy, "rp": PlanOrderPolicy}


def make(name: str, env, **kwargs):
    """A baseline policy bound to ``env`` (the unwrapped DispatchEnv)."""
    try:
        cls = BASELINES[name]
    except KeyError:
        raise ValueError(f"unknown baseline {name!r}; choose one of {sorted(BASELINES)}") from None
    return cls(env, **kwargs)


__all__ = ["BASELINES", "MaxProbabilityPolicy", "PlanOrderPolicy", "make"]
