"""Bail-out actions (paper 001, "Replanning with Interruptible Actions"): ways to interrupt
an executing action, proposed by a generator with a lower-level model, with durations that
depend on when they start.

A :class:`BailoutGenerator` looks at one executing action and returns
:class:`BailoutOption` s: the facts that hold when the bail-out has ended, and its end time as
a function of its start time (a :class:`~planexec_env.plans.td_stn.TimeDependentDuration`
with a constant end time per window, made monotone by the paper's post-processing: it is
always possible to bail out later, so the end time at ``s`` is the best end over starts
``>= s``).

:class:`GotoBailouts` is the paper's generator for ``goto_waypoint``: the robot drives the
straight segment between the waypoints' positions at the speed the PDDL duration implies;
sample points every ``spacing`` time units along it; a bail-out to waypoint ``C`` started
while the robot is between samples ``x_{i-1}`` and ``x_i`` drives on to ``x_i`` and then
straight to ``C``, so it ends at ``t_i + |x_i C| / speed`` after the goto started (paper 001,
"Office Delivery", steps 1-3). Bailing out to the goto's own destination is continuing it.

Compilation for an off-the-shelf planner (:func:`compile_options`). PDDL2.1 has no
time-dependent durations, so each option becomes one parameterless action per window,
``planexec_bailout_<i>_<k>``, enabled by a window fact that TILs add at the window's first
start and delete at its end, with the window's worst duration (the end time minus the
window's first start; within a window the end time is constant, so starting later only
shortens the real duration). It is sound: in any plan the planner returns, the real bail-out
ends no later than the planned one, and its effects (the robot's location, which no other
action of that robot can touch while it is interrupting) only come earlier. Every option of
an executing action needs ``(planexec_interruptible_<i>)`` at its start and deletes it (one
bail-out per action); continuing is one of the options, and ``(planexec_resolved_<i>)``
(added at each option's end) is a goal, so the planner always says how the action ends. The
options keep the interrupted action's over-all conditions as their own.

:class:`BailoutReplanRepairer` plans that task (situated, paper 001's R), maps the chosen
bail-outs back to :class:`~planexec_env.sim.repair.Interrupt` s that the executor carries out
at their planned times, and gives the rest of the plan to the executor as usual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Protocol, Sequence, Tuple

import numpy as np

from planexec_env.planning import TimeTriggeredPlan
from planexec_env.plans.time_triggered import round_time
from planexec_env.planning.situated import ExecutingAction, situated_problem
from planexec_env.plans.graph import START, PlanContext, build_plan_graph
from planexec_env.plans.td_stn import TimeDependentDuration, solve_time_dependent
from planexec_env.sim.repair import Interrupt, RepairRequest, RepairResult
from planexec_env.task import sexpr
from planexec_env.task.model import GroundAction, SnapAction, Task, bitset, index_array
from planexec_env.task.writer import number_literal

from .replanner import SituatedReplanRepairer, executing_actions

BAILOUT_PREFIX = "planexec_bailout_"


@dataclass(frozen=True)
class BailoutOption:
    """One way to end executing ``action``: at the end ``add``/``delete`` (PDDL atoms) hold;
    ``end`` gives the end time for each start time (absolute)."""

    action: int
    target: str
    end: TimeDependentDuration
    add: Tuple[str, ...]
    delete: Tuple[str, ...] = ()


class BailoutGenerator(Protocol):
    """Proposes ways to end an executing action (empty: it cannot be interrupted). It may use
    a lower-level model than the PDDL (positions, paths); ``now`` is the earliest time a
    bail-out may start."""

    def options(self, task: Task, executing: ExecutingAction,
                now: float) -> List[BailoutOption]: ...


class GotoBailouts:
    """Bail-outs for ``goto_waypoint ?r ?from ?to`` (see the module docstring).

    Args:
        positions: waypoint name -> (x, y) (``DeliveryProblem.positions``).
        targets: the waypoints one may bail out to (default: every waypoint with a position);
            the goto's own destination is always one (continuing).
        spacing: time between sample points along the path (the paper samples every 4 m).
        schema: the move action's schema name.
    """

    def __init__(self, positions: Dict[str, Tuple[float, float]],
                 targets: Optional[Sequence[str]] = None, spacing: float = 4.0,
                 schema: str = "goto_waypoint"):
        if spacing <= 0:
            raise ValueError(f"spacing must be positive, got {spacing}")
        self.positions = dict(positions)
        self.targets = list(targets) if targets is not None else list(self.positions)
        missing = [t for t in self.targets if t not in self.positions]
        if missing:
            raise ValueError(f"bail-out targets without a position: {missing}")
        self.spacing = spacing
        self.schema = schema

    def options(self, task: Task, executing: ExecutingAction,
                now: float) -> List[BailoutOption]:
        action = task.actions[executing.action]
        if action.schema != self.schema:
            return []
        robot, source, dest = action.args
        if source not in self.positions or dest not in self.positions:
            return []
        nominal = executing.expected_end - executing.start
        if nominal <= 0 or now >= executing.expected_end:
            return []
        (ax, ay), (bx, by) = self.positions[source], self.positions[dest]
        length = math.hypot(bx - ax, by - ay)
        speed = length / nominal if length > 0 else 1.0
        samples = [k * self.spacing for k in range(int(nominal // self.spacing) + 1)]
        if samples[-1] < nominal:
            samples.append(nominal)
        elapsed = now - executing.start
        out = []
        for target in dict.fromkeys(self.targets + [dest]):
            cx, cy = self.positions[target]
            breaks, ends = [], []
            for prev, t in zip(samples, samples[1:]):
                if t <= elapsed:
                    continue
                f = t / nominal
                x, y = ax + f * (bx - ax), ay + f * (by - ay)
                # continuing along the path, or straight on from the sample point
                leg = nominal - t if target == dest else math.hypot(cx - x, cy - y) / speed
                breaks.append(executing.start + max(prev, elapsed))
                ends.append(executing.start + t + leg)
            if not breaks:
                continue
            end = TimeDependentDuration.monotone_envelope(breaks, ends,
                                                          latest_start=executing.expected_end)
            add = (f"(robot_at {robot} {target})",)
            out.append(BailoutOption(executing.action, target, end, add))
        return out


@dataclass
class CompiledBailouts:
    """The bail-out options as PDDL for :func:`situated_problem`, and how to map them back."""

    actions: List[list] = field(default_factory=list)
    init: List[str] = field(default_factory=list)
    predicates: List[str] = field(default_factory=list)
    goals: List[str] = field(default_factory=list)
    windows: Dict[str, Tuple[BailoutOption, int]] = field(default_factory=dict)


#: the planners' time resolution: they print plan times with three decimals
TIME_STEP = 0.001


def _after(x: float) -> float:
    """``x`` rounded up to the planners' time resolution (a window opens, a worst duration)."""
    return math.ceil(round(x / TIME_STEP, 6) - 1e-6) * TIME_STEP


