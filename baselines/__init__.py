"""The papers' algorithms as baseline policies, and two floors (``random``, ``greedy``:
:mod:`baselines.floors`, in no paper).

``baselines.make(name, env)`` gives the policy bound to an env; ``baselines.spec(name)`` says
what the policy needs from the env it runs in (its repairer and env settings), so that the
evaluation runner builds the right env for each baseline and later baselines (other
repairers) plug in the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, Optional

from .dispatchers import MaxProbabilityPolicy, PlanOrderPolicy
from .floors import GreedyPolicy, RandomPolicy
from .macro_repair import clma, lpg_adapt, spma
from .repair_tree import tree_repair
from .replanner import (FreshReplanRepairer, SituatedReplanRepairer, replan_fresh,
                        replan_reuse, situated, situated_wait)
from .rollout import RolloutPolicy


@dataclass(frozen=True)
class BaselineSpec:
    """A baseline: its policy class, the repairer REPAIR should call (None: the env's default
    replanner; else ``repairer(planner=..., time_limit=...)`` makes one) and keyword
    arguments for the env it runs in."""

    name: str
    policy: Callable
    repairer: Optional[Callable] = None          # (planner=, time_limit=) -> Repairer
    env_kwargs: Dict[str, object] = field(default_factory=dict)
    description: str = ""


BASELINES: Dict[str, BaselineSpec] = {
    "ro": BaselineSpec("ro", MaxProbabilityPolicy,
                       description="paper 000: max-probability valid total order (re-ordering)"),
    "rp": BaselineSpec("rp", PlanOrderPolicy, replan_fresh,
                       description="paper 000: the plan with causal links, replanning from "
                                   "scratch on a trigger"),
    "rp_reuse": BaselineSpec(
        "rp_reuse", PlanOrderPolicy, replan_reuse,
        description="ours, not in the paper: RP with the env's default repairer, which "
                    "re-installs (or patches) the rest of the plan when it still solves the "
                    "task and calls the planner otherwise"),
    "random": BaselineSpec(
        "random", RandomPolicy,
        description="a floor, not in any paper: uniform over the valid dispatches and WAIT, "
                    "REPAIR on a trigger"),
    "greedy": BaselineSpec(
        "greedy", GreedyPolicy,
        description="a floor, not in any paper: the first dispatchable node in plan order, "
                    "else WAIT, REPAIR on a trigger"),
    "rollout": BaselineSpec(
        "rollout", RolloutPolicy,
        description="ours, not in any paper: per valid action, K simulated futures of a base "
                    "policy (greedy or RO) from env snapshots with common random numbers; the "
                    "best by success, then GAT, ties to the base's action"),
    "rp_situated": BaselineSpec(
        "rp_situated", PlanOrderPolicy, situated,
        description="paper 001 R: RP, replanning while actions execute (TILs, Figure 1)"),
    "rp_wait": BaselineSpec(
        "rp_wait", PlanOrderPolicy, situated_wait,
        description="paper 001 B: RP, planned while actions execute, started after they end"),
    "clma": BaselineSpec(
        "clma", PlanOrderPolicy, clma,
        description="paper 002: RP, repairing the remaining plan with causal-link macros"),
    "spma": BaselineSpec(
        "spma", PlanOrderPolicy, spma,
        description="paper 002: RP, repairing with prefix/suffix macros (K = 6)"),
    "lpg_adapt": BaselineSpec(
        "lpg_adapt", PlanOrderPolicy, lpg_adapt,
        description="paper 002's comparison: RP, repairing with LPG-td -input_plan"),
    "repair_tree": BaselineSpec(
        "repair_tree", PlanOrderPolicy, tree_repair,
        description="paper 003: RP, repairing from a time-bounded repairing structure "
                    "(regression tree), replanning when it holds no repair"),
}


def spec(name: str) -> BaselineSpec:
    try:
        return BASELINES[name]
    except KeyError:
        raise ValueError(f"unknown baseline {name!r}; choose one of {sorted(BASELINES)}") from None


def make(name: str, env, **kwargs):
    """A baseline policy bound to ``env``: a DispatchEnv, or one wrapped (``gym.make``); the
    policy reads the DispatchEnv itself (its executor, WAIT, REPAIR, action_masks).

    A baseline that brings its own repairer (``spec(name).repairer``: RP's fresh replanner,
    rp_reuse's default one, CLMA, SPMA, the repairing tree, the situated replanners) installs
    it on the env, with the env's planner and time limit, unless the env already has one of
    that name: ``make("clma", env)`` never runs RP with the env's default replanner instead,
    nor ``make("rp", env)`` with the reuse-first one."""
    base = getattr(env, "unwrapped", env)
    baseline = spec(name)
    if baseline.repairer is not None:
        install_repairer(baseline, base)
    return baseline.policy(base, **kwargs)


def install_repairer(baseline: BaselineSpec, env) -> None:
    """Puts ``baseline``'s repairer on the DispatchEnv ``env`` (and on its current episode)."""
    wanted = baseline.repairer(planner=env.planner, time_limit=env.plan_time_limit)
    if getattr(env.repairer, "name", None) == wanted.name:
        return
    env.repairer = wanted
    if env.executor is not None:
        env.executor.repairer = wanted


__all__ = ["BASELINES", "BaselineSpec", "FreshReplanRepairer", "GreedyPolicy",
           "MaxProbabilityPolicy", "PlanOrderPolicy", "RandomPolicy", "RolloutPolicy",
           "SituatedReplanRepairer", "install_repairer", "make", "replan_fresh", "replan_reuse",
           "spec"]
