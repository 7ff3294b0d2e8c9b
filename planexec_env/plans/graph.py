"""Plan graphs (paper 000, Definition 3 and Phase 1) and adaptable partially-ordered plans.

A :class:`PlanGraph` has a node for the plan start (node 0) and for every snap action of a
time-triggered plan (start and end of each durative action, one node per instantaneous
action), and edges ``lb <= t(v) - t(u) <= ub`` labelled

- ``causal``: from the latest earlier supporter of each condition of ``v`` (an add for a
  positive condition, a delete for a negative one, the latest writer of each fluent a numeric
  condition reads; the plan start when the initial state supports it). A start node's
  conditions are its at-start and over-all conditions. A TIL that achieves a condition gives
  an edge from the plan start with lower bound ``t_TIL + epsilon``.
- ``interference``: PDDL2.1 mutex (Fox & Long 2003, Def. 12) between nodes of different
  actions, in plan order: conflicting effects (one adds what the other deletes), or an effect
  that conflicts with a condition of the other (deletes a positive condition, adds a negative
  one), or a numeric effect on a fluent the other reads or assigns. Increase/decrease of the
  same fluent commute and do not interfere. Over-all conditions count for both nodes of their
  action ("an interfering over-all condition constrains both its nodes"). A TIL that threatens
  a condition bounds the node from above: ``t(v) - t(start) <= t_TIL - epsilon`` (the
  deadline), labelled interference; so do TILs against over-all conditions, on both nodes.
- ``duration``: ``dur(a)`` between the start and end node of each durative action.

Zero lower bounds of causal and interference edges become ``epsilon``; upper bounds are
``inf``. Support by the initial state is the exception: it holds from time 0, so its edge from
the plan start is ``[0, inf]`` (planners start actions at 0.000). The adaptable POP
(:meth:`PlanGraph.adaptable`) is the same graph without causal edges.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Set, Tuple, cast

import numpy as np

from .time_triggered import TimeTriggeredPlan
from ..task.expressions import fluents_of
from ..task.model import GroundAction, SnapAction, Task, bits_of as _bits, bitset

CAUSAL, INTERFERENCE, DURATION = "causal", "interference", "duration"
LABELS = (CAUSAL, INTERFERENCE, DURATION)
INF = float("inf")

# node kinds
PLAN_START, START, END, INSTANT = 0, 1, 2, 3
KIND_NAMES = ("plan-start", "start", "end", "instant")


@dataclass(frozen=True)
class Edge:
    """``lb <= t(target) - t(source) <= ub``."""

    source: int
    target: int
    lb: float
    ub: float
    label: str


@dataclass(frozen=True)
class NodeConditions:
    """What must hold when a node happens, and what it changes (bitsets over propositions)."""

    pos: int
    neg: int
    num: Tuple
    add: int
    delete: int
    reads: frozenset
    assigns: frozenset
    additive: frozenset


def _node_conditions(action: GroundAction, snap: SnapAction, with_invariant: bool,
                     exclude_own_adds: bool) -> NodeConditions:
    pos, neg = snap.pre_pos_bits, snap.pre_neg_bits
    num = tuple(snap.num_pre)
    if with_invariant:
        inv_pos, inv_neg = bitset(action.inv_pos), bitset(action.inv_neg)
        if exclude_own_adds:  # an over-all condition the start itself achieves is not needed
            inv_pos &= ~snap.add_bits
            inv_neg &= ~snap.delete_bits
        pos |= inv_pos
        neg |= inv_neg
        num += tuple(action.inv_num)
    reads: Set[int] = set()
    for _, left, right in num:
        reads |= fluents_of(left) | fluents_of(right)
    for eff in snap.num_eff:
        reads |= fluents_of(eff.expr)
    assigns = frozenset(e.fluent for e in snap.num_eff if e.kind == "assign")
    additive = frozenset(e.fluent for e in snap.num_eff if e.kind != "assign")
    return NodeConditions(pos, neg, num, snap.add_bits, snap.delete_bits, frozenset(reads),
                          assigns, additive)


@dataclass
class PlanGraph:
    """The plan as a temporal network of snap-action nodes (see the module docstring).

    Attributes:
        task: the compiled task.
        plan: the (epsilon-separated) time-triggered plan it was built from.
        epsilon: the separation used for zero lower bounds.
        snaps: per node, its SnapAction (None for the plan start).
        kinds: per node, PLAN_START / START / END / INSTANT.
        actions: per node, the ground action index (-1 for the plan start).
        steps: per node, the plan step index (-1 for the plan start).
        times: per node, the time the plan gives it.
        partner: per node, the other node of its durative action (-1 if none).
        conditions: per node, the conditions used by the order extractor (a start node: at-start
            and over-all; an end node: at-end; the plan start: none).
        edges: the labelled edges.
    """

    task: Task
    plan: TimeTriggeredPlan
    epsilon: float
    snaps: List[Optional[SnapAction]]
    kinds: np.ndarray
    actions: np.ndarray
    steps: np.ndarray
    times: np.ndarray
    partner: np.ndarray
    conditions: List[NodeConditions]
    edges: List[Edge] = field(default_factory=list)

    @property
    def num_nodes(self) -> int:
        return len(self.snaps)

    def node_name(self, n: int) -> str:
        if self.kinds[n] == PLAN_START:
            return "plan-start"
        return cast(SnapAction, self.snaps[n]).name  # only the plan start has no snap

    def constraints(self, after_start: bool = False) -> List[Tuple[int, int, float, float]]:
        """The edges as STN constraints ``(source, target, lb, ub)``; ``after_start`` adds
        ``t(v) >= t(plan start)`` for every node."""
        out = [(e.source, e.target, e.lb, e.ub) for e in self.edges]
        if after_start:
            out += [(0, v, 0.0, float("inf")) for v in range(1, self.num_nodes)]
        return out

    def edge_set(self, label: Optional[str] = None) -> set:
        """``{(source, target, lb, ub, label)}``, optionally of one label."""
        return {(e.source, e.target, e.lb, e.ub, e.label) for e in self.edges
                if label is None or e.label == label}

    def adaptable(self) -> "PlanGraph":
        """The adaptable partially-ordered plan: the same nodes, causal edges removed."""
        return PlanGraph(self.task, self.plan, self.epsilon, self.snaps, self.kinds,
                         self.actions, self.steps, self.times, self.partner, self.conditions,
                         [e for e in self.edges if e.label != CAUSAL])

    def node_of(self, step: int, kind: str = "start") -> int:
        """The node of plan step ``step`` (``kind``: "start" or "end"; an instant is "start")."""
        want = {"start": (START, INSTANT), "end": (END,)}[kind]
        for n in range(1, self.num_nodes):
            if self.steps[n] == step and self.kinds[n] in want:
                return n
        raise KeyError(f"no {kind} node for step {step}")

    def find(self, name: str) -> int:
        """The node whose snap name is ``name``, e.g. ``(goto_waypoint r0 wp1 m0)@start``."""
        for n in range(1, self.num_nodes):  # past the plan start, every node has its snap
            if cast(SnapAction, self.snaps[n]).name == name:
                return n
        raise KeyError(f"no node named {name}")

    # --- exports ------------------------------------------------------------------------------

    def to_networkx(self):
        """A networkx MultiDiGraph: node attrs name/kind/time, edge attrs lb/ub/label."""
        import networkx as nx  # 0.25 s to import, for this export only

        g = nx.MultiDiGraph()
        for n in range(self.num_nodes):
            g.add_node(n, name=self.node_name(n), kind=KIND_NAMES[self.kinds[n]],
                       time=float(self.times[n]))
        for e in self.edges:
            g.add_edge(e.source, e.target, lb=e.lb, ub=e.ub, label=e.label)
        return g

    def to_dot(self, title: str = "plan") -> str:
        """Graphviz DOT with the paper's colours: causal green, duration red, interference blue."""
        colours = {CAUSAL: "green", DURATION: "red", INTERFERENCE: "blue"}
        lines = [f'digraph "{title}" {{', "  rankdir=LR;", "  node [shape=box];"]
        for n in range(self.num_nodes):
            label = self.node_name(n).replace('"', "'")
            lines.append(f'  n{n} [label="{label}"];')
        for e in self.edges:
            ub = "inf" if e.ub == INF else f"{e.ub:g}"
            lines.append(f'  n{e.source} -> n{e.target} [color={colours[e.label]}, '
                         f'label="[{e.lb:g}, {ub}]"];')
        lines.append("}")
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class PlanContext:
    """Where a plan starts when it is not the task's first plan (a replan at time ``t``).

    ``init``: the proposition bitset at the plan's time 0; ``tils``: ``(time, prop, value)``
    relative to it (the task's future TILs shifted, and the end effects of actions still
    executing, paper 001 Figure 1); ``locks``: ``(pos_bits, neg_bits, release)``: facts that an
    executing action's over-all condition protects until ``release`` (a node that deletes one
    of ``pos_bits`` or adds one of ``neg_bits`` cannot come before it); ``not_before``: no
    node before this time (paper 001's baseline B waits for every executing action).
    """

    init: int
    tils: Tuple[Tuple[float, int, bool], ...] = ()
    locks: Tuple[Tuple[int, int, float], ...] = ()
    not_before: float = 0.0

    @classmethod
    def of_task(cls, task: Task) -> "PlanContext":
        return cls(task.init_bits(), tuple((t.time, t.prop, t.value) for t in task.tils))