def _before(x: float) -> float:
    """``x`` rounded down to the planners' time resolution (a window closes)."""
    return math.floor(round(x / TIME_STEP, 6) + 1e-6) * TIME_STEP


def _num(x: float) -> str:
    return number_literal(round_time(x))


def compile_options(task: Task, options: Sequence[BailoutOption], origin: float,
                    ) -> CompiledBailouts:
    """Window actions, facts and goals of the options (module docstring); times relative to
    ``origin``."""
    out = CompiledBailouts()
    by_action: Dict[int, List[BailoutOption]] = {}
    for option in options:
        by_action.setdefault(option.action, []).append(option)
    for i, (a, opts) in enumerate(sorted(by_action.items())):
        action = task.actions[a]
        free, resolved = f"planexec_interruptible_{i}", f"planexec_resolved_{i}"
        out.predicates += [free, resolved]
        out.init.append(f"({free})")
        out.goals.append(f"({resolved})")
        invariant = [sexpr.parse(task.propositions[p]) for p in action.inv_pos]
        invariant += [["not", sexpr.parse(task.propositions[p])] for p in action.inv_neg]
        for j, option in enumerate(opts):
            f = option.end
            uppers = list(f.breaks[1:]) + [f.latest_start]
            for k, (lo, hi) in enumerate(zip(f.breaks, uppers)):
                if hi <= origin:
                    continue
                first = max(lo, origin)
                worst = f.end(first) - first
                # windows shrink inwards and durations grow to the planners' resolution, so
                # that a plan time printed with three decimals falls inside its window and
                # the planned end is never before the real one
                opens = 0.0 if first <= origin else _after(first - origin)
                closes = _before(hi - origin)
                if closes <= opens:
                    continue
                duration = _num(_after(max(worst, 0.0)))
                name = f"{BAILOUT_PREFIX}{i}_{j}_{k}"
                window = f"planexec_window_{i}_{j}_{k}"
                out.predicates.append(window)
                out.init.append(f"({window})" if first <= origin else
                                f"(at {_num(opens)} ({window}))")
                out.init.append(f"(at {_num(closes)} (not ({window})))")
                conditions = [["at", "start", [window]], ["at", "start", [free]]]
                conditions += [["over", "all", c] for c in invariant]
                effects = [["at", "start", ["not", [free]]], ["at", "end", [resolved]]]
                effects += [["at", "end", sexpr.parse(atom)] for atom in option.add]
                effects += [["at", "end", ["not", sexpr.parse(atom)]] for atom in option.delete]
                out.actions.append([":durative-action", name, ":parameters", [],
                                    ":duration", ["=", "?duration", duration],
                                    ":condition", ["and", *conditions],
                                    ":effect", ["and", *effects]])
                out.windows[name] = (option, k)
    return out


