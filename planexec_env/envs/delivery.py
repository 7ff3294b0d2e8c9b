"""``planexec/Delivery-v0``: DispatchEnv over the Robot Delivery domain (its paper suite or
its generator), and the resolution of those arguments into DispatchEnv's."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Optional, Sequence, Union

from ..domains.delivery import DOMAIN_FILE, generate, resolve_stochastic
from ..domains.delivery.suite import load_suite
from .dispatch import DispatchEnv


def delivery_kwargs(suite: Optional[str] = "paper",
                    task: Union[None, str, Sequence[str]] = None,
                    generator: Optional[dict] = None, stochastic="default", **kwargs) -> dict:
    """DispatchEnv arguments for the Robot Delivery domain (see :class:`DeliveryEnv`)."""
    stochastic = resolve_stochastic(stochastic)
    tasks = None
    gen = None
    if generator is not None:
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


class DeliveryEnv(DispatchEnv):
    """``planexec/Delivery-v0``: :class:`DispatchEnv` with the Robot Delivery domain, its
    suite and its stochastic model filled in.

    ## Arguments
    suite: the shipped suite (``"paper"``, 39 tasks); task: one task of the suite by name,
    or a list of names (only those are compiled and planned); generator: a dict of
    ``generate()``'s parameters instead of the suite (``{"machines": 3, "locations": 5,
    ...}``: each reset makes a new problem); stochastic: ``"default"`` (the domain's
    ``stochastic.toml``), a path, a StochasticModel, or None (deterministic); everything
    else: :class:`DispatchEnv`'s keyword arguments.
    """

    def __init__(self, suite: Optional[str] = "paper",
                 task: Union[None, str, Sequence[str]] = None,
                 generator: Optional[dict] = None, stochastic="default", **kwargs):
        super().__init__(**delivery_kwargs(suite, task, generator, stochastic, **kwargs))