def build_plan_graph(task: Task, plan: TimeTriggeredPlan, epsilon: float = 0.001,
                     context: Optional[PlanContext] = None) -> PlanGraph:
    """The PlanGraph of a time-triggered plan (see the module docstring), starting from the
    task's initial state or from ``context``."""
    snaps: List[Optional[SnapAction]] = [None]
    kinds, actions, steps, times, partner = [PLAN_START], [-1], [-1], [0.0], [-1]
    conds: List[NodeConditions] = [NodeConditions(0, 0, (), 0, 0, frozenset(), frozenset(),
                                                  frozenset())]
    for k, step in enumerate(plan.steps):
        action = task.action(step.action, step.args)
        if action.durative:
            s, e = len(snaps), len(snaps) + 1
            for snap, kind, t, other in ((action.start, START, step.start, e),
                                         (action.end, END, step.end, s)):
                snaps.append(snap)
                kinds.append(kind)
                actions.append(action.index)
                steps.append(k)
                times.append(t)
                partner.append(other)
            conds.append(_node_conditions(action, action.start, True, True))
            # a durative action has its end snap
            conds.append(_node_conditions(action, cast(SnapAction, action.end), False, False))
        else:
            snaps.append(action.start)
            kinds.append(INSTANT)
            actions.append(action.index)
            steps.append(k)
            times.append(step.start)
            partner.append(-1)
            conds.append(_node_conditions(action, action.start, False, False))
    graph = PlanGraph(task, plan, epsilon, snaps, np.array(kinds, dtype=np.int8),
                      np.array(actions, dtype=np.int32), np.array(steps, dtype=np.int32),
                      np.array(times, dtype=np.float64), np.array(partner, dtype=np.int32),
                      conds)
    graph.edges = _edges(task, graph, epsilon, context or PlanContext.of_task(task))
    return graph


