"""``planexec/Delivery-v0``: DispatchEnv over the Robot Delivery domain (its paper suite or
its generator), and the resolution of those arguments into DispatchEnv's."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Optional, Sequence, Union

from ..domains.delivery import DOMAIN_FILE, generate, resolve_stochastic
from ..domains.delivery.suite import load_suite
from .dispatch import DispatchEnv
from .summary import TaskSummary

#: ``initial_planner`` of the Robot Delivery env's default: a shipped suite's reference plans
REFERENCE = "reference"


def planner_of(initial_planner: str) -> str:
    """The planner that plans a task's initial plan under ``initial_planner``: for
    :data:`REFERENCE`, ``best`` (the tasks that ship no reference plan), else itself."""
    return "best" if initial_planner == REFERENCE else initial_planner


def delivery_kwargs(suite: Optional[str] = "paper",
                    task: Union[None, str, Sequence[str]] = None,
                    generator: Optional[dict] = None, stochastic="default",
                    split: Optional[str] = None, **kwargs) -> dict:
    """DispatchEnv arguments for the Robot Delivery domain (see :class:`DeliveryEnv`)."""
    stochastic = resolve_stochastic(stochastic, suite)
    tasks = None
    gen = None
    plans: dict = {}
    summaries: dict = {}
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
        entries = load_suite(suite, split)
        if task is not None:
            wanted = [task] if isinstance(task, str) else list(task)
            unknown = sorted(set(wanted) - {e.name for e in entries})
            if unknown:
                raise ValueError(f"no task {', '.join(map(repr, unknown))} in suite {suite!r}")
            entries = [e for e in entries if e.name in set(wanted)]
        tasks = [e.source() for e in entries]
        plans = {e.problem_file: e.plan_file for e in entries if e.plan_file}
        summaries = {e.problem_file: TaskSummary.from_json(e.summary) for e in entries
                     if e.plan_file and e.summary is not None}
    if kwargs.get("initial_planner", REFERENCE) == REFERENCE:
        # the suite's reference plans where it ships them, the "best" planner elsewhere
        kwargs["initial_planner"] = planner_of(REFERENCE)
        if "initial_plans" not in kwargs and not kwargs.get("dynamic") \
                and kwargs.get("owner_type", "robot") == "robot":
            # what the shipped summaries were recorded with: each task is compiled when a
            # reset first draws it
            kwargs.setdefault("task_summaries", summaries)
        kwargs.setdefault("initial_plans", plans)
    return dict(tasks=tasks, generator=gen, stochastic=stochastic, **kwargs)


class DeliveryEnv(DispatchEnv):
    """``planexec/Delivery-v0``: :class:`DispatchEnv` with the Robot Delivery domain, its
    suite and its stochastic model filled in.

    ## Arguments
    suite: a shipped suite (``"paper"``, 39 tasks; ``"hard"``, the hard tier) or a folder of
    problem files; split: the hard tier's ``"test"`` (default) or ``"train"`` split; the
    shipped suites' episodes start from their reference plans (the best plans known) while
    ``initial_planner`` is ``"reference"`` (the default; a planner's name plans them
    instead), and a shipped suite's task is compiled, and its reference plan checked, only
    when a reset first draws it (the suite records what sizes the spaces, ``summaries.json``);
    task: one task of the suite by name, or a list of names (only those are compiled and
    planned); generator: a dict of ``generate()``'s parameters instead of the suite
    (``{"machines": 3, "locations": 5, ...}``: each reset makes a new problem);
    stochastic: ``"default"`` (the suite's world: the hard tier's ``stochastic_hard.toml``,
    else the domain's ``stochastic.toml``), a path, a StochasticModel, or None
    (deterministic); everything else: :class:`DispatchEnv`'s keyword arguments.
    """

    def __init__(self, suite: Optional[str] = "paper",
                 task: Union[None, str, Sequence[str]] = None,
                 generator: Optional[dict] = None, stochastic="default",
                 split: Optional[str] = None, **kwargs):
        super().__init__(**delivery_kwargs(suite, task, generator, stochastic, split,
                                           **kwargs))
