"""The Executor: World + Belief + the current plan graph, driven node by node.

It is the engine under the environments (pddlgym-style: the transition logic lives here, the
env classes only translate it into spaces and rewards). Times in the plan graph are relative
to the plan's start (``offset``); the clock is absolute.

Replanning triggers (paper 000, "Experiment Description"), reported in ``triggers`` (those
raised since the plan was installed):

- ``action_failed``: an action reported failure (drawn failure, false at-end condition, a
  violated over-all condition, or conditions false in the ground truth at start). The world
  undid its start; its nodes return to pending (they may be dispatched again) and trying
  it revealed whether its conditions hold;
- ``precondition_false``: a node is due (its plan predecessors are done and its time has
  come) but its conditions are believed false;
- ``temporal_violation``: an executed time breaks the plan's temporal constraints (an action
  ran long), or a pending node's latest time has passed.

Times: the clock and the plan graph's times are floats at the planners' millisecond
resolution; two times are compared with the one tolerance ``plans.time_triggered.TIME_TOLERANCE``
(1e-6), never with raw equality. PDDL2.1 needs mutex happenings at least ``epsilon`` apart,
so a node whose action interferes with a happening less than ``epsilon`` ago waits until then
(the order extractor and the mask may reorder the plan; what runs stays a valid PDDL2.1 plan).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Dict, List, Mapping, Optional, Set, Tuple, cast

import numpy as np

from ..kernels import FLAG_ROWS, OPS, csr, plan_tables, plan_vectors
from ..plans.time_triggered import TIME_TOLERANCE, TimeTriggeredPlan
from ..planning.schedule import Footprint
from ..plans.graph import END, INSTANT, START, PlanContext, PlanGraph, build_plan_graph
from ..plans.orders import OrderProblem, OrderState
from ..plans.stn import STN, fix_pair
from ..task.expressions import holds
from ..task.model import GroundAction, SnapAction, Task
from .belief import Belief
from .ground import GroundModel
from .repair import RepairRequest, RepairResult
from .world import World, WorldEvent, WorldState

PENDING, EXECUTING, DONE = 0, 1, 2
# ``c op f`` is ``f flipped(op) c``; comparisons with NaN (an undefined fluent) are false
_FLIPPED = {"<=": ">=", "<": ">", ">=": "<=", ">": "<", "==": "=="}
CAUSE_ORDER = ("action_failed", "temporal_violation", "precondition_false")
STATUS_NAMES = ("pending", "executing", "done")
TRIGGERS = ("action_failed", "precondition_false", "temporal_violation")
TOLERANCE = TIME_TOLERANCE


@dataclass
class Metrics:
    replans: int = 0
    actions_executed: int = 0
    failures: int = 0
    repair_time: float = 0.0
    goal_time: Optional[float] = None   # goal achievement time (GAT)
    failure_reason: str = ""
    #: calls that ended on a wall-clock safety net (planner calls, dispatcher decisions):
    #: the episode is then not guaranteed to reproduce on another machine or under load
    clock_limited: int = 0
    #: the highest effort-ladder level a repair's planner call needed (0: the cheap first
    #: level, or no planner call; see planning.portfolio.escalate)
    repair_effort_level: int = 0
    # why each replan happened: the strongest trigger raised since the last dispatch
    # (action_failed, temporal_violation, precondition_false) or "no_trigger" (a dispatcher
    # that found no way to go on, e.g. RO with no valid order)
    replan_causes: Dict[str, int] = field(default_factory=dict)


def _copy_metrics(m: Metrics) -> Metrics:
    return replace(m, replan_causes=dict(m.replan_causes))


#: :meth:`Executor.snapshot`: the attributes an episode changes in place, with how to copy
#: them. Every other attribute is only ever replaced, never changed in place (the plan and
#: its tables, the networks' bases, caches that are pure functions of the plan or the task,
#: the settings), so snapshots share it; ``world`` and ``belief`` keep snapshots of their
#: own, the generator its ``bit_generator.state``. tests/test_snapshot.py checks that every
#: attribute is in one of these sets.
SNAPSHOT_COPIED: Dict[str, Callable[[Any], Any]] = {
    "status": np.copy, "failed_attempts": np.copy, "executed": dict.copy,
    "triggers": set.copy, "_fresh_triggers": set.copy, "events": list.copy,
    "_recent": list.copy, "_interrupts": list.copy, "_redirected": dict.copy,
    "_active": dict.copy, "stn": STN.copy, "plan_stn": STN.copy, "metrics": _copy_metrics,
    "_q": np.copy, "_flags": np.copy, "_cache": dict.copy,
}
#: views of ``_flags`` (kernels.FLAG_ROWS' order): rebound to the restored copy
SNAPSHOT_VIEWS = ("_due", "_due_plan", "_mask_base", "_false_due", "_general_false")
#: the attributes snapshots share (replaced, never changed in place; see SNAPSHOT_COPIED)
SNAPSHOT_SHARED = frozenset({
    "task", "model", "rng", "repairer", "threshold", "epsilon", "max_nodes", "world",
    "belief", "_footprints", "_version", "observation_cache", "done", "graph", "pop",
    "order_problem", "plan", "offset", "_stn_bases", "_inherited", "_startlike",
    "_vectors_version", "_blocks_version", "_mutex_rows", "_mask_key",
    "_next_decision_version", "_nodes_of_action", "_plan_tables", "_deletes", "_adds",
    "nominal_durations", "_num_consts", "_num_general", "_next_start", "_late",
    "_any_false", "_blocks", "_mask", "_next_decision"})


@dataclass(frozen=True, slots=True)
class ExecutorSnapshot:
    """An executor's state at one instant (:meth:`Executor.snapshot`); opaque, restored with
    :meth:`Executor.restore` as often as wanted (it is never changed)."""

    attributes: Tuple[Tuple[str, Any], ...]
    world: WorldState
    belief: Tuple[np.ndarray, float]
    rng: Mapping[str, Any]
    repairer: Optional[Tuple[Tuple[str, Any], ...]]


class Executor:
    """Executes plans of ``task`` in a stochastic world.

    Args:
        task: the compiled task.
        model: the stochastic model bound to the task.
        rng: the random generator (the env's ``np_random``).
        repairer: called by :meth:`repair`.
        threshold: VALIDNODES/mask threshold on the joint belief of a node's conditions.
        epsilon: separation of plan graph edges.
    """

    def __init__(self, task: Task, model: GroundModel, rng: np.random.Generator, repairer,
                 threshold: float = 0.0, epsilon: float = 0.001):
        self.task, self.model, self.rng = task, model, rng
        self.repairer = repairer
        self.threshold = threshold
        self.epsilon = epsilon
        self.metrics = Metrics()
        #: the most plan graph nodes the caller can hold (its layout); None: no bound
        self.max_nodes: Optional[int] = None
        # None until reset() creates it; every other method runs after reset()
        self.world: World = cast(World, None)
        self._footprints: Dict[tuple, Footprint] = {}
        self._version = 0
        self._cache: Dict[Tuple[str, int], Any] = {}
        #: what the observation builder keeps per plan graph (envs.observation)
        self.observation_cache: Any = None

    # --- episode --------------------------------------------------------------------------

    def reset(self, plan: TimeTriggeredPlan) -> None:
        self.world = World(self.task, self.model, self.rng)
        self.belief = Belief(self.task, self.model, self.world.props)
        self.metrics = Metrics()
        self.triggers: Set[str] = set()
        self.events: List[WorldEvent] = []
        self._recent: List[tuple] = []  # (time, happening key) less than epsilon ago
        self._interrupts: List = []     # bail-outs still to carry out (paper 001)
        self._redirected: Dict[int, int] = {}  # action -> the bits its bail-out changes
        self.done = False
        self._install(plan, 0.0)
        self._after_events([])

    @property
    def now(self) -> float:
        return self.world.time

    def _prepare(self, plan: TimeTriggeredPlan, context: Optional[PlanContext] = None):
        """The plan graph, adaptable POP and order problem of a plan; ValueError when the
        plan's temporal constraints are inconsistent (nothing installed)."""
        graph = self._widen(build_plan_graph(self.task, plan, self.epsilon, context))
        pop = graph.adaptable()
        return graph, pop, OrderProblem.from_graph(pop)

    def _install(self, plan: TimeTriggeredPlan, offset: float,
                 context: Optional[PlanContext] = None, prepared=None) -> None:
        self.graph, self.pop, self.order_problem = prepared or self._prepare(plan, context)
        self.plan = plan
        self.offset = offset
        n = self.graph.num_nodes
        self.status = np.full(n, PENDING, dtype=np.int8)
        self.status[0] = DONE
        self.executed: Dict[int, float] = {0: 0.0}
        self.failed_attempts = np.zeros(n, dtype=np.int32)
        self._new_stns()
        if not self.stn.consistent:
            raise ValueError("the plan's own temporal constraints are inconsistent")
        self._active: Dict[int, int] = {}  # ground action -> its start node being executed
        # actions an earlier plan started that still run (situated replanning): the new plan's
        # nodes must not break their over-all conditions while they do
        self._inherited = {a: self.world.invariant_bits(a) for a in self.world.running}
        self.triggers = set()
        self._fresh_triggers: Set[str] = set()  # raised since the last dispatch: a REPAIR's cause
        self._tables()
        self._version += 1

    def _new_stns(self) -> None:
        """The STNs of the adaptable POP and of the plan (causal links kept, for trigger 2),
        with the executed nodes fixed at their times (in the order they happened). The
        networks before any fix are computed once per plan."""
        if getattr(self, "_stn_bases", (None,))[0] is not self.graph:
            n = self.graph.num_nodes
            self._stn_bases = (self.graph, STN(n, self.pop.constraints(after_start=True)),
                               STN(n, self.graph.constraints(after_start=True)))
        self.stn = self._stn_bases[1].copy()
        self.plan_stn = self._stn_bases[2].copy()
        for node, t in list(self.executed.items()):
            if node:
                self._fix(node, t)

    def _retract(self, start: int) -> None:
        """A failed action's nodes return to pending: the world undid its start, so the plan
        may dispatch it again (an order that retries it is valid; paper 000's RO replans
        only when no valid order exists) or a repair may replace it."""
        nodes = [start]
        if self.graph.partner[start] >= 0:
            nodes.append(int(self.graph.partner[start]))
        for node in nodes:
            self.status[node] = PENDING
            self.executed.pop(node, None)
            self.failed_attempts[node] += 1
        self._new_stns()

    def _tables(self) -> None:
        """Per-node numpy tables for the hot path (mask, triggers, observation)."""
        g, p, n = self.graph, self.order_problem, self.graph.num_nodes
        self._startlike = np.isin(g.kinds, (START, INSTANT))
        self._startlike[0] = False
        pop_preds: List[Set[int]] = [set() for _ in range(n)]
        plan_preds: List[Set[int]] = [set() for _ in range(n)]
        for e in g.edges:
            if e.lb > 0 and e.source != 0:
                plan_preds[e.target].add(e.source)
                if e.label != "causal":
                    pop_preds[e.target].add(e.source)
        # the per-state vectors of kernels.plan_vectors, filled once per state version
        self._q = np.zeros(n)
        self._flags = np.zeros((len(FLAG_ROWS), n), dtype=np.bool_)
        self._due, self._due_plan, self._mask_base, self._false_due, self._general_false = \
            self._flags
        self._vectors_version = -1
        self._blocks_version = -1
        self._mutex_rows: Dict[tuple, np.ndarray] = {}  # happening key -> mutex start nodes
        self._mask_key: Optional[Tuple[int, bool]] = None
        self._next_decision_version = -1
        self._nodes_of_action: Dict[int, List[int]] = {}
        for i in range(1, n):
            self._nodes_of_action.setdefault(int(g.actions[i]), []).append(i)
        # padding indices into Belief.padded: rho there is 1 (for pos) and 0 (for neg)
        width = max(1, max(len(x) for x in p.pos_idx), max(len(x) for x in p.neg_idx))
        pos = np.full((n, width), self.task.num_props, dtype=np.int64)
        neg = np.full((n, width), self.task.num_props + 1, dtype=np.int64)
        for i in range(n):
            pos[i, :len(p.pos_idx[i])] = p.pos_idx[i]
            neg[i, :len(p.neg_idx[i])] = p.neg_idx[i]
        num_node, num_fluent, num_op = self._numeric_tables(p, n)
        self._plan_tables = plan_tables(self._startlike, *csr(pop_preds), *csr(plan_preds),
                                        pos, neg, num_node, num_fluent, num_op)
        # object arrays of Python-int bitsets: ``&`` with an int works elementwise
        self._deletes = np.array([0] + [c.delete for c in g.conditions[1:]], dtype=object)
        self._adds = np.array([0] + [c.add for c in g.conditions[1:]], dtype=object)
        self.nominal_durations = np.zeros(n)
        for i in range(1, n):
            if g.kinds[i] == START:
                self.nominal_durations[i] = self.task.actions[int(g.actions[i])].duration_bounds(
                    self.task.init_values)[0]

    def _numeric_tables(self, problem, n: int):
        """Numeric conditions of the nodes as arrays: ``fluent op constant`` ones (all of the
        delivery domain's) are compared in the kernel, ``(node, fluent, op)`` returned and the
        constants kept in ``_num_consts``; others are evaluated one by one
        (``_num_general``)."""
        nodes, fluents, consts, ops, general = [], [], [], [], []
        for i in range(n):
            for c in problem.num_pre[i]:
                op, left, right = c
                if left[0] == "f" and right[0] == "c":
                    nodes.append(i)
                    fluents.append(left[1])
                    consts.append(right[1])
                    ops.append(op)
                elif left[0] == "c" and right[0] == "f":
                    nodes.append(i)
                    fluents.append(right[1])
                    consts.append(left[1])
                    ops.append(_FLIPPED[op])
                else:
                    general.append((i, c))
        self._num_consts = np.array(consts, dtype=np.float64)
        self._num_general = general
        return (np.array(nodes, dtype=np.int64), np.array(fluents, dtype=np.int64),
                np.array([OPS[op] for op in ops], dtype=np.int64))

    def _widen(self, graph: PlanGraph) -> PlanGraph:
        """Duration edges widened to the duration model's range: a sampled duration never
        violates the plan by itself (a deadline or an interference still can)."""
        from dataclasses import replace as dc_replace

        from ..plans.graph import DURATION

        edges = []
        for e in graph.edges:
            if e.label == DURATION:
                spec = self.model.actions[int(graph.actions[e.source])].duration
                e = dc_replace(e, lb=e.lb * spec.low, ub=e.ub * spec.high)
            edges.append(e)
        graph.edges = edges
        return graph

    # --- queries --------------------------------------------------------------------------

    def relative_now(self) -> float:
        return self.world.time - self.offset

    def _cached(self, name: str, compute):
        key = (name, self._version)
        if key not in self._cache:
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[key] = compute()
        return self._cache[key]

    def _vectors(self) -> None:
        """Computes the per-node vectors of the current state (once per state version)."""
        if self._vectors_version == self._version:
            return
        values = self.world.values
        if self._num_general:
            self._general_false[:] = False
            for i, c in self._num_general:
                if not holds(c, values):
                    self._general_false[i] = True
        self._next_start, self._late, self._any_false = plan_vectors(
            self.status, self._plan_tables, self.belief.padded, values, self._num_consts,
            self.stn.d, self.plan_stn.d, self._q, self._flags, self.stn.consistent,
            self.plan_stn.consistent, self.world.time - self.offset, self.threshold,
            TOLERANCE)
        self._vectors_version = self._version

    def probabilities(self) -> np.ndarray:
        """Joint belief of every node's conditions (0 where a numeric condition is false)."""
        self._vectors()
        return self._q

    def node_probability(self, node: int) -> float:
        """Joint belief of a node's conditions (0 when a numeric condition is false)."""
        return float(self.probabilities()[node])

    def due_vector(self, plan: bool = False) -> np.ndarray:
        """Which nodes are due (bool over the graph's nodes; not a copy): in the adaptable POP, or
        with ``plan`` in the plan with its causal links (see :meth:`due`, :meth:`due_in_plan`)."""
        self._vectors()
        return self._due_plan if plan else self._due

    def due(self, node: int) -> bool:
        """Pending start/instant node whose adaptable-POP predecessors have happened."""
        return bool(self.due_vector()[node])

    def due_in_plan(self, node: int) -> bool:
        """Pending start/instant node whose predecessors in the plan (causal links included)
        have happened: the node the plan says to execute next."""
        return bool(self.due_vector(plan=True)[node])

    def mask(self, copy: bool = True) -> np.ndarray:
        """Which nodes may be dispatched now (bool over the graph's nodes); ``copy=False``
        returns the cached array itself (read it, do not change it)."""
        key = (self._version, self.done)
        if self._mask_key != key:
            if self.done or not self.stn.consistent:
                out = np.zeros(self.graph.num_nodes, dtype=bool)
            else:
                self._vectors()
                out = self._mask_base.copy()
                blocked = self._instant_blocks()[0]
                if blocked is not None:
                    out &= ~blocked
                for a in self.world.running:
                    for node in self._nodes_of_action.get(a, ()):
                        out[node] = False
                    if a in self._inherited:
                        inv_pos, inv_neg = self._inherited[a]
                        out &= ~(((self._deletes & inv_pos) != 0) |
                                 ((self._adds & inv_neg) != 0))
            self._mask_key, self._mask = key, out
        return self._mask.copy() if copy else self._mask

    def order_state(self) -> OrderState:
        """The current state for the order extractor (paper 000, Phase 2)."""
        return OrderState(self.belief.believed_props(), self.belief.rho.copy(),
                          self.world.values.copy(), dict(self.executed), self.relative_now())

    def tie_rank(self) -> List[int]:
        """Ranks for the order extractor's tie-break between orders of equal Q: the nodes'
        expected times from now (the STN's earliest time, not before now), starts before ends
        at equal times, then the plan's schedule. Late actions thus do not hold back an
        independent start that an equally probable order dispatches first (paper 000 leaves
        ties open; the planned schedule alone would wait for every overdue end)."""
        def compute():
            problem = self.order_problem
            if not self.stn.consistent:
                return problem.tie_rank
            expected = np.maximum(-self.stn.d[:, 0], self.relative_now())
            is_end = (self.graph.kinds == END).astype(np.int8)
            order = np.lexsort((np.asarray(problem.tie_rank), is_end, np.round(expected, 9)))
            ranks = np.empty(len(order), dtype=np.int64)
            ranks[order] = np.arange(len(order))
            return ranks.tolist()
        return self._cached("tie_rank", compute)

    def pending_actions(self) -> tuple:
        """The ground actions of the plan's steps not started yet, in planned order."""
        g = self.graph
        nodes = [n for n in range(1, g.num_nodes) if self._startlike[n] and
                 self.status[n] == PENDING]
        nodes.sort(key=lambda n: (g.times[n], n))
        return tuple(int(g.actions[n]) for n in nodes)

    def running_nodes(self) -> List[int]:
        return np.flatnonzero(self.status == EXECUTING).tolist()

    def next_decision_time(self) -> float:
        """The next world event, the next bail-out, or the next earliest start of a due node
        (in the adaptable POP or in the plan)."""
        if self._next_decision_version != self._version:
            self._next_decision = self._next_decision_time()
            self._next_decision_version = self._version
        return self._next_decision

    def _next_decision_time(self) -> float:
        t = self.world.next_event_time()
        if self._interrupts:
            t = min(t, self._interrupts[0].time)
        self._vectors()  # the next earliest start of a due node, in the POP or the plan
        if self._next_start < math.inf:
            t = min(t, self._next_start + self.offset)
        return min(t, self._instant_blocks()[1])

    def _instant_blocks(self):
        """``(blocked, release)``: the nodes the mask would offer that are mutex with a
        happening less than ``epsilon`` ago (None if there are none), and the first time one
        of them is released (inf if none). Once per state version."""
        if self._blocks_version == self._version:
            return self._blocks
        blocked, release = None, math.inf
        if self._recent:
            self._vectors()
            candidates = self._mask_base
            if candidates.any():
                for t, key in self._recent:
                    hit = self._mutex_row(key) & candidates
                    if hit.any():
                        blocked = hit if blocked is None else blocked | hit
                        release = min(release, t + self.epsilon)
        self._blocks, self._blocks_version = (blocked, release), self._version
        return self._blocks

    def _footprint(self, key: tuple) -> Footprint:
        """What a happening reads and writes: ``("start"|"end", action)`` or ``("til",
        prop)``; cached per task."""
        cache = self._footprints
        if key not in cache:
            kind, x = key
            if kind == "til":
                cache[key] = Footprint.literal(x)
            else:
                action = self.task.actions[x]
                cache[key] = Footprint(action, action.end if kind == "end" else action.start)
        return cache[key]

    def _mutex_row(self, key: tuple) -> np.ndarray:
        """The start/instant nodes of the current plan whose happening is mutex with the
        happening ``key`` (computed once per plan and happening)."""
        row = self._mutex_rows.get(key)
        if row is None:
            happening, g = self._footprint(key), self.graph
            row = np.zeros(g.num_nodes, dtype=bool)
            for v in np.flatnonzero(self._startlike):
                row[v] = self._footprint(("start", int(g.actions[v]))).interferes(happening)
            self._mutex_rows[key] = row
        return row

    # --- actions --------------------------------------------------------------------------

    def dispatch(self, node: int) -> List[WorldEvent]:
        """Starts the action of ``node`` (must be allowed by :meth:`mask`)."""
        action = int(self.graph.actions[node])
        self.metrics.actions_executed += 1
        self._fresh_triggers.clear()
        events = self.world.start(action)
        self._record_start(node)
        self._after_events(events)
        return events

    def wait(self) -> List[WorldEvent]:
        """Advances to the next world event or the next time a node becomes startable."""
        t = self.next_decision_time()
        if math.isinf(t):
            return []
        return self.advance_to(t)

    def advance_to(self, t: float) -> List[WorldEvent]:
        """Lets the world run until time ``t`` (no dispatching meanwhile); the plan's
        bail-outs due by then interrupt their actions on time."""
        events: List[WorldEvent] = []
        while self._interrupts and self._interrupts[0].time <= t:
            bail = self._interrupts.pop(0)
            step = self.world.advance_to(bail.time)
            if self.world.redirect(bail.action, bail.end_of(self.now), bail.add, bail.delete):
                self._redirected[bail.action] = bail.add | bail.delete
                step.append(WorldEvent(self.now, "interrupt", bail.action, reason=bail.name))
            self._after_events(step)
            events += step
        step = self.world.advance_to(t)
        self._after_events(step)
        return events + step

    def repair(self) -> RepairResult:
        """Calls the repairer from the current state and installs its plan.

        A repairer that ``needs_idle`` gets the state after every executing action has ended;
        one that plans while they run (paper 001) may return a plan that starts later
        (``origin``, the planning time it allows for): the world runs until then, and the
        plan is installed with the dynamic initial state (``context``) it was planned from.
        """
        cause = next((t for t in CAUSE_ORDER if t in self._fresh_triggers), "no_trigger")
        events: List[WorldEvent] = []
        if getattr(self.repairer, "needs_idle", True):
            while self.world.running:
                events += self.world.step()
        self._after_events(events)
        if self.done:
            return RepairResult(self.plan, "goal reached while waiting")
        request = RepairRequest(
            self.task, self.belief.believed_props(), self.world.values.copy(),
            [(a, r.start_time) for a, r in self.world.running.items()], self.plan, self.now,
            self.world.future_tils(), self.pending_actions(),
            None if self.max_nodes is None else (self.max_nodes - 1) // 2)
        result = self.repairer.repair(request)
        self.metrics.replans += 1
        self.metrics.replan_causes[cause] = self.metrics.replan_causes.get(cause, 0) + 1
        self.metrics.repair_time += result.compute_time
        if result.planner_result is not None and result.planner_result.clock_limited:
            self.metrics.clock_limited += 1
        self.metrics.repair_effort_level = max(self.metrics.repair_effort_level,
                                               result.effort_level)
        if result.ok:
            origin = self.now if result.origin is None else max(result.origin, self.now)
            if origin > self.now:
                self.advance_to(origin)
            context = result.context
            if context is None:
                context = PlanContext(request.props, tuple(request.relative_tils()))
            try:
                prepared = self._prepare(result.plan, context)
            except ValueError as e:  # e.g. a repaired plan that misses a deadline
                return RepairResult(None, f"the repaired plan cannot be executed: {e}",
                                    result.compute_time, result.planner_result)
            if self.max_nodes is not None and prepared[0].num_nodes > self.max_nodes:
                return RepairResult(None, f"the repaired plan has {prepared[0].num_nodes} "
                                          f"nodes, more than max_nodes={self.max_nodes}",
                                    result.compute_time, result.planner_result)
            self._install(result.plan, origin, context, prepared)
            self._interrupts = sorted(result.interrupts, key=lambda b: b.time)
        return result

    def _awaiting_inherited(self) -> np.ndarray:
        """Nodes whose only false conditions are end effects still to come of actions an
        earlier plan started (the situated plan waits for them; not a trigger)."""
        coming = 0
        for a in self.world.running:
            if a in self._inherited:
                end = self.task.actions[a].end
                if end is not None:
                    coming |= end.add_bits
        believed = self.belief.believed_props()
        out = np.zeros(self.graph.num_nodes, dtype=bool)
        if coming:
            for v in range(1, self.graph.num_nodes):
                missing = self.graph.conditions[v].pos & ~believed
                out[v] = bool(missing) and not missing & ~coming
        return out

    def inject(self, facts=(), tils=(), values=()) -> List[WorldEvent]:
        """A fault the executive learns about now: ``facts`` ``(prop, value)`` change in the
        ground truth and are observed; ``tils`` ``(time, prop, value)`` become known future
        events (the machine will be fixed at a known time); ``values`` ``(fluent, value)``
        set numeric fluents (a battery drop). Raises the triggers they cause."""
        events: List[WorldEvent] = []
        for fluent, value in values:
            events += self.world.set_value(fluent, value)
        for prop, value in facts:
            events += self.world.set_fact(prop, value)
        for t, prop, value in tils:
            self.world.schedule_til(t, prop, value)
        self._after_events(events)
        return events

    # --- snapshots ------------------------------------------------------------------------

    def snapshot(self) -> ExecutorSnapshot:
        """The execution's state: plan, networks, statuses, world, belief, metrics, the
        generator's state and the repairer's attributes (copied shallowly: a repairer's
        cache is shared, its answers being deterministic by text). Cheap: the arrays and
        containers an episode changes in place are copied (:data:`SNAPSHOT_COPIED`), the
        rest is shared.

        Returns:
            ExecutorSnapshot: pass it to :meth:`restore`.
        """
        copied = SNAPSHOT_COPIED
        attributes = tuple((k, copied[k](v) if k in copied else v)
                           for k, v in self.__dict__.items() if k not in SNAPSHOT_VIEWS)
        repairer = getattr(self.repairer, "__dict__", None)
        return ExecutorSnapshot(attributes, self.world.snapshot(), self.belief.snapshot(),
                                self.rng.bit_generator.state,
                                None if repairer is None else tuple(repairer.items()))

    def restore(self, snapshot: ExecutorSnapshot) -> None:
        """Puts the execution back in the state of ``snapshot`` (taken from this executor,
        after :meth:`reset`): the same calls then give the same events, draws and metrics.
        The snapshot is not changed (restore it again for another branch)."""
        copied = SNAPSHOT_COPIED
        state = {k: copied[k](v) if k in copied else v for k, v in snapshot.attributes}
        self.__dict__.clear()
        self.__dict__.update(state)
        if "_flags" in state:
            self._due, self._due_plan, self._mask_base, self._false_due, \
                self._general_false = self._flags
        self.world.restore(snapshot.world)
        self.belief.restore(snapshot.belief)
        self.rng.bit_generator.state = snapshot.rng
        if snapshot.repairer is not None:
            self.repairer.__dict__.update(snapshot.repairer)

    def redraw_hidden(self) -> None:
        """Redraws from ``rng`` what the agent does not know about the world
        (:meth:`World.redraw_hidden`): the running actions' ends and failures, the facts it
        does not observe now (from its belief) and the next exogenous event. For simulated
        futures from a snapshot (a rollout dispatcher reseeds ``rng`` and calls this), which
        would otherwise follow the true world's draws already made."""
        world = self.world
        true, unobserved = self.belief.draw_unobserved(self.rng, world.props)
        world.redraw_hidden(true, unobserved)
        self._next_decision_version = -1  # the world's next event time may have moved

    # --- bookkeeping ----------------------------------------------------------------------

    @property
    def state_key(self) -> tuple:
        """Changes whenever anything a mask or observation reads may have changed (the envs'
        per-step caches)."""
        # within one version the fresh triggers only grow (a dispatch clears them and then
        # bumps the version), so their count tells their changes apart
        return (self._version, self.done, len(self._fresh_triggers))

    @property
    def recent_triggers(self) -> Set[str]:
        """The triggers raised since the last dispatch (or repair)."""
        return set(self._fresh_triggers)

    @property
    def has_recent_triggers(self) -> bool:
        """Whether a trigger was raised since the last dispatch (or repair)."""
        return bool(self._fresh_triggers)

    def _raise_trigger(self, name: str) -> None:
        self.triggers.add(name)
        self._fresh_triggers.add(name)

    def _record_start(self, node: int) -> None:
        t = self.world.time - self.offset
        if self.graph.kinds[node] == START:
            self.status[node] = EXECUTING
            self._active[int(self.graph.actions[node])] = node
        else:
            self.status[node] = DONE
        self._fix(node, t)

    def _fix(self, node: int, t: float) -> None:
        # the plan's own network (trigger 2) takes the time only when it fits it
        if not fix_pair(self.stn, self.plan_stn, node, t):
            self._raise_trigger("temporal_violation")
        self.executed[node] = t

    def _after_events(self, events: List[WorldEvent]) -> None:
        touched = 0
        for ev in events:
            self.events.append(ev)
            if ev.kind in ("start", "end"):
                self._recent.append((ev.time, (ev.kind, ev.action)))
            elif ev.kind == "til":
                self._recent.append((ev.time, ("til", ev.prop)))
            # only the events of an action (start, end, failure: ev.action >= 0) read it
            action = cast(GroundAction, self.task.actions[ev.action] if ev.action >= 0 else None)
            if ev.kind == "start":
                touched |= action.start.add_bits | action.start.delete_bits
            elif ev.kind == "end":
                end_snap = cast(SnapAction, action.end)  # only durative actions have end events
                touched |= end_snap.add_bits | end_snap.delete_bits
                touched |= self._redirected.pop(ev.action, 0)
                start = self._active.pop(ev.action, None)
                if start is not None:  # an action of the current plan
                    end = int(self.graph.partner[start])
                    self.status[start] = self.status[end] = DONE
                    self._fix(end, self.world.time - self.offset)
            elif ev.kind == "exogenous" and ev.reason == "injected":
                touched |= 1 << ev.prop  # a fault the executive is told about
            elif ev.kind == "failure":
                self.metrics.failures += 1
                self._raise_trigger("action_failed")
                start = self._active.pop(ev.action, None)
                if start is None:  # an instantaneous action or a refused start
                    nodes = [n for n, t in self.executed.items()
                             if n and self.graph.actions[n] == ev.action and t == self.now -
                             self.offset and self.status[n] in (DONE, EXECUTING)]
                    start = nodes[-1] if nodes else None
                if start is not None:
                    self._retract(start)
                # trying reveals whether the action's conditions hold
                touched |= action.start.pre_pos_bits | action.start.pre_neg_bits
        world = self.world
        if self._recent:
            self._recent = [(t, key) for t, key in self._recent
                            if world.time + TOLERANCE < t + self.epsilon]
        self.belief.observe(world.props, world.time, touched)
        self._version += 1
        self._vectors()
        if self._late:
            self._raise_trigger("temporal_violation")
        if self._any_false:
            false = self._false_due
            if self._inherited:
                false = false & ~self._awaiting_inherited()
            if false.any():
                self._raise_trigger("precondition_false")
        if not world.running and world.goal_reached():
            self.done = True
            if self.metrics.goal_time is None:
                self.metrics.goal_time = world.time