def _interference_view(graph: PlanGraph, n: int) -> NodeConditions:
    """Conditions for mutex tests: over-all conditions count for both nodes of an action."""
    kind = graph.kinds[n]
    if kind not in (START, END):
        return graph.conditions[n]
    action = graph.task.actions[graph.actions[n]]
    snap = cast(SnapAction, graph.snaps[n])  # a start or end node has its snap
    return _node_conditions(action, snap, True, False)


def _interferes(a: NodeConditions, b: NodeConditions) -> bool:
    if a.add & b.delete or b.add & a.delete:
        return True
    if a.delete & b.pos or b.delete & a.pos or a.add & b.neg or b.add & a.neg:
        return True
    written_a, written_b = a.assigns | a.additive, b.assigns | b.additive
    if written_a & b.reads or written_b & a.reads:
        return True
    return bool(a.assigns & written_b or b.assigns & written_a)


def _edges(task: Task, graph: PlanGraph, eps: float, context: PlanContext) -> List[Edge]:
    edges: Dict[Tuple[int, int, str], Edge] = {}

    def add(u, v, lb, ub, label):
        key = (u, v, label)
        old = edges.get(key)
        if old is not None:
            lb, ub = max(lb, old.lb), min(ub, old.ub)
        edges[key] = Edge(u, v, lb, ub, label)

    n_nodes = graph.num_nodes
    order = sorted(range(1, n_nodes), key=lambda n: (graph.times[n], n))
    init = context.init
    tils_add: Dict[int, List[float]] = {}
    tils_del: Dict[int, List[float]] = {}
    for time, prop, value in context.tils:
        (tils_add if value else tils_del).setdefault(prop, []).append(time)

    # duration edges
    for n in range(1, n_nodes):
        if graph.kinds[n] == START:
            action = task.actions[graph.actions[n]]
            lo, hi = action.duration_bounds(task.init_values)
            add(n, int(graph.partner[n]), lo, hi, DURATION)

    # causal edges: latest earlier supporter of each condition
    support_time = {}   # (node, prop) -> when the initial state or a TIL made it hold
    for idx, v in enumerate(order):
        c = graph.conditions[v]
        earlier = order[:idx]
        t_v = graph.times[v]
        for p in _bits(c.pos | c.neg):
            positive = bool(c.pos >> p & 1)
            supporter = None
            for u in reversed(earlier):
                cu = graph.conditions[u]
                if (cu.add if positive else cu.delete) >> p & 1:
                    supporter = u
                    break
            if supporter is not None:
                add(supporter, v, eps, INF, CAUSAL)
                continue
            # a TIL before t_v achieving it, else the initial state
            til_times = [t for t in (tils_add if positive else tils_del).get(p, []) if t < t_v]
            if til_times:
                add(0, v, max(til_times) + eps, INF, CAUSAL)
                support_time[(v, p)] = max(til_times)
            elif bool(init >> p & 1) == positive:
                add(0, v, 0.0, INF, CAUSAL)  # the initial state holds from time 0
                support_time[(v, p)] = 0.0
        for f in _condition_fluents(c):
            supporter = None
            for u in reversed(earlier):
                cu = graph.conditions[u]
                if f in cu.assigns or f in cu.additive:
                    supporter = u
                    break
            if supporter is None:
                add(0, v, 0.0, INF, CAUSAL)
            else:
                add(supporter, v, eps, INF, CAUSAL)

    # interference edges, in plan order
    # node 0, the plan start, gets its own (empty) conditions: no edge reads them
    views = [graph.conditions[0]] + [_interference_view(graph, n) for n in range(1, n_nodes)]
    for i, u in enumerate(order):
        for v in order[i + 1:]:
            if graph.actions[u] == graph.actions[v] and graph.steps[u] == graph.steps[v]:
                continue
            if _interferes(views[u], views[v]):
                add(u, v, eps, INF, INTERFERENCE)

    # TIL threats: a TIL that would falsify a node's condition after the node's time; for
    # an over-all condition, after its action's start (the action must end before it); for a
    # condition that holds from the initial state or a TIL, after that (a plan re-timed
    # without TILs may place the node after a deadline: it must come before it)
    for v in range(1, n_nodes):
        view = views[v]
        t_v = graph.times[v]
        overall = 0
        if graph.kinds[v] == END:
            action = task.actions[graph.actions[v]]
            overall = bitset(action.inv_pos) | bitset(action.inv_neg)
        for p in _bits(view.pos | view.neg):
            threats = tils_del if view.pos >> p & 1 else tils_add
            since = graph.times[graph.partner[v]] if overall >> p & 1 else t_v
            since = min(since, support_time.get((v, p), since))
            later = [t for t in threats.get(p, []) if t >= since]
            if later:
                add(0, v, 0.0, min(later) - eps, INTERFERENCE)

    # facts an executing action protects: a node that would break them waits for its end
    for pos, neg, release in context.locks:
        for v in range(1, n_nodes):
            c = graph.conditions[v]
            if c.delete & pos or c.add & neg:
                add(0, v, release + eps, INF, INTERFERENCE)
    if context.not_before > 0:
        for v in range(1, n_nodes):
            add(0, v, context.not_before + eps, INF, INTERFERENCE)
    return sorted(edges.values(), key=lambda e: (e.source, e.target, LABELS.index(e.label)))


def _condition_fluents(c: NodeConditions) -> frozenset:
    out: Set[int] = set()
    for _, left, right in c.num:
        out |= fluents_of(left) | fluents_of(right)
    return frozenset(out)

