"""Valid total orders of an adaptable POP (paper 000, Phase 2, Algorithm 1) and the
max-probability choice of Phase 3.

:func:`generate_plans` is Algorithm 1: depth-first ORDERNODES from the current state, with
VALIDNODES, the skipping of the nodes ordered before the chosen one, and the three
backtracking conditions. :func:`best_order` answers the dispatcher's question (the order with
maximum Q and its first node) by best-first search, without enumerating.

Resolved here, where the paper leaves it open (the defaults are the paper's reading):

- State. ``S = <P u V, rho>``: VALIDNODES uses ``rho`` only (``q = prod rho(p) * prod
  (1 - rho(p))`` over positive/negative conditions; numeric conditions hold or not in ``V``,
  a factor 1 or 0); applying a node sets ``rho(p) = psi_a(p)`` for its effects and updates
  ``P`` and ``V``. The goal test ``S |= G`` is on ``P u V``, not on ``rho`` (pass
  ``goal_uses_rho=True`` to multiply ``Q`` by the goal's joint probability instead).
- Applicable nodes. A start node needs its at-start and over-all conditions (minus over-all
  conditions its own start effects achieve), an end node its at-end conditions, and an end node
  is applicable only while its action is executing (its start executed or already in F).
- Skipping. ``K = {b in O | b < a}`` with ``b < a`` iff every schedule of the adaptable POP
  puts ``b`` strictly before ``a`` (shortest path ``d(a, b) < 0``). Skipping a start node skips
  its end node too. A choice that would skip the end of an executing action is not valid (the
  action cannot be un-started).
- CHECKTEMPORALCONSTRAINTS(F, C). The simple temporal network over the plan start, the
  executed nodes (times fixed) and the nodes of ``F``, with the constraints of ``C`` among
  them, ``F`` in order (``t(F_i) <= t(F_{i+1})``) and no node of ``F`` before ``now``, is
  consistent. Constraints with nodes outside F are checked when those nodes join F; since the
  goal test requires every started action to have ended, every duration constraint of an
  order in the result is checked.
- Goal. ``S |= G`` and no action left executing.
- Ties in :func:`best_order`: among the orders with maximum Q, the lexicographically smallest
  sequence of node ids, the same rule :func:`argmax_order` applies to an enumeration.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..task.expressions import holds
from .graph import END, INSTANT, PLAN_START, START, PlanGraph
from .stn import INF, floyd_warshall, weight_matrix


def _bits_of(x: int) -> List[int]:
    out, i = [], 0
    while x:
        low = x & -x
        i = low.bit_length() - 1
        out.append(i)
        x ^= low
    return out


@dataclass
class OrderProblem:
    """An adaptable POP compiled for order extraction (no unified-planning objects).

    Per node (0 is the plan start): ``kinds``, ``partner`` (the other node of a durative
    action, -1), condition and effect bitsets over propositions, the same as index arrays, the
    numeric conditions and a function applying numeric effects. ``weights`` is the
    distance-graph matrix of the POP's edges; ``pred[a]`` the bitset of nodes ordered before
    ``a``. Build one with :meth:`from_graph`, or directly from arrays in tests.
    """

    kinds: np.ndarray
    partner: np.ndarray
    pos: List[int]
    neg: List[int]
    add: List[int]
    delete: List[int]
    goal_pos: int
    goal_neg: int
    num_pre: List[Tuple] = None
    snaps: List = None
    goal_num: Tuple = ()
    weights: np.ndarray = None
    pred: List[int] = field(init=False)
    pos_idx: List[np.ndarray] = field(init=False)
    neg_idx: List[np.ndarray] = field(init=False)
    add_idx: List[np.ndarray] = field(init=False)
    del_idx: List[np.ndarray] = field(init=False)
    out_edges: List[List[Tuple[int, float]]] = field(init=False)
    in_edges: List[List[Tuple[int, float]]] = field(init=False)

    def __post_init__(self):
        n = len(self.kinds)
        if self.num_pre is None:
            self.num_pre = [()] * n
        if self.weights is None:
            self.weights = weight_matrix(n, ())
        idx = lambda bits: np.array(_bits_of(bits), dtype=np.int64)  # noqa: E731
        self.pos_idx = [idx(b) for b in self.pos]
        self.neg_idx = [idx(b) for b in self.neg]
        self.add_idx = [idx(b) for b in self.add]
        self.del_idx = [idx(b) for b in self.delete]
        d = floyd_warshall(self.weights)
        if np.any(np.diag(d) < 0):
            raise ValueError("the plan's temporal constraints are inconsistent")
        self.pred = [0] * n
        for a in range(1, n):
            for b in np.flatnonzero(d[a] < 0):
                if b != 0:
                    self.pred[a] |= 1 << int(b)
        w = self.weights
        self.out_edges = [[(int(m), float(w[a, m])) for m in np.flatnonzero(np.isfinite(w[a]))
                           if m != a] for a in range(n)]
        self.in_edges = [[(int(m), float(w[m, a])) for m in np.flatnonzero(np.isfinite(w[:, a]))
                          if m != a] for a in range(n)]

    @property
    def num_nodes(self) -> int:
        return len(self.kinds)

    @classmethod
    def from_graph(cls, graph: PlanGraph) -> "OrderProblem":
        """From a PlanGraph; pass ``graph.adaptable()`` for the paper's Phase 2."""
        task = graph.task
        n = graph.num_nodes
        c = graph.conditions
        w = weight_matrix(n, ((e.source, e.target, e.lb, e.ub) for e in graph.edges))
        return cls(kinds=graph.kinds.copy(), partner=graph.partner.copy(),
                   pos=[x.pos for x in c], neg=[x.neg for x in c], add=[x.add for x in c],
                   delete=[x.delete for x in c], goal_pos=task.goal_pos_bits,
                   goal_neg=task.goal_neg_bits, num_pre=[x.num for x in c],
                   snaps=list(graph.snaps), goal_num=task.goal_num, weights=w)