def _shifted(f: TimeDependentDuration, origin: float) -> TimeDependentDuration:
    """``f`` in the frame of a plan whose time 0 is ``origin``."""
    return TimeDependentDuration(tuple(b - origin for b in f.breaks), f.durations, f.slopes,
                                 f.latest_start - origin)


def bailout_actions(task: Task, names: Sequence[str], options: Sequence[BailoutOption]
                    ) -> Task:
    """``task`` with one ground action per chosen bail-out (schema = the compiled action's
    name, no parameters): no start effects, the option's effects at its end, the interrupted
    action's over-all conditions, and the option's global duration bounds. Used to build the
    plan graph of a plan with bail-outs (cold path); the executor keeps the original task."""
    extra = []
    for name, option in zip(names, options):
        k = len(task.actions) + len(extra)
        interrupted = task.actions[option.action]
        empty = np.zeros(0, dtype=np.int32)
        start = SnapAction(f"{name}_start", k, "start", empty, empty, empty, empty)
        end = SnapAction(f"{name}_end", k, "end", empty, empty,
                         index_array(task.prop_index[p] for p in option.add),
                         index_array(task.prop_index[p] for p in option.delete))
        extra.append(GroundAction(k, name, (), True, start, end, interrupted.inv_pos,
                                  interrupted.inv_neg, interrupted.inv_num,
                                  option.end.global_bounds()))
    return replace(task, actions=task.actions + tuple(extra))


def retime_with_bailouts(task: Task, plan: TimeTriggeredPlan, chosen: Dict[str, BailoutOption],
                         origin: float, context: PlanContext, epsilon: float = 0.001):
    """Schedules and checks a plan with bail-outs by paper 001's Algorithm 1.

    The plan graph of the whole plan (bail-outs as actions of an extended task, so that the
    steps needing a bail-out's effects get causal edges from its end) gives the STN; each
    bail-out is a time-dependent action whose start must lie in its option's domain. Returns
    ``(timestamps by step, graph)``: the earliest start and end of every step with the
    bail-outs' real durations, or None when no such schedule exists (e.g. a deadline)."""
    names = [s.action for s in plan.steps if s.action in chosen]
    extended = bailout_actions(task, names, [chosen[n] for n in names])
    graph = build_plan_graph(extended, plan, epsilon, context)
    constraints = [(e.source, e.target, e.lb, e.ub) for e in graph.edges]
    constraints += [(0, v, 0.0, math.inf) for v in range(1, graph.num_nodes)]
    td = []
    for v in range(1, graph.num_nodes):
        if graph.kinds[v] == START:
            step = plan.steps[int(graph.steps[v])]
            if step.action in chosen:
                td.append((v, int(graph.partner[v]), _shifted(chosen[step.action].end, origin)))
    solution = solve_time_dependent(graph.num_nodes, constraints, td)
    if solution is None:
        return None
    times: Dict[int, Tuple[float, float]] = {}
    for v in range(1, graph.num_nodes):
        k = int(graph.steps[v])
        start, end = times.get(k, (None, None))
        if graph.kinds[v] == START or start is None and graph.partner[v] < 0:
            start = float(solution.timestamps[v])
        if graph.kinds[v] != START:
            end = float(solution.timestamps[v])
        times[k] = (start, end)
    return times, graph


