"""Plan repair with numeric macro actions (paper 002): SPMA and CLMA, and LPG-ADAPT.

The repair works on the sequential view of the task (a durative action is one
instantaneous action, :mod:`planexec_env.task.sequential`). The remaining plan ``pi_i`` (the
current plan's steps not started yet, in planned order) is cut into macros
(:mod:`planexec_env.task.macros`), the macros are written beside every ground action as
parameterless actions of a classical domain (:mod:`planexec_env.task.classical`), an
off-the-shelf planner solves it from the observed state, the macros are expanded back into
their actions, the expanded sequence is checked by simulation, and re-timed into a temporal
plan (:func:`planexec_env.plans.retiming.retime`). TILs are not part of the sequential view:
a deadline the repaired plan misses shows as a trigger during execution, as for any plan.

- SPMA: the prefixes and suffixes of ``pi_i`` (two or more actions: a one-action macro is the
  action itself), ``K/2`` of each with the smallest distance ``D(a, s_i, G')`` (paper 002:
  unmet propositional preconditions, goals the macro does not add, goals it deletes, plus the
  Euclidean distance of the state to each unmet linear numeric condition); K = 6.
- CLMA (Algorithm 2): splitting points where an action has an open precondition (false in
  the state the plan has reached by then, the earlier actions' effects applied whether or
  not they were applicable) or follows an action that threatens the goal (deletes a goal
  fact); one macro per fragment between consecutive points.

``plan_distance(pi, pi')`` is the paper's D: actions of ``pi`` not in ``pi'`` plus actions of
``pi'`` not in ``pi`` (as multisets).
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from planexec_env.sim.repair import PlannerRepairer, RepairRequest, RepairResult
from planexec_env.task.classical import classical_domain, classical_problem
from planexec_env.task.expressions import evaluate, holds
from planexec_env.task.macros import CONST, MacroAction, bind, build_macro, linear
from planexec_env.task.model import Task
from planexec_env.plans.retiming import retime
from planexec_env.task.sequential import reaches_goal, sequential_view
from planexec_env.task.writer import problem_text

K_DEFAULT = 6


def plan_distance(a: Sequence, b: Sequence) -> int:
    """Paper 002's D: actions of ``a`` not in ``b`` plus actions of ``b`` not in ``a``."""
    ca, cb = Counter(a), Counter(b)
    return sum((ca - cb).values()) + sum((cb - ca).values())


def _euclidean(condition, values) -> float:
    """Distance from the state's point to the hyperplane of a linear condition (0 when it
    holds or is not linear)."""
    if holds(condition, values):
        return 0.0
    _, left, right = condition
    lf, rf = linear(left), linear(right)
    if lf is None or rf is None:
        return 0.0
    coeffs = dict(lf)
    for k, v in rf.items():
        coeffs[k] = coeffs.get(k, 0.0) - v
    norm = math.sqrt(sum(v * v for k, v in coeffs.items() if k != CONST))
    gap = abs(evaluate(left, values) - evaluate(right, values))
    return gap / norm if norm > 0 else gap


def macro_distance(macro: MacroAction, task: Task, props: int, values) -> float:
    """SPMA's ``D(a, s_i, G')`` with the task's goal as ``G'``."""
    goal = task.goal_pos_bits
    missing = bin(macro.pre_pos & ~props).count("1")
    unsupported = bin(goal & ~macro.add).count("1")
    threatened = bin(goal & macro.delete).count("1")
    return missing + unsupported + threatened + sum(_euclidean(c, values)
                                                    for c in macro.num_pre)


def _bound(task: Task, steps: Sequence[int], values) -> Optional[MacroAction]:
    macro = build_macro(task, steps)
    return None if macro is None else bind(macro, (), values)