@dataclass
class OrderState:
    """The current state ``S`` for the extractor.

    Attributes:
        props: the ``P`` part as a bitset over propositions.
        rho: belief per proposition (float64 array).
        values: numeric fluent values (``V``).
        executed: node -> the time it actually happened (the plan start is node 0 at 0.0,
            added if missing).
        now: the current time; no new node may happen before it.
    """

    props: int
    rho: np.ndarray
    values: np.ndarray
    executed: Dict[int, float] = field(default_factory=dict)
    now: float = 0.0

    def __post_init__(self):
        self.executed = {0: 0.0, **self.executed}

    @classmethod
    def deterministic(cls, props: int, num_props: int, values=None, executed=None,
                      now: float = 0.0) -> "OrderState":
        """A state whose beliefs are exactly ``props`` (rho 1 for true, 0 for false)."""
        rho = np.array([(props >> i) & 1 for i in range(num_props)], dtype=np.float64)
        return cls(props, rho, np.zeros(0) if values is None else np.asarray(values, float),
                   dict(executed or {}), now)


@dataclass
class Order:
    """A valid total order: its probability Q and its nodes."""

    q: float
    nodes: Tuple[int, ...]

    @property
    def first(self) -> Optional[int]:
        return self.nodes[0] if self.nodes else None


@dataclass
class OrderSet:
    """The result of :func:`generate_plans`."""

    orders: List[Order]
    complete: bool      # False when the cap stopped the enumeration
    expanded: int       # search nodes visited

    @property
    def count(self) -> int:
        return len(self.orders)


class _Node:
    """A search node of ORDERNODES: F, O, S, Q and the incremental network over F."""

    __slots__ = ("seq", "open", "props", "rho", "values", "pending", "q", "d", "slots")

    def __init__(self, seq, open_, props, rho, values, pending, q, d, slots):
        self.seq, self.open, self.props, self.rho, self.values = seq, open_, props, rho, values
        self.pending, self.q, self.d, self.slots = pending, q, d, slots


