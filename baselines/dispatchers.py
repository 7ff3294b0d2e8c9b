"""The two dispatchers of paper 000's evaluation, as policies over DispatchEnv.

- :class:`MaxProbabilityPolicy` (RO): after every event, the valid total orders of the
  adaptable POP from the current belief; dispatch the first node of the order with maximum Q
  (WAIT when it is an action end or cannot start yet); REPAIR only when no valid order exists
  (an executed time has violated the plan's temporal constraints, or the search finds none).
  A failed action's nodes are pending again, so RO retries it when that is the best order. Ties
  between orders of equal Q go to the order whose nodes come first by their expected times now
  (``Executor.tie_rank``). Orders are searched without skipping pending predecessors (the env's mask
  requires them done); nodes that are not needed are still left out, as the paper's switch_on
  example.
- :class:`PlanOrderPolicy` (RP): execute the partially-ordered plan with its causal links:
  dispatch a node once its plan predecessors are done and its planned time has come; REPAIR on
  any replanning trigger (an action failed, the next action's conditions are false, a temporal
  constraint is violated). The registry's ``rp`` runs it with paper 000's repairer, the planner
  from scratch (:class:`baselines.replanner.FreshReplanRepairer`); ``rp_reuse`` (ours, not in
  the paper) with the env's default, which re-installs the rest of the plan first.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from planexec_env.plans.time_triggered import TIME_TOLERANCE
from planexec_env.plans import best_order
from planexec_env.plans.graph import END

TOLERANCE = TIME_TOLERANCE


class MaxProbabilityPolicy:
    """RO.

    Args:
        env: the DispatchEnv (a wrapped env is unwrapped by ``baselines.make``).
        max_expansions: caps one decision's search by the number of search nodes expanded
            (then it falls back to the plan order: deterministic, counted in ``capped``).
        max_seconds: a wall-clock safety net only; a decision that ends on it falls back
            too and is marked in the episode's ``info["clock_limited"]`` (not reproducible).
        threshold: VALIDNODES' threshold.
    """

    name = "ro"

    def __init__(self, env, max_expansions: Optional[int] = 20000,
                 max_seconds: Optional[float] = 60.0, threshold: float = 0.0):
        self.env = env
        self.max_expansions = max_expansions
        self.max_seconds = max_seconds
        self.threshold = threshold
        self.decisions = 0
        self.capped = 0

    def reset(self) -> None:
        self.decisions = self.capped = 0

    def act(self, obs, info: dict) -> int:
        env = self.env
        ex = env.executor  # the state comes from the env, not from info
        # an executed time that broke the plan's constraints leaves no order to follow (a
        # failed action is not a reason by itself: its nodes are pending again, and an order
        # that retries it may still be the best)
        if not ex.stn.consistent:
            return env.REPAIR
        self.decisions += 1
        # skip=False: DispatchEnv's mask lets a node start only after its predecessors, so
        # orders that skip a pending predecessor could not be followed
        best = best_order(ex.order_problem, ex.order_state(), threshold=self.threshold,
                          max_expansions=self.max_expansions, max_seconds=self.max_seconds,
                          skip=False, tie_rank=ex.tie_rank())
        if best.order is None:
            if not best.complete:
                self.capped += 1
                if self.max_expansions is None or best.expanded < self.max_expansions:
                    ex.metrics.clock_limited += 1  # the safety net, not the effort bound
                return PlanOrderPolicy.next_plan_action(env, ex)
            return env.REPAIR
        first = best.first
        if first is None:  # the goal holds: let executing actions end
            return env.WAIT
        if ex.graph.kinds[first] == END:
            return env.WAIT
        mask = env.action_masks()
        return first if first < env.WAIT and mask[first] else env.WAIT


class PlanOrderPolicy:
    """RP: the plan as the planner meant it, REPAIR on every trigger (what REPAIR does is the
    env's repairer: ``baselines.make("rp", env)`` installs the fresh replanner)."""

    name = "rp"

    def __init__(self, env):
        self.env = env

    def reset(self) -> None:
        pass

    def act(self, obs, info: dict) -> int:
        ex = self.env.executor  # the state comes from the env, not from info
        if ex.triggers:  # a replanning trigger since the plan was installed
            return self.env.REPAIR
        return self.next_plan_action(self.env, ex)

    @staticmethod
    def next_plan_action(env, ex) -> int:
        """The first node the plan (causal links included) says is due now, else WAIT."""
        mask = env.action_masks()
        now = ex.relative_now()
        due = ex.due_vector(plan=True)
        earliest = -ex.plan_stn.d[:, 0]
        for node in np.flatnonzero(due & (earliest <= now + TOLERANCE)):
            if node < env.WAIT and mask[node]:
                return int(node)
        return env.WAIT