class BailoutReplanRepairer(SituatedReplanRepairer):
    """Situated replanning with bail-outs (paper 001, "Replanning with Interruptible Actions").

    Executing actions the generator has options for are interruptible: they get no end
    TILs; the planner picks how each ends (continuing is an option). The rest are handled as
    in :class:`SituatedReplanRepairer`.

    Args:
        generator: the :class:`BailoutGenerator`.
        others: as :class:`SituatedReplanRepairer`.
    """

    def __init__(self, generator: BailoutGenerator, planner="kairos", time_limit: float = 10.0,
                 cache=None, epsilon: float = 0.001, *, delay: float = 0.0,
                 validate_plans=None):
        super().__init__(planner, time_limit, cache, epsilon, delay=delay,
                         validate_plans=validate_plans)
        self.generator = generator
        self.name = "situated_bailout"

    def repair(self, request: RepairRequest) -> RepairResult:
        task = request.task
        executing = executing_actions(task, request.running, request.now, request.values)
        origin = request.now + self.delay
        options: List[BailoutOption] = []
        for ex in executing:
            options += self.generator.options(task, ex, origin)
        interruptible = {o.action for o in options}
        compiled = compile_options(task, options, origin)
        problem = self.problem_for(request, [ex for ex in executing
                                             if ex.action not in interruptible], compiled)
        result = self.solve_raw(task, problem.domain, problem.problem)
        if isinstance(result, RepairResult):
            return result
        chosen = {s.action: compiled.windows[s.action][0] for s in result.plan.steps
                  if s.action in compiled.windows}
        # the compiled windows' worst durations are what the planner saw; Algorithm 1
        # schedules the plan with the real (time-dependent) ones and checks it
        scheduled = retime_with_bailouts(task, result.plan, chosen, origin, problem.context,
                                         self.epsilon)
        if scheduled is None:
            return RepairResult(None, "the plan with bail-outs has no schedule with their "
                                      "real durations (Algorithm 1)", result.time, result)
        times, _ = scheduled
        interrupts, tils, steps = [], list(problem.context.tils), []
        for k, step in enumerate(result.plan.steps):
            start, end = times[k]
            if step.action in chosen:
                option = chosen[step.action]
                add = bitset(task.prop_index[p] for p in option.add)
                delete = bitset(task.prop_index[p] for p in option.delete)
                interrupts.append(Interrupt(origin + start, option.action, option.end.end, add,
                                            delete, f"{step.action} -> {option.target}"))
                tils += [(end, task.prop_index[p], True) for p in option.add]
                tils += [(end, task.prop_index[p], False) for p in option.delete]
            else:
                steps.append(replace(step, start=round_time(start)))
        mapped = self.map_plan(task, result, TimeTriggeredPlan.from_steps(steps))
        if not mapped.ok:
            return mapped
        mapped.origin = origin
        mapped.context = PlanContext(problem.context.init, tuple(sorted(tils)),
                                     problem.context.locks, problem.context.not_before)
        mapped.interrupts = interrupts
        return mapped

    def problem_for(self, request: RepairRequest, executing, compiled: CompiledBailouts):
        """Pi' with the bail-out actions; ``executing`` are the non-interruptible actions."""
        return situated_problem(request.task, request.props, request.values, executing,
                                request.now, request.tils, delay=self.delay,
                                extra_actions=compiled.actions, extra_init=compiled.init,
                                extra_predicates=compiled.predicates,
                                extra_goals=compiled.goals)