class OrderSearch:
    """Algorithm 1's machinery for one (problem, state): VALIDNODES, children, goal test.

    Args:
        problem: the compiled adaptable POP.
        state: the current state.
        threshold: VALIDNODES keeps nodes with ``q > threshold`` (paper: 0).
        psi: optional ``{node: {prop: probability}}`` overriding the deterministic effect
            probabilities (1 for adds, 0 for deletes) of a node's effects.
        goal_uses_rho: multiply Q by the goal's joint belief (off: the paper's reading).
        order_epsilon: minimum gap between consecutive nodes of F (default 0: only the
            POP's own edges separate nodes).
    """

    def __init__(self, problem: OrderProblem, state: OrderState, threshold: float = 0.0,
                 psi: Optional[Dict[int, Dict[int, float]]] = None, goal_uses_rho: bool = False,
                 order_epsilon: float = 0.0):
        self.p = problem
        self.state = state
        self.threshold = threshold
        self.psi = psi or {}
        self.goal_uses_rho = goal_uses_rho
        self.order_epsilon = order_epsilon
        n = problem.num_nodes
        executed = state.executed
        w = problem.weights
        ex_nodes = np.array(sorted(executed), dtype=np.int64)
        ex_times = np.array([executed[e] for e in ex_nodes])
        # unary bounds of every node from the executed nodes (the plan start included)
        self.lb = np.maximum(state.now, np.max(ex_times[:, None] - w[:, ex_nodes].T, axis=0))
        self.ub = np.min(ex_times[:, None] + w[ex_nodes, :], axis=0)
        pending = 0
        for e in executed:
            if problem.kinds[e] == START and problem.partner[e] not in executed:
                pending |= 1 << int(problem.partner[e])
        open_ = 0
        for a in range(1, n):
            if a not in executed:
                open_ |= 1 << a
        self.root_pending = pending
        self.root_open = open_

    # --- Algorithm 1 pieces --------------------------------------------------------------

    def root(self) -> Optional[_Node]:
        st = self.state
        return _Node((), self.root_open, st.props, st.rho, st.values, self.root_pending, 1.0,
                     np.zeros((1, 1)), ())

    def goal(self, node: _Node) -> bool:
        p = self.p
        if node.pending:
            return False
        if (node.props & p.goal_pos) != p.goal_pos or node.props & p.goal_neg:
            return False
        return all(holds(c, node.values) for c in p.goal_num)

    def goal_probability(self, node: _Node) -> float:
        p = self.p
        pos = np.array(_bits_of(p.goal_pos), dtype=np.int64)
        neg = np.array(_bits_of(p.goal_neg), dtype=np.int64)
        return float(np.prod(node.rho[pos]) * np.prod(1.0 - node.rho[neg]))

    def valid_nodes(self, node: _Node) -> List[Tuple[float, int]]:
        """VALIDNODES(O, S): ``[(q, a)]`` in increasing node order."""
        p = self.p
        out = []
        rho = node.rho
        for a in _bits_of(node.open):
            kind = p.kinds[a]
            if kind == END and not node.pending >> a & 1:
                continue
            q = float(np.prod(rho[p.pos_idx[a]]) * np.prod(1.0 - rho[p.neg_idx[a]]))
            if q > self.threshold and p.num_pre[a]:
                if not all(holds(c, node.values) for c in p.num_pre[a]):
                    q = 0.0
            if q > self.threshold:
                out.append((q, a))
        return out

    def child(self, node: _Node, a: int, q: float) -> Optional[_Node]:
        """The recursion's arguments for choosing ``a``, or None when the temporal check
        (lines 9-10) or the skipping rule rejects it."""
        p = self.p
        skipped = node.open & p.pred[a]
        if skipped & node.pending:
            return None  # would skip the end of an executing action
        for b in _bits_of(skipped):
            if p.kinds[b] == START:
                skipped |= 1 << int(p.partner[b])
        if skipped & node.pending:
            return None
        d, slots = self._append(node, a)
        if d is None:
            return None
        open_ = node.open & ~(skipped | (1 << a))
        props = (node.props & ~p.delete[a]) | p.add[a]
        rho = node.rho
        if len(p.add_idx[a]) or len(p.del_idx[a]) or a in self.psi:
            rho = rho.copy()
            rho[p.add_idx[a]] = 1.0
            rho[p.del_idx[a]] = 0.0
            for prop, prob in self.psi.get(a, {}).items():
                rho[prop] = prob
        values = node.values
        if p.snaps is not None and p.snaps[a] is not None and p.snaps[a].num_eff:
            values = p.snaps[a].apply_values(values)
        pending = node.pending
        if p.kinds[a] == START:
            pending |= 1 << int(p.partner[a])
        elif p.kinds[a] == END:
            pending &= ~(1 << a)
        return _Node(node.seq + (a,), open_, props, rho, values, pending, node.q * q, d, slots)

    def _append(self, node: _Node, a: int):
        """Adds ``a`` after F in the incremental network; (matrix, slots) or (None, None)."""
        d, slots = node.d, node.slots
        k = len(slots) + 1  # slot 0 is the plan start; slot i is F[i-1]
        slot_of = {m: i + 1 for i, m in enumerate(slots)}
        out = np.full(k, INF)  # shortest a -> slot
        inn = np.full(k, INF)  # shortest slot -> a
        w_out = [(0, -self.lb[a])]
        w_in = [(0, self.ub[a])]
        if slots:
            w_out.append((k - 1, -self.order_epsilon))  # t(a) >= t(F_last) + order_epsilon
        for m, w in self.p.out_edges[a]:
            s = slot_of.get(m)
            if s is not None:
                w_out.append((s, w))
        for m, w in self.p.in_edges[a]:
            s = slot_of.get(m)
            if s is not None:
                w_in.append((s, w))
        for s, w in w_out:
            np.minimum(out, w + d[s], out=out)
        for s, w in w_in:
            np.minimum(inn, d[:, s] + w, out=inn)
        if np.min(out + inn) < -1e-9:
            return None, None
        new = np.empty((k + 1, k + 1))
        new[:k, :k] = np.minimum(d, inn[:, None] + out[None, :])
        new[k, :k] = out
        new[:k, k] = inn
        new[k, k] = 0.0
        return new, slots + (a,)