def spma_macros(task: Task, steps: Sequence[int], props: int, values,
                k: int = K_DEFAULT) -> List[MacroAction]:
    """SPMA: ``k/2`` prefixes and ``k/2`` suffixes of ``steps`` with the smallest D."""
    n = len(steps)
    chosen: Dict[tuple, MacroAction] = {}
    for spans in ([(0, j) for j in range(2, n + 1)], [(j, n) for j in range(0, n - 1)]):
        scored = []
        for s, e in spans:
            macro = _bound(task, steps[s:e], values)
            if macro is not None:
                scored.append((macro_distance(macro, task, props, values), -(e - s), s, macro))
        scored.sort(key=lambda t: t[:3])
        for _, _, _, macro in scored[:k // 2]:
            chosen.setdefault(macro.steps, macro)
    return list(chosen.values())


def splitting_points(task: Task, steps: Sequence[int], props: int, values) -> List[int]:
    """CLMA's splitting points (Algorithm 2, lines 3-5), sorted, with 0 and len(steps)."""
    view = sequential_view(task)
    points = {0, len(steps)}
    goal_pos, goal_neg = task.goal_pos_bits, task.goal_neg_bits
    values = np.array(values, dtype=float)
    for j, a in enumerate(steps):
        if not view[a].applicable(props, values):
            points.add(j)
        if j > 0:
            prev = view[steps[j - 1]]
            if prev.delete_bits & goal_pos or prev.add_bits & goal_neg:
                points.add(j)
        props, values = view[a].apply(props, values)
    return sorted(points)


def clma_macros(task: Task, steps: Sequence[int], props: int, values) -> List[MacroAction]:
    """CLMA: one macro per fragment between consecutive splitting points (two or more
    actions; infeasible fragments dropped)."""
    points = splitting_points(task, steps, props, values)
    out = []
    for s, e in zip(points, points[1:]):
        if e - s >= 2:
            macro = _bound(task, steps[s:e], values)
            if macro is not None:
                out.append(macro)
    return out


STRATEGIES: Dict[str, Callable] = {
    "clma": clma_macros,
    "spma": spma_macros,
    "none": lambda task, steps, props, values: [],
}


class MacroRepairer(PlannerRepairer):
    """Repairs the remaining plan with macro actions (module docstring).

    Args:
        strategy: ``"clma"``, ``"spma"`` or ``"none"`` (replanning from scratch in the same
            sequential encoding: the comparison system of paper 002).
        planner, time_limit, cache, epsilon, validate_plans: as
            :class:`~planexec_env.sim.repair.PlannerRepairer`.

    After each repair, ``last`` holds the macros offered, the expanded sequence and its
    distance D to the remaining plan.
    """

    needs_idle = True

    def __init__(self, strategy: str = "clma", planner="kairos", time_limit: float = 10.0,
                 cache=None, epsilon: float = 0.001, validate_plans=None):
        if strategy not in STRATEGIES:
            raise ValueError(f"unknown strategy {strategy!r}; choose one of {sorted(STRATEGIES)}")
        super().__init__(planner, time_limit, cache, epsilon, validate_plans)
        self.strategy = strategy
        self.name = strategy if strategy != "none" else "sequential_replan"
        self.last: Dict[str, object] = {}

    def repair(self, request: RepairRequest) -> RepairResult:
        if request.running:
            return RepairResult(None, "macro repair needs every action finished first")
        task = request.task
        steps = list(request.pending)
        macros = STRATEGIES[self.strategy](task, steps, request.props, request.values)
        domain = classical_domain(task, macros)
        problem = classical_problem(task, request.props, request.values)
        result = self.solve_raw(task, domain.text, problem)
        if isinstance(result, RepairResult):
            return result
        try:
            actions = domain.expand([s.action for s in result.plan.steps])
        except KeyError as e:
            return RepairResult(None, str(e).strip("'\""), result.time, result)
        if not reaches_goal(task, actions, request.props, request.values):
            return RepairResult(None, "the expanded plan does not reach the goal from the "
                                      "observed state", result.time, result)
        self.last = {"macros": macros, "actions": actions,
                     "distance": plan_distance(steps, actions),
                     "macros_used": sum(s.action.startswith("pe_macro") for s in
                                        result.plan.steps)}
        plan = retime(task, actions, self.epsilon, values=request.values)
        return self.map_plan(task, result, plan)


class LpgAdaptRepairer(PlannerRepairer):
    """LPG-ADAPT (Fox et al. 2006; paper 002's comparison system): LPG-td's ``-input_plan``
    repairs the remaining plan (re-timed from the observed state) on the temporal task, with
    the future TILs shifted. The problem goes without its metric: LPG-td 1.4 with
    ``-input_plan`` dies (SIGSEGV) on an expression metric such as ZenoTravel's
    ``(minimize (total-fuel-used))``.

    Args: as :class:`~planexec_env.sim.repair.PlannerRepairer`; ``planner`` must be LPG-td.
    """

    name = "lpg_adapt"
    needs_idle = True

    def __init__(self, planner="lpg", time_limit: float = 10.0, cache=None,
                 epsilon: float = 0.001, validate_plans=None):
        super().__init__(planner, time_limit, cache, epsilon, validate_plans)
        if not hasattr(self.planner, "adapt"):
            raise ValueError(f"LPG-ADAPT needs LPG-td, got planner {self.planner.name!r}")

    def repair(self, request: RepairRequest) -> RepairResult:
        if request.running:
            return RepairResult(None, "LPG-ADAPT needs every action finished first")
        task = request.task
        text = problem_text(task, request.props, request.values, tils=request.relative_tils(),
                            name=f"{task.name}_adapt", metric=False)
        old = retime(task, list(request.pending), self.epsilon, values=request.values)
        result = self.validated(self.planner.adapt(task.domain_pddl, text, old,
                                                   self.time_limit), task.domain_pddl, text)
        if not result.solved:
            return self.failure(result)
        return self.map_plan(task, result, result.plan)


def clma(planner="kairos", time_limit: float = 10.0, **kwargs) -> MacroRepairer:
    return MacroRepairer("clma", planner, time_limit, **kwargs)


def spma(planner="kairos", time_limit: float = 10.0, **kwargs) -> MacroRepairer:
    return MacroRepairer("spma", planner, time_limit, **kwargs)


def lpg_adapt(planner="lpg", time_limit: float = 10.0, **kwargs) -> LpgAdaptRepairer:
    # the eval runner passes its planner (Kairos by default): LPG-ADAPT is LPG-td's whatever
    # that is, so ``planner`` is ignored
    return LpgAdaptRepairer("lpg", time_limit, **kwargs)


__all__ = ["LpgAdaptRepairer", "MacroRepairer", "clma", "clma_macros", "lpg_adapt",
           "macro_distance", "plan_distance", "spma", "spma_macros", "splitting_points"]
