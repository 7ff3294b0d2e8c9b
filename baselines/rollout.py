"""``rollout``: a rollout dispatcher (Bertsekas' rollout algorithm over a base policy).

Not in any of the papers. At each decision it tries every valid action (the dispatchable
nodes, WAIT, and REPAIR where its ``repair`` rule offers it) from a snapshot of the env
(:meth:`~planexec_env.envs.dispatch.DispatchEnv.snapshot`): for each, K simulated futures,
the action and then the base policy (by default greedy that asks for a REPAIR only when
nothing else is valid; RO with a small search bound, or the greedy floor) to the end of the
episode or for H steps, stepped with :meth:`~planexec_env.envs.dispatch.DispatchEnv.advance`
(no observations). Every candidate meets the same K futures (common random numbers: the
env's generator is reseeded with the same K seeds), and each future redraws what the agent
cannot know (when and whether the running actions end or fail, the facts it does not observe,
the next exogenous event: :meth:`~planexec_env.envs.dispatch.DispatchEnv.reseed`), so the
simulations never read the true world's future; with ``keyed`` (the default) each action
start's duration and failure come from a generator keyed by the future, the action and its
starts so far, and each exogenous event from a Poisson process of its own, so that an action
lasts as long and a machine switches alike under every candidate
(:meth:`~planexec_env.sim.world.World.key_draws`). The best candidate by
success rate, then mean GAT of the successful futures, then the goal facts achieved, is
dispatched; ties go to the base policy's own action, so that the rollout deviates from its
base only for a strictly better estimate. Its effort is bounded by rollouts and steps
(K x candidates x H), never by the clock; after the search the env is restored exactly, so
the episode goes on as if nothing was simulated. Simulated REPAIRs stay on the repair
planner's first effort level (:func:`simulation_repairer`).

Defaults, by measurement on the hard tier's five-robot tasks (docs/benchmarks.md): K=4 futures
to the episode's end with the lazy greedy base, REPAIR weighed when a trigger was raised since
the last dispatch: decisions of p95 about 220 ms; RO as the base costs 2-8 ms per simulated
step and cannot fit that budget.
"""

from __future__ import annotations

import copy
import math
import zlib
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from planexec_env.plans.time_triggered import TIME_TOLERANCE

from .dispatchers import MaxProbabilityPolicy
from .floors import GreedyPolicy

#: the base policies the rollout can simulate: state-determined (no draws of their own), so
#: that the candidates' futures differ only by the candidate. ``greedy_lazy`` is greedy that
#: asks for a REPAIR only when nothing else is valid (no planner call on every trigger)
BASES = ("ro", "greedy", "greedy_lazy")
#: when REPAIR is a candidate (besides when the base policy chooses it): ``"recent"`` when a
#: replanning trigger was raised since the last dispatch (a proactive repair the base would
#: not ask for, weighed once per trigger: simulated repairs cost planner calls), ``"trigger"``
#: while any trigger raised since the plan was installed stands, ``"always"`` whenever the
#: mask allows it, ``"never"``
REPAIR_RULES = ("recent", "trigger", "always", "never")
CRITERIA = ("gat", "return")


class FirstLevel:
    """A planner's first effort level alone: a simulated REPAIR does not climb the repair
    planner's effort ladder (levels 4 and 16 times larger, for a real REPAIR whose first
    level finds nothing), and its level-0 answers are the real repairer's (the same plan
    cache entries, keyed by level 0's settings)."""

    levels = 1

    def __init__(self, planner):
        self.planner = planner

    def __getattr__(self, name):
        return getattr(self.planner, name)

    def solve_pddl(self, domain_text, problem_text, time_limit, epsilon=None, **kwargs):
        return self.planner.solve_level(0, domain_text, problem_text, time_limit, epsilon,
                                        **kwargs)


def simulation_repairer(repairer):
    """``repairer`` for simulated futures: a shallow copy whose planner stops at its first
    effort level (:class:`FirstLevel`; the cache is shared), or ``repairer`` itself when its
    planner has no ladder."""
    planner = getattr(repairer, "planner", None)
    if int(getattr(planner, "levels", 1)) <= 1 or not callable(getattr(planner, "solve_level",
                                                                        None)):
        return repairer
    quick = copy.copy(repairer)
    quick.planner = FirstLevel(planner)
    return quick


#: what the base policies get as ``info``: they read the env's executor, not info, and in a
#: simulated future (``advance``) no info is built
_NO_INFO: dict = {}