def generate_plans(problem: OrderProblem, state: OrderState, *, cap: Optional[int] = None,
                   threshold: float = 0.0, psi=None, goal_uses_rho: bool = False,
                   order_epsilon: float = 0.0) -> OrderSet:
    """Algorithm 1 (GENERATEPLANS): every valid total order from ``state`` with its Q.

    ``cap`` stops the enumeration after that many orders (``complete`` is then False).
    """
    search = OrderSearch(problem, state, threshold, psi, goal_uses_rho, order_epsilon)
    orders: List[Order] = []
    expanded = 0
    complete = True

    def order_nodes(node: _Node) -> bool:  # returns False to stop at the cap
        nonlocal expanded, complete
        expanded += 1
        if search.goal(node):
            q = node.q * (search.goal_probability(node) if goal_uses_rho else 1.0)
            if q > threshold or not goal_uses_rho:
                orders.append(Order(q, node.seq))
            if cap is not None and len(orders) >= cap:
                complete = False
                return False
            return True
        for q, a in search.valid_nodes(node):
            child = search.child(node, a, q)
            if child is not None and not order_nodes(child):
                return False
        return True

    order_nodes(search.root())
    return OrderSet(orders, complete, expanded)


def argmax_order(orders: Sequence[Order]) -> Optional[Order]:
    """Phase 3 over an enumeration: maximum Q, ties to the lexicographically smallest order."""
    best = None
    for o in orders:
        if best is None or o.q > best.q or (o.q == best.q and o.nodes < best.nodes):
            best = o
    return best


@dataclass
class BestOrder:
    order: Optional[Order]
    expanded: int

    @property
    def first(self) -> Optional[int]:
        return None if self.order is None else self.order.first


def best_order(problem: OrderProblem, state: OrderState, *, threshold: float = 0.0, psi=None,
               goal_uses_rho: bool = False, order_epsilon: float = 0.0,
               max_expansions: Optional[int] = None) -> BestOrder:
    """The valid order with maximum Q (and so the node to dispatch), by best-first search.

    Q only decreases along a path (each factor is at most 1), so expanding search nodes by
    decreasing Q, ties by lexicographically smaller F, pops the optimal goal first: the same
    order :func:`argmax_order` picks from the full enumeration. Children are evaluated when
    popped (their Q is known from the parent), so a queued node costs no network copy.
    """
    search = OrderSearch(problem, state, threshold, psi, goal_uses_rho, order_epsilon)
    root = search.root()
    heap = [(-1.0, (), root, -1, 1.0)]
    expanded = 0
    while heap:
        neg_q, seq, parent, a, q = heapq.heappop(heap)
        if a == -2:  # a goal re-queued with its goal probability folded in
            return BestOrder(Order(q, seq), expanded)
        node = parent if a < 0 else search.child(parent, a, q)
        if node is None:
            continue
        expanded += 1
        if search.goal(node):
            if goal_uses_rho:
                final = node.q * search.goal_probability(node)
                if final < node.q:  # re-queue with its final probability
                    heapq.heappush(heap, (-final, seq, node, -2, final))
                    continue
            return BestOrder(Order(node.q, node.seq), expanded)
        if max_expansions is not None and expanded >= max_expansions:
            break
        for q_child, b in search.valid_nodes(node):
            heapq.heappush(heap, (-(node.q * q_child), node.seq + (b,), node, b, q_child))
    return BestOrder(None, expanded)