@dataclass(frozen=True)
class Estimate:
    """One candidate's K futures: how many reached the goal, the mean GAT of those that did
    (inf if none), the mean number of goal facts holding at their end, the mean return, and
    how many ended (the others reached the horizon)."""

    action: int
    successes: int
    gat: float
    goals: float
    ret: float
    ended: int

    def beats(self, other: "Estimate", criterion: str = "gat") -> bool:
        """Strictly better than ``other``. ``criterion="gat"``: more successes; then a mean
        GAT lower by more than the time tolerance; then more goal facts achieved (progress,
        for futures that failed or reached the horizon). ``"return"``: more successes, then
        a higher mean return. Anything else is a tie (the incumbent stays): the return of a
        failed future is no measure of progress, as one that fails sooner pays less time."""
        if self.successes != other.successes:
            return self.successes > other.successes
        if criterion == "return":
            return self.ret > other.ret + 1e-9
        if self.successes and abs(self.gat - other.gat) > TIME_TOLERANCE:
            return self.gat < other.gat
        return self.goals > other.goals + 1e-9


class RolloutPolicy:
    """``rollout`` (not in any paper): one-step lookahead with K simulated futures of a base
    policy per valid action, from env snapshots.

    Args:
        env: the DispatchEnv (a wrapped env is unwrapped by ``baselines.make``).
        rollouts: K, the simulated futures per candidate action.
        horizon: H, the steps simulated per future (the candidate's included); None: to the
            episode's end; 0: no simulation (the base policy's action).
        base: the base policy (:data:`BASES`): ``"ro"``, ``"greedy"`` or ``"greedy_lazy"``.
        base_expansions: RO's search bound (expansions) as a base policy; its wall-clock net
            is off in the simulations, so they are a function of the state and the seed.
        repair: when REPAIR is a candidate (:data:`REPAIR_RULES`).
        criterion: ``"gat"``: success rate, then mean GAT, then goal facts achieved
            (:meth:`Estimate.beats`); ``"return"``: success rate, then mean return.
        clairvoyant: True: the futures keep the true world's draws already made (the running
            actions' ends and failures, the facts the agent does not observe): an oracle, for
            comparison only.
        keyed: each action start's duration and failure drawn from a generator keyed by the
            future's seed, the action and its starts so far, so that in one future an action
            lasts as long and fails alike under every candidate (False: the futures share
            the generator's sequence only, which different candidates consume differently).
        seed: mixed into the futures' seeds, which are a function of ``(seed, the env's reset
            seed, the task, the step)``: the decisions are deterministic by seed.

    After each decision ``last`` holds the base policy's action and the candidates'
    :class:`Estimate` objects; ``simulated_steps``, ``simulated_repairs`` and
    ``simulated_repair_seconds`` (the repairer's wall-clock time: for reports, no decision
    reads it) count the episode's simulations.
    """

    name = "rollout"

    def __init__(self, env, rollouts: int = 4, horizon: Optional[int] = None,
                 base: str = "greedy_lazy", base_expansions: int = 200, repair: str = "recent",
                 criterion: str = "gat", clairvoyant: bool = False, keyed: bool = True,
                 seed: int = 0):
        if base not in BASES:
            raise ValueError(f"rollout: base must be one of {BASES}, got {base!r}")
        if repair not in REPAIR_RULES:
            raise ValueError(f"rollout: repair must be one of {REPAIR_RULES}, got {repair!r}")
        if criterion not in CRITERIA:
            raise ValueError(f"rollout: criterion must be one of {CRITERIA}, got {criterion!r}")
        if not isinstance(rollouts, int) or rollouts < 1:
            raise ValueError(f"rollout: rollouts must be an integer >= 1, got {rollouts!r}")
        if horizon is not None and (not isinstance(horizon, int) or horizon < 0):
            raise ValueError(f"rollout: horizon must be an integer >= 0 or None, got "
                             f"{horizon!r}")
        self.env = env
        self.rollouts = rollouts
        self.horizon = horizon
        self.base_name = base
        self.base_expansions = int(base_expansions)
        self.repair = repair
        self.criterion = criterion
        self.clairvoyant = bool(clairvoyant)
        self.keyed = bool(keyed)
        self.seed = int(seed)
        self.base = self._make_base()       # the base's action in the real state
        self._simulator = self._make_base()  # the base inside the simulations
        self.last: Tuple[int, List[Estimate]] = (-1, [])
        self.simulated_steps = self.simulated_repairs = self.decisions = 0
        self.simulated_repair_seconds = 0.0
        self._repairers: Tuple[object, object] = (None, None)  # (real, for simulations)

    def _make_base(self):
        if self.base_name == "ro":
            return MaxProbabilityPolicy(self.env, max_expansions=self.base_expansions,
                                        max_seconds=None)
        return GreedyPolicy(self.env, repair_on_trigger=self.base_name == "greedy")

    def reset(self) -> None:
        self.base.reset()
        self._simulator.reset()
        self.last = (-1, [])
        self.simulated_steps = self.simulated_repairs = self.decisions = 0
        self.simulated_repair_seconds = 0.0

    def candidates(self, base_action: int) -> List[int]:
        """The actions to simulate, the base policy's first: the dispatchable nodes, WAIT
        when valid, REPAIR when valid and the ``repair`` rule offers it."""
        env = self.env
        mask = env.current_mask()
        out = [base_action]
        for node in np.flatnonzero(mask[:env.WAIT]):
            if node != base_action:
                out.append(int(node))
        if mask[env.WAIT] and base_action != env.WAIT:
            out.append(env.WAIT)
        ex = env.executor
        offer = self.repair == "always" or (self.repair == "trigger" and bool(ex.triggers)) \
            or (self.repair == "recent" and ex.has_recent_triggers)
        if mask[env.REPAIR] and offer and base_action != env.REPAIR:
            out.append(env.REPAIR)
        return out

    def future_seeds(self) -> List[np.random.SeedSequence]:
        """The K futures' seeds of this decision: ``(seed, env seed, task, step, k)``."""
        env = self.env
        env_seed = env.np_random_seed
        env_seed = env_seed if env_seed >= 0 else (1 << 64) + env_seed
        task = zlib.crc32(str(getattr(env, "task_name", "")).encode())
        root = np.random.SeedSequence([self.seed & (1 << 64) - 1, env_seed, task,
                                       env.step_count])
        return root.spawn(self.rollouts)

    def act(self, obs=None, info=None) -> int:
        env = self.env
        base_action = int(self.base.act(obs, _NO_INFO))
        candidates = self.candidates(base_action)
        self.decisions += 1
        if len(candidates) == 1 or self.horizon == 0:
            self.last = (base_action, [])
            return base_action
        snap = env.snapshot()
        clock_limited = env.executor.metrics.clock_limited
        repairer = env.executor.repairer
        if self._repairers[0] is not repairer:
            self._repairers = (repairer, simulation_repairer(repairer))
        quick = self._repairers[1]
        seeds = self.future_seeds()
        estimates: List[Estimate] = []
        limited = False
        for action in candidates:
            successes, gats, goals, returns, ended = 0, [], [], [], 0
            for seed in seeds:
                env.restore(snap)   # the real repairer comes back with the snapshot
                env.executor.repairer = quick
                env.reseed(seed, hidden=not self.clairvoyant, keyed=self.keyed)
                success, gat, achieved, ret, over = self._simulate(action)
                limited |= env.executor.metrics.clock_limited > clock_limited
                successes += success
                ended += over
                goals.append(achieved)
                returns.append(ret)
                if success:
                    gats.append(gat)
            estimates.append(Estimate(action, successes,
                                      float(np.mean(gats)) if gats else math.inf,
                                      float(np.mean(goals)), float(np.mean(returns)), ended))
        env.restore(snap)
        if limited:  # a simulated planner call met its wall-clock net: not reproducible
            env.executor.metrics.clock_limited += 1
        best = estimates[0]  # the base policy's action: it keeps ties
        for estimate in estimates[1:]:
            if estimate.beats(best, self.criterion):
                best = estimate
        self.last = (base_action, estimates)
        return best.action

    def _simulate(self, action: int) -> Tuple[bool, float, int, float, bool]:
        """One future: ``action`` then the base policy, to the end or the horizon; (reached
        the goal, GAT, goal facts holding at its end, return, ended)."""
        env = self.env
        metrics = env.executor.metrics  # the restored copy: this future's own
        replans, seconds = metrics.replans, metrics.repair_time
        reward, terminated, truncated = env.advance(action, strong_proof=False)
        total, steps = reward, 1
        simulator = self._simulator
        horizon = self.horizon
        while not (terminated or truncated) and (horizon is None or steps < horizon):
            reward, terminated, truncated = env.advance(simulator.act(None, _NO_INFO),
                                                        strong_proof=False)
            total += reward
            steps += 1
        self.simulated_steps += steps
        ex = env.executor
        self.simulated_repairs += ex.metrics.replans - replans
        self.simulated_repair_seconds += ex.metrics.repair_time - seconds
        gat = ex.metrics.goal_time
        goals = (ex.world.props & env.task.goal_pos_bits).bit_count()
        return bool(ex.done), (math.inf if gat is None else float(gat)), goals, float(total), \
            bool(terminated or truncated)


__all__ = ["BASES", "CRITERIA", "Estimate", "REPAIR_RULES", "RolloutPolicy"]
