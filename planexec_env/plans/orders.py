"""Valid total orders of an adaptable POP (paper 000, Phase 2, Algorithm 1) and the
max-probability choice of Phase 3.

:func:`generate_plans` is Algorithm 1: depth-first ORDERNODES from the current state, with
VALIDNODES, the skipping of the nodes ordered before the chosen one, and the three
backtracking conditions. :func:`best_order` answers the dispatcher's question (the order with
maximum Q and its first node) by best-first search, without enumerating. With uncertain
beliefs its bound counts the propositions every valid order must pay for
(:meth:`OrderSearch.landmarks`: h^2 and counting on the plan's nodes, compiled with numba;
e.g. each machine an order must switch on or load at, once), which the delete relaxation
misses when one load would serve several deliveries. Its lookahead drops partial orders that
provably have no valid completion: an executing action's end, or the nodes every completion
needs, can no longer follow F in time (:meth:`OrderSearch._ends_can_follow`,
:meth:`OrderSearch._needed_can_follow`), so it does not try every interleaving below a dead
end, nor every order when there is none.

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
- Ties in :func:`best_order`: Q is compared to 10 significant digits (:func:`rank`); among the
  orders with maximum rank(Q), the one whose nodes' ranks in the plan's schedule (planned
  time, then node id) form the lexicographically smallest sequence (:func:`tie_key`), the
  same rule :func:`argmax_order` applies to an enumeration. Following the schedule matters:
  by node ids alone, the end of the first action (id 2) would come before the start of a
  second action planned at the same time (id 3), and the dispatcher would wait for it.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, cast

import numpy as np
from numba import njit

from ..task.expressions import fluents_of, holds
from ..task.model import bits_of as _bits_of
from .graph import END, START, PlanGraph
from .stn import floyd_warshall, weight_matrix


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
    # num_pre and weights: None is a default that __post_init__ replaces (no numeric
    # conditions, no constraints), so after construction they are never None
    num_pre: List[Tuple] = cast(List[Tuple], None)
    snaps: Optional[List[Any]] = None
    goal_num: Tuple = ()
    weights: np.ndarray = cast(np.ndarray, None)
    times: Optional[np.ndarray] = None  # planned times: the tie-break follows the schedule
    pred: List[int] = field(init=False)
    tie_rank: List[int] = field(init=False)
    pos_idx: List[np.ndarray] = field(init=False)
    neg_idx: List[np.ndarray] = field(init=False)
    add_idx: List[np.ndarray] = field(init=False)
    del_idx: List[np.ndarray] = field(init=False)
    out_edges: List[List[Tuple[int, float]]] = field(init=False)
    in_edges: List[List[Tuple[int, float]]] = field(init=False)
    prop_watchers: Dict[int, int] = field(init=False)
    fluent_watchers: Dict[int, int] = field(init=False)
    writes: List[Tuple[int, ...]] = field(init=False)
    #: the landmark task's encoding and landmark propositions by search root
    #: (:meth:`OrderSearch.landmarks`), for the next decisions
    landmark_cache: Dict[tuple, object] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.landmark_cache = {}
        n = len(self.kinds)
        if self.num_pre is None:
            self.num_pre = [()] * n
        times = np.zeros(n) if self.times is None else np.asarray(self.times, dtype=float)
        order = np.lexsort((np.arange(n), times))  # by planned time, then node id
        self.tie_rank = [0] * n
        for position, node in enumerate(order):
            self.tie_rank[int(node)] = position
        if self.weights is None:
            self.weights = weight_matrix(n, ())
        idx = lambda bits: np.array(_bits_of(bits), dtype=np.int64)  # noqa: E731
        self.pos_idx = [idx(b) for b in self.pos]
        self.neg_idx = [idx(b) for b in self.neg]
        self.add_idx = [idx(b) for b in self.add]
        self.del_idx = [idx(b) for b in self.delete]
        d = floyd_warshall(self.weights)
        if np.any(np.diag(d) < -1e-9):
            raise ValueError("the plan's temporal constraints are inconsistent")
        self.pred = [0] * n
        for a in range(1, n):
            for b in np.flatnonzero(d[a] < 0):
                if b != 0:
                    self.pred[a] |= 1 << int(b)
        self.prop_watchers = {}
        for a in range(1, n):
            for i in _bits_of(self.pos[a] | self.neg[a]):
                self.prop_watchers[i] = self.prop_watchers.get(i, 0) | (1 << a)
        self.fluent_watchers = {}
        self.writes = [()] * n
        for a in range(1, n):
            for cmp, left, right in self.num_pre[a]:
                for f in fluents_of(left) | fluents_of(right):
                    self.fluent_watchers[f] = self.fluent_watchers.get(f, 0) | (1 << a)
            if self.snaps is not None and self.snaps[a] is not None:
                self.writes[a] = tuple(sorted(self.snaps[a].fluents_written()))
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
        w = weight_matrix(n, graph.constraints())
        return cls(kinds=graph.kinds.copy(), partner=graph.partner.copy(),
                   pos=[x.pos for x in c], neg=[x.neg for x in c], add=[x.add for x in c],
                   delete=[x.delete for x in c], goal_pos=task.goal_pos_bits,
                   goal_neg=task.goal_neg_bits, num_pre=[x.num for x in c],
                   snaps=list(graph.snaps), goal_num=task.goal_num, weights=w,
                   times=graph.times.copy())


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
    """A search node of ORDERNODES: F, O, S, Q and the incremental network over F.

    ``rho`` is a Python list (scalar access is faster than numpy's), with the bitsets of the
    propositions whose belief is exactly 1 (``one``) and exactly 0 (``zero``). ``paid``: the
    propositions some node of F had a condition on while their belief was uncertain (F paid
    a factor strictly between 0 and 1 for them), for the landmark part of the bound.
    """

    __slots__ = ("seq", "open", "props", "rho", "one", "zero", "values", "pending", "q", "d",
                 "slot", "valid", "recheck", "paid")

    def __init__(self, seq, open_, props, rho, one, zero, values, pending, q, d, slot,
                 valid=None, recheck=0, paid=0):
        self.seq, self.open, self.props, self.rho = seq, open_, props, rho
        self.one, self.zero, self.values, self.pending = one, zero, values, pending
        self.q, self.d, self.slot = q, d, slot
        self.valid = valid      # the parent's VALIDNODES as {node: q}, None at the root
        self.recheck = recheck  # nodes whose validity may differ from the parent's
        self.paid = paid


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
        skip: allow choosing a node with open nodes ordered before it, which are then
            skipped (Algorithm 1, the default). ``False`` keeps to what DispatchEnv's mask
            allows: every predecessor done first.
        lookahead: :meth:`child` also rejects a choice after which the end of some executing
            action can no longer be appended (:meth:`_ends_can_follow`): such a node has no
            valid order below it. Off for Algorithm 1 (:func:`generate_plans`, the oracle);
            :func:`best_order` turns it on.
    """

    def __init__(self, problem: OrderProblem, state: OrderState, threshold: float = 0.0,
                 psi: Optional[Dict[int, Dict[int, float]]] = None, goal_uses_rho: bool = False,
                 order_epsilon: float = 0.0, skip: bool = True, lookahead: bool = False):
        self.skip = skip
        self.lookahead = lookahead
        #: whether the lookahead also checks the needed nodes (best_order: once it backtracks)
        self.needed_check = lookahead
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
        self.lb = np.maximum(state.now, np.max(ex_times[:, None] - w[:, ex_nodes].T,
                                               axis=0)).tolist()
        self.ub = np.min(ex_times[:, None] + w[ex_nodes, :], axis=0).tolist()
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
        self._all_nodes = (1 << n) - 2  # every node but the plan start
        self.pos_list = [idx.tolist() for idx in problem.pos_idx]
        self.neg_list = [idx.tolist() for idx in problem.neg_idx]
        self.add_list = [idx.tolist() for idx in problem.add_idx]
        self.del_list = [idx.tolist() for idx in problem.del_idx]
        self.is_end = [k == END for k in problem.kinds]
        self._relevant: Optional[List[int]] = None  # the relaxation's tables, built on first use
        self._landmarks: Optional[int] = None  # landmark propositions, found on first use
        self._unproved = 0  # uncertain propositions with conditions that are not landmarks
        self._users_by_sign: Optional[Tuple[Dict[int, int], Dict[int, int]]] = None
        self._adders_of: Optional[List[int]] = None  # per proposition, its adders' bitset
        self._deleters_of: Optional[List[int]] = None
        # lb and ub as arrays, for the lookahead
        self._lb_array: Optional[np.ndarray] = None
        self._ub_array: Optional[np.ndarray] = None
        self._before: List[Tuple[int, int]] = []  # (adder, needer) pairs of _needed

    # --- admissible bound for best_order --------------------------------------------------

    def _relaxed_setup(self) -> List[int]:
        """Literal ids for the relaxation: condition literals ``2p`` (p) and ``2p+1`` (not p)
        read beliefs; goal literals ``G + 2p``/``G + 2p + 1`` read P (the goal test).
        Returns the propositions the nodes' conditions read (``_relevant``)."""
        p = self.p
        n_props = len(self.state.rho)
        self._goal_base = 2 * n_props
        g = self._goal_base
        self._pre_lits = [[2 * i for i in self.pos_list[a]] + [2 * i + 1 for i in self.neg_list[a]]
                          for a in range(p.num_nodes)]
        self._eff_lits = [[2 * i for i in self.add_list[a]] + [g + 2 * i for i in self.add_list[a]]
                          + [2 * i + 1 for i in self.del_list[a]]
                          + [g + 2 * i + 1 for i in self.del_list[a]]
                          for a in range(p.num_nodes)]
        # an end node needs its start: "started" literals S + start node
        self._started_base = 4 * n_props
        for a in range(1, p.num_nodes):
            if p.kinds[a] == START:
                self._eff_lits[a].append(self._started_base + a)
                self._pre_lits[int(p.partner[a])].append(self._started_base + a)
        # without skipping, a node also needs every node the plan orders before it: "done"
        # literals D + node (otherwise the relaxation leaves out nodes the order cannot)
        self._done_base = self._started_base + p.num_nodes
        if not self.skip:
            for a in range(1, p.num_nodes):
                self._eff_lits[a].append(self._done_base + a)
                self._pre_lits[a].extend(self._done_base + b for b in _bits_of(p.pred[a]))
        self._goal_lits = [g + 2 * i for i in _bits_of(p.goal_pos)] + \
            [g + 2 * i + 1 for i in _bits_of(p.goal_neg)]
        self._goal_props = _bits_of(p.goal_pos | p.goal_neg)
        relevant = 0
        for a in range(1, p.num_nodes):
            relevant |= p.pos[a] | p.neg[a]
        self._relevant = relevant_props = _bits_of(relevant)
        self._users: Dict[int, List[int]] = {}
        self._achievers: Dict[int, List[int]] = {}
        for a in range(1, p.num_nodes):
            for lit in self._pre_lits[a]:
                self._users.setdefault(lit, []).append(a)
            for lit in self._eff_lits[a]:
                self._achievers.setdefault(lit, []).append(a)
        return relevant_props

    def relaxed_bound(self, node: _Node) -> float:
        """An upper bound on the probability any completion of ``node`` can still multiply in
        (1 when nothing is uncertain, 0 when the goal is unreachable even relaxed).

        Why it is admissible: every factor of Q is ``rho(p)`` or ``1 - rho(p)`` of one
        proposition ``p``, so the cost ``-log Q`` of an order is the sum over propositions
        of the cost paid on each. Split the propositions into the landmark ones of
        :meth:`landmarks` and the rest: a lower bound on the cost any completion pays on the
        first (:meth:`landmark_cost`) plus one on the cost it pays on the rest (LM-cut with
        the landmark propositions free, :meth:`_lmcut_cost`) is a lower bound on the total
        (cost partitioning), and ``exp(-bound)`` bounds Q from above.
        """
        landmarks = self.landmarks()
        cost = self.landmark_cost(node)
        if cost == math.inf:
            return 0.0
        if self._unproved & ~(node.one | node.zero):  # else LM-cut has nothing to count
            cost += self._lmcut_cost(node, landmarks)
        return 0.0 if cost == math.inf else math.exp(-cost)

    # --- landmarks of uncertain propositions ---------------------------------------------

    def landmarks(self) -> int:
        """The uncertain propositions every valid order from the current state must pay for,
        as a bitset: every such order executes a node with a condition on ``p`` while
        ``rho(p)`` is strictly between 0 and 1 (a "paying" node).

        Proof per proposition ``p`` (:class:`_TaskEncoding`, :func:`_h2_pairs`,
        :func:`_refuted`): in a copy of the task a new fact "p is certain" is added by every
        node with an effect on ``p`` and needed by every node with a condition on ``p``. An
        order that pays nothing for ``p`` executes its nodes with conditions on ``p`` only
        after ``p`` became certain, so it is an order of the copy too. The copy keeps what
        the search requires of an order's logic (conditions, effects, an end only while its
        action executes, each node once, the skipping rule) and drops the rest (temporal and
        numeric constraints, the goal's "nothing executing"); while ``p`` is uncertain both
        condition literals ``p`` and ``not p`` hold (both factors are positive). So if the
        goal is unreachable in the copy, no valid order avoids paying for ``p``; h^2 (no pair
        of facts a reachable state holds is left out) and counts of the flips of facts prove
        it unreachable. The answer is cached on the problem for the next decision from the
        same state (and the same skipping rule).
        """
        if self._landmarks is None:
            key = self._landmark_key()
            cache = _landmark_cache(self.p)
            if key not in cache:
                if len(cache) >= 256:
                    cache.clear()
                cache[key] = self._find_landmarks()
            self._landmarks = cache[key]
            # uncertain propositions some node has a condition on that are not landmarks (the
            # uncertain set only shrinks along a path: effects make beliefs 0 or 1)
            one, zero = self._root_beliefs()
            self._unproved = self._conditioned_uncertain(one, zero) & ~self._landmarks
        return self._landmarks

    def _landmark_key(self) -> tuple:
        """What :meth:`landmarks` depends on: the skipping rule, ``psi`` or not, the open and
        executing nodes, P and which beliefs are 0, 1 or uncertain."""
        one, zero = self._root_beliefs()
        return ("landmarks", self.skip, bool(self.psi), self.root_open, self.root_pending,
                self.state.props, one, zero)

    def _root_beliefs(self) -> Tuple[int, int]:
        """The root's ``one`` and ``zero`` bitsets."""
        one = zero = 0
        for i, x in enumerate(self.state.rho):
            if x == 1.0:
                one |= 1 << i
            elif x == 0.0:
                zero |= 1 << i
        return one, zero

    def _find_landmarks(self) -> int:
        """:meth:`landmarks` computed: one h^2 test per uncertain proposition that an open
        node has a condition on."""
        p = self.p
        if self.psi:
            return 0  # beliefs may change to other uncertain values: nothing is proved
        one, zero = self._root_beliefs()
        conditioned = self._conditioned_uncertain(one, zero)
        if not conditioned:
            return 0
        cache = _landmark_cache(p)
        key = ("encoding", self.skip)
        if key not in cache:
            cache[key] = _TaskEncoding(p, self.skip)
        encoding = cache[key]
        init = encoding.initial(self, one, zero)
        complement = encoding.complement(one, zero, len(self.state.rho))
        found = 0
        for prop in _bits_of(conditioned):
            if not encoding.goal_reachable_without_paying(prop, init, complement):
                found |= 1 << prop
        return found

    def _conditioned_uncertain(self, one: int, zero: int) -> int:
        """The uncertain propositions some open node has a condition on."""
        conditioned = 0
        for a in _bits_of(self.root_open):
            conditioned |= self.p.pos[a] | self.p.neg[a]
        return conditioned & ~(one | zero)

    def landmark_cost(self, node: _Node) -> float:
        """A lower bound on the cost ``-log`` of the factors any completion of ``node`` pays
        on the landmark propositions: for each landmark ``p`` that F has not paid for and that
        is still uncertain, the cheaper of ``-log rho(p)`` (an open node with condition ``p``)
        and ``-log(1 - rho(p))`` (one with ``not p``).

        Admissible: every order from the root pays for ``p`` (:meth:`landmarks`); F did not,
        so the completion does, with one of those factors (without ``psi`` a belief changes
        only to 0 or 1, so it is still the root's while uncertain). Infinite when no open
        node could pay: then no completion exists.
        """
        landmarks = self.landmarks()
        due = landmarks & ~node.paid & ~(node.one | node.zero)
        if not due:
            return 0.0
        users = self._condition_users()
        cost = 0.0
        for prop in _bits_of(due):
            best = math.inf
            if node.open & users[0].get(prop, 0):
                best = -math.log(node.rho[prop])
            if node.open & users[1].get(prop, 0):
                best = min(best, -math.log(1.0 - node.rho[prop]))
            cost += best
        return cost

    def _condition_users(self) -> Tuple[Dict[int, int], Dict[int, int]]:
        """Per proposition, the bitsets of the nodes with condition ``p`` and ``not p``."""
        if self._users_by_sign is None:
            pos: Dict[int, int] = {}
            neg: Dict[int, int] = {}
            for a in range(1, self.p.num_nodes):
                for i in self.pos_list[a]:
                    pos[i] = pos.get(i, 0) | (1 << a)
                for i in self.neg_list[a]:
                    neg[i] = neg.get(i, 0) | (1 << a)
            self._users_by_sign = (pos, neg)
        return self._users_by_sign

    # --- LM-cut on the delete relaxation -------------------------------------------------

    def _lmcut_cost(self, node: _Node, free: int = 0) -> float:
        """A lower bound on the cost any completion of ``node`` pays on the uncertain
        propositions outside ``free`` (a bitset), infinite when the goal is unreachable.

        Relaxation: deletes and temporal constraints ignored (an end node still needs its
        start, or its action executing; without skipping, a node needs the nodes ordered
        before it); a condition literal with belief in (0, 1) may be "assumed" once at cost
        ``-log rho`` (the real order pays it at least once, and again at every further use
        before it becomes certain), both literals of a proposition in ``free`` hold at cost 0;
        goal literals hold only in P or by effects. The bound is LM-cut of that relaxed task
        (Helmert & Domshlak 2009), admissible for the additive costs ``-log q``.
        """
        relevant = self._relevant
        if relevant is None:
            relevant = self._relaxed_setup()
        one, zero = node.one, node.zero
        init: List[int] = []
        assume: Dict[int, float] = {}
        for i in relevant:
            if one >> i & 1:
                init.append(2 * i)
            elif zero >> i & 1:
                init.append(2 * i + 1)
            elif free >> i & 1:
                init.extend((2 * i, 2 * i + 1))
            else:
                assume[2 * i] = -math.log(node.rho[i])
                assume[2 * i + 1] = -math.log(1.0 - node.rho[i])
        if not assume:
            return 0.0
        g = self._goal_base
        for i in self._goal_props:
            init.append(g + 2 * i if node.props >> i & 1 else g + 2 * i + 1)
        for end in _bits_of(node.pending):  # executing actions: their ends may happen
            init.append(self._started_base + int(self.p.partner[end]))
        if not self.skip:
            closed = self._all_nodes & ~node.open
            init.extend(self._done_base + b for b in _bits_of(closed))
        return self._lmcut(init, assume, _bits_of(node.open))

    def _lmcut(self, init: List[int], assume: Dict[int, float], actions: List[int]) -> float:
        """LM-cut: repeatedly the h_max goal zone's cut of assumed literals, its cheapest cost
        added and subtracted from the cut."""
        total = 0.0
        costs = dict(assume)
        for _ in range(len(assume) + 1):
            value, pcf, goal_value, goal_pcf = self._hmax(init, costs, actions)
            if goal_value == math.inf:
                return math.inf
            if goal_value <= 1e-12:
                break
            # goal zone: facts from which the goal is reached through zero-cost edges
            zone = set()
            stack = [goal_pcf]
            while stack:
                f = stack.pop()
                if f in zone:
                    continue
                zone.add(f)
                for a in self._achievers.get(f, ()):
                    if a in pcf:  # fired in this h_max; real actions cost nothing
                        stack.append(pcf[a])
            cut = [lit for lit in costs if lit in zone and costs[lit] > 1e-15 and
                   value.get(lit) is not None]
            if not cut:
                break
            m = min(costs[lit] for lit in cut)
            total += m
            for lit in cut:
                costs[lit] -= m
        return total

    def _hmax(self, init: List[int], costs: Dict[int, float], actions: List[int]):
        """h_max by Knuth's generalised Dijkstra; pcf: each fired action's costliest
        condition (its precondition choice)."""
        value: Dict[int, float] = {}
        pcf: Dict[int, int] = {}
        heap = [(0.0, f) for f in init] + [(c, f) for f, c in costs.items()]
        heapq.heapify(heap)
        open_set = set(actions)
        remaining = {a: len(self._pre_lits[a]) for a in actions}
        for a in actions:
            if remaining[a] == 0:
                pcf[a] = -1
                for e in self._eff_lits[a]:
                    heapq.heappush(heap, (0.0, e))
        while heap:
            v, f = heapq.heappop(heap)
            if f in value:
                continue
            value[f] = v
            for a in self._users.get(f, ()):
                if a in open_set and a not in pcf:
                    remaining[a] -= 1
                    if remaining[a] == 0:
                        pcf[a] = f  # popped last: the costliest condition
                        for e in self._eff_lits[a]:
                            if e not in value:
                                heapq.heappush(heap, (v, e))
        goal_value, goal_pcf = 0.0, -1
        for lit in self._goal_lits:
            v = value.get(lit, math.inf)
            if v >= goal_value:
                goal_value, goal_pcf = v, lit
        return value, pcf, goal_value, goal_pcf

    # --- Algorithm 1 pieces --------------------------------------------------------------

    def root(self) -> _Node:
        st = self.state
        rho = [float(x) for x in st.rho]
        one = zero = 0
        for i, x in enumerate(rho):
            if x == 1.0:
                one |= 1 << i
            elif x == 0.0:
                zero |= 1 << i
        slot = [-1] * self.p.num_nodes
        return _Node((), self.root_open, st.props, rho, one, zero, st.values,
                     self.root_pending, 1.0, [], slot)

    def goal(self, node: _Node) -> bool:
        p = self.p
        if node.pending:
            return False
        if (node.props & p.goal_pos) != p.goal_pos or node.props & p.goal_neg:
            return False
        return all(holds(c, node.values) for c in p.goal_num)

    def goal_probability(self, node: _Node) -> float:
        q = 1.0
        for i in _bits_of(self.p.goal_pos):
            q *= node.rho[i]
        for i in _bits_of(self.p.goal_neg):
            q *= 1.0 - node.rho[i]
        return q

    def valid_nodes(self, node: _Node) -> List[Tuple[float, int]]:
        """VALIDNODES(O, S): ``[(q, a)]`` in increasing node order.

        Incremental: a child re-evaluates only the open nodes whose conditions mention a
        proposition or fluent its last node changed (and the end node it made pending); the
        rest keep the parent's answer.
        """
        if node.valid is None:
            valid = self._evaluate(node, node.open)
        else:
            keep = node.open & ~node.recheck
            valid = {a: q for a, q in node.valid.items() if keep >> a & 1}
            valid.update(self._evaluate(node, node.recheck & node.open))
        node.valid, node.recheck = valid, 0
        return [(valid[a], a) for a in sorted(valid)]

    def _evaluate(self, node: _Node, candidates: int) -> Dict[int, float]:
        p = self.p
        out = {}
        rho, one, zero, pending = node.rho, node.one, node.zero, node.pending
        pos, neg, num_pre, is_end = p.pos, p.neg, p.num_pre, self.is_end
        threshold = self.threshold
        x = candidates
        while x:
            low = x & -x
            x ^= low
            a = low.bit_length() - 1
            if is_end[a] and not pending & low:
                continue
            pa, na = pos[a], neg[a]
            if pa & zero or na & one:
                continue  # a factor is exactly 0
            if pa & ~one or na & ~zero:
                q = 1.0
                for i in self.pos_list[a]:
                    q *= rho[i]
                for i in self.neg_list[a]:
                    q *= 1.0 - rho[i]
            else:
                q = 1.0
            if q > threshold and num_pre[a] and not all(holds(c, node.values)
                                                        for c in num_pre[a]):
                continue
            if q > threshold:
                out[a] = q
        return out

    def child(self, node: _Node, a: int, q: float) -> Optional[_Node]:
        """The recursion's arguments for choosing ``a``, or None when the temporal check
        (lines 9-10) or the skipping rule rejects it."""
        p = self.p
        skipped = node.open & p.pred[a]
        if skipped:
            if not self.skip:
                return None
            if skipped & node.pending:
                return None  # would skip the end of an executing action
            for b in _bits_of(skipped):
                if p.kinds[b] == START:
                    skipped |= 1 << int(p.partner[b])
            if skipped & node.pending:
                return None
        d, slot = self._append(node, a)
        if d is None:
            return None
        open_ = node.open & ~(skipped | (1 << a))
        props = (node.props & ~p.delete[a]) | p.add[a]  # delete before add, as PDDL2.1
        rho, one, zero = node.rho, node.one, node.zero
        effects = self.del_list[a] or self.add_list[a]
        if effects or a in self.psi:
            rho = list(rho)
            for i in self.del_list[a]:
                rho[i] = 0.0
            for i in self.add_list[a]:
                rho[i] = 1.0
            zero = (zero | p.delete[a]) & ~p.add[a]
            one = (one & ~p.delete[a]) | p.add[a]
            for prop, prob in self.psi.get(a, {}).items():
                rho[prop] = prob
                bit = 1 << prop
                one = one | bit if prob == 1.0 else one & ~bit
                zero = zero | bit if prob == 0.0 else zero & ~bit
        values = node.values
        if p.snaps is not None and p.snaps[a] is not None and p.snaps[a].num_eff:
            values = p.snaps[a].apply_values(values)
        pending = node.pending
        recheck = 0
        changed = p.add[a] | p.delete[a]
        for prop in self.psi.get(a, {}):
            changed |= 1 << prop
        watchers = p.prop_watchers
        for i in _bits_of(changed):
            recheck |= watchers.get(i, 0)
        for f in p.writes[a]:
            recheck |= p.fluent_watchers.get(f, 0)
        if p.kinds[a] == START:
            end = int(p.partner[a])
            pending |= 1 << end
            recheck |= 1 << end
        elif p.kinds[a] == END:
            pending &= ~(1 << a)
        if node.valid is None:
            self.valid_nodes(node)
        paid = node.paid | ((p.pos[a] | p.neg[a]) & ~(node.one | node.zero))
        out = _Node(node.seq + (a,), open_, props, rho, one, zero, values, pending,
                    node.q * q, d, slot, node.valid, recheck, paid)
        if self.lookahead and not (self._ends_can_follow(out) and (
                not self.needed_check or self._needed_can_follow(out))):
            return None
        return out

    def _needed(self, node: _Node) -> int:
        """Open nodes every goal below ``node`` appends (a bitset; -1: the goal cannot be
        reached at all): the pending ends, the only open adder of a goal proposition P lacks
        (none: -1), the partner of a needed node when it is open (an end needs its start
        executing, a start's end must follow it), without skipping the open nodes the plan
        orders before a needed node (no choice may skip them), and without ``psi`` the only
        other open adder of a proposition with belief 0 that a needed node has a condition on
        (the only deleter for a condition "not p" with belief 1; none: -1): VALIDNODES gives
        that node q = 0 until some node sets the belief, and only effects do. Such an adder
        must come before the node that needs it: those pairs are left in ``self._before``."""
        p = self.p
        open_ = node.open
        needed = node.pending
        before = self._before
        before.clear()
        adders = self._adders()
        x = p.goal_pos & ~node.props
        while x:
            low = x & -x
            x ^= low
            by = adders[low.bit_length() - 1] & open_
            if not by:
                return -1
            if not by & (by - 1):
                needed |= by
        deleters = self._deleters()
        exact = not self.psi  # without psi a belief changes only by effects, to 0 or 1
        todo = needed
        while todo:
            low = todo & -todo
            todo ^= low
            e = low.bit_length() - 1
            more = 1 << int(p.partner[e]) if p.partner[e] > 0 else 0
            if not self.skip:
                more |= p.pred[e]
            if exact:  # a condition with belief 0 (1 for "not p") needs an adder (deleter)
                for bits, makers in ((p.pos[e] & node.zero, adders),
                                     (p.neg[e] & node.one, deleters)):
                    while bits:
                        lowest = bits & -bits
                        bits ^= lowest
                        by = makers[lowest.bit_length() - 1] & open_ & ~low
                        if not by:
                            return -1
                        if not by & (by - 1):
                            more |= by
                            before.append((by.bit_length() - 1, e))
            more &= open_ & ~needed
            needed |= more
            todo |= more
        return needed

    def _adders(self) -> List[int]:
        """Per proposition, the bitset of the nodes that add it."""
        if self._adders_of is None:
            self._adders_of = self._by_prop(self.add_list)
        return self._adders_of

    def _deleters(self) -> List[int]:
        """Per proposition, the bitset of the nodes that delete it and do not add it."""
        if self._deleters_of is None:
            p = self.p
            self._deleters_of = self._by_prop(
                [_bits_of(p.delete[a] & ~p.add[a]) for a in range(p.num_nodes)])
        return self._deleters_of

    def _by_prop(self, lists) -> List[int]:
        out = [0] * len(self.state.rho)
        for a in range(1, self.p.num_nodes):
            for i in lists[a]:
                out[i] |= 1 << a
        return out

    def _needed_can_follow(self, node: _Node) -> bool:
        """Whether the nodes of :meth:`_needed` can all come after F together.

        Every valid order below ``node`` appends each of them after F, so its network has the
        constraints of F (its order included), the POP's edges among F and those nodes, each
        of them no earlier than F's last node (plus the order epsilon), the only adder of a
        belief a needed node's condition waits for no later than that node (the pairs of
        :meth:`_needed`, again plus the epsilon) and the unary bounds from the plan start and
        the executed nodes; if these are inconsistent (their least solution,
        :func:`_least_solution_fails`), no order below ``node`` is valid."""
        needed = self._needed(node)
        if needed < 0:
            return False
        if not needed & ~node.pending:
            return True  # nothing beyond the pending ends, which _ends_can_follow checked
        if self._lb_array is None:
            self._lb_array = np.array(self.lb, dtype=np.float64)
            self._ub_array = np.array(self.ub, dtype=np.float64)
        seq = np.array(node.seq, dtype=np.int64)
        later = np.array(_bits_of(needed), dtype=np.int64)
        before = np.array(self._before, dtype=np.int64).reshape(-1, 2)
        return not _least_solution_fails(self.p.weights, self._lb_array, self._ub_array, seq,
                                         np.array(node.d, dtype=np.float64), later, before,
                                         self.order_epsilon)

    def _ends_can_follow(self, node: _Node) -> bool:
        """Whether the end of every executing action could be appended to F now (the
        lookahead of :func:`best_order`).

        Every goal of the search below ``node`` appends each pending end ``e``: the goal
        test requires no action executing, and an end is never skipped (neither rule lets a
        choice skip the end of an executing action). Appending ``e`` after more nodes ``X``
        only adds constraints: the network of ``F + X + e`` has every edge of ``F + e``'s
        (both node sets' edges of the POP) and its order implies ``F``'s last node before
        ``e``. So if ``F + e`` is inconsistent now, no order extending F is valid, and the
        node can be dropped without changing what the search returns (it has no goal below).
        """
        x = node.pending
        while x:
            low = x & -x
            x ^= low
            if self._append(node, low.bit_length() - 1)[0] is None:
                return False
        return True

    def _append(self, node: _Node, a: int):
        """Appends ``a`` to F and re-establishes the earliest schedule of F.

        Every constraint is a difference ``t(y) >= t(x) + c`` (an upper bound
        ``t(v) - t(u) <= ub`` is ``t(u) >= t(v) - ub``); F is consistent iff the least
        solution above the nodes' lower bounds exists and respects their upper bounds (from the
        plan start and the executed nodes, whose times are fixed). The least solution is kept
        per search node (``node.d``: times by slot) and repaired by label correction when a
        node joins; a variable raised more often than there are variables means a positive
        cycle (Bellman-Ford). Returns (times, slots) or (None, None).
        """
        times, slot = node.d, node.slot
        p = self.p
        k = len(times)  # slots 0..k-1 hold F in order
        t_a = self.lb[a]
        if k:
            t_a = max(t_a, times[k - 1] + self.order_epsilon)
        for m, w in p.out_edges[a]:  # t(m) - t(a) <= w  ->  t(a) >= t(m) - w
            s = slot[m]
            if s >= 0 and times[s] - w > t_a:
                t_a = times[s] - w
        if t_a > self.ub[a] + 1e-9:
            return None, None
        times = times + [t_a]
        slot = list(slot)
        slot[a] = k
        seq = node.seq + (a,)
        work = [a]
        raised: Dict[int, int] = {}
        while work:
            x = work.pop()
            t_x = times[slot[x]]
            for y, w in p.in_edges[x]:  # t(x) - t(y) <= w  ->  t(y) >= t(x) - w
                s = slot[y]
                if s >= 0 and t_x - w > times[s] + 1e-12:
                    if not self._raise(times, s, t_x - w, y, raised, k, work):
                        return None, None
            s_next = slot[x] + 1
            if s_next <= k and t_x + self.order_epsilon > times[s_next] + 1e-12:
                y = seq[s_next]
                if not self._raise(times, s_next, t_x + self.order_epsilon, y, raised, k, work):
                    return None, None
        return times, slot

    def _raise(self, times, s, value, y, raised, k, work) -> bool:
        if value > self.ub[y] + 1e-9:
            return False
        count = raised.get(y, 0) + 1
        if count > k + 1:
            return False  # a positive cycle
        raised[y] = count
        times[s] = value
        work.append(y)
        return True


@njit(cache=True)
def _least_solution_fails(w, lb, ub, seq, times, later, before, eps) -> bool:
    """Whether the network of :meth:`OrderSearch._needed_can_follow` is inconsistent.

    Variables: F (``seq``, in order, its least solution ``times`` as the starting point) and
    the nodes ``later``, unordered among themselves, each at least ``eps`` after F's last
    node. Constraints ``t(y) >= t(x) - w[y, x]`` for the POP's edges among them,
    ``t(v) >= t(u) + eps`` for the rows ``(u, v)`` of ``before``, ``lb`` and ``ub`` per
    node. Label correction with a FIFO queue from values below the least solution (F's own
    least solution, ``lb`` and F's last node for the others): a value above its ``ub`` (by
    more than 1e-9) or a node queued more often than there are variables (a positive cycle:
    first-in-first-out correction queues each node at most once per round of Bellman-Ford)
    proves it inconsistent.
    """
    k = seq.shape[0]
    m = k + later.shape[0]
    nodes = np.empty(m, dtype=np.int64)
    index = np.full(w.shape[0], -1, dtype=np.int64)  # node -> its variable
    t = np.empty(m, dtype=np.float64)
    for i in range(k):
        nodes[i] = seq[i]
        t[i] = times[i]
    last = times[k - 1] + eps if k else -np.inf
    for j in range(later.shape[0]):
        e = later[j]
        nodes[k + j] = e
        t[k + j] = max(lb[e], last)
        if t[k + j] > ub[e] + 1e-9:
            return True
    for i in range(m):
        index[nodes[i]] = i
    queue = np.empty(m + 1, dtype=np.int64)  # a ring: each variable is queued at most once
    queued = np.ones(m, dtype=np.bool_)
    count = np.ones(m, dtype=np.int64)
    ring = np.zeros(2, dtype=np.int64)  # head, size
    for i in range(m):  # every variable once: F's constraints on the later nodes too
        queue[i] = i
    ring[1] = m
    while ring[1]:
        i = queue[ring[0]]
        ring[0] = (ring[0] + 1) % (m + 1)
        ring[1] -= 1
        queued[i] = False
        x = nodes[i]
        t_x = t[i]
        for j in range(m):  # t(x) - t(y) <= w[y, x]  ->  t(y) >= t(x) - w[y, x]
            c = w[nodes[j], x]
            if j != i and c != np.inf and _lift(j, t_x - c, t, ub, nodes, queue, queued,
                                                count, ring):
                return True
        # the order: F's next node, or after F's last every later node
        lo, hi = (i + 1, i + 2) if i < k - 1 else ((k, m) if i == k - 1 else (0, 0))
        for j in range(lo, hi):
            if _lift(j, t_x + eps, t, ub, nodes, queue, queued, count, ring):
                return True
        for r in range(before.shape[0]):
            if before[r, 0] == x and _lift(index[before[r, 1]], t_x + eps, t, ub, nodes,
                                           queue, queued, count, ring):
                return True
    return False


@njit(cache=True)
def _lift(j, value, t, ub, nodes, queue, queued, count, ring) -> bool:
    """Raises variable ``j`` of :func:`_least_solution_fails` to ``value`` if that is higher
    (by more than 1e-12) and queues it; True when that proves the network inconsistent."""
    if not value > t[j] + 1e-12:
        return False
    if value > ub[nodes[j]] + 1e-9:
        return True
    t[j] = value
    if not queued[j]:
        m = t.shape[0]
        count[j] += 1
        if count[j] > m + 2:
            return True
        queued[j] = True
        queue[(ring[0] + ring[1]) % (m + 1)] = j
        ring[1] += 1
    return False


def _landmark_cache(problem: OrderProblem) -> dict:
    """The problem's landmark cache (created for problems unpickled from older versions)."""
    cache = problem.__dict__.get("landmark_cache")
    if cache is None:
        cache = problem.landmark_cache = {}
    return cache


class _TaskEncoding:
    """The over-approximated task of :meth:`OrderSearch.landmarks` as arrays for
    :func:`_h2_pairs`: facts, the plan's nodes as actions, the goal; the initial facts come
    from the state (:meth:`initial`). Built once per problem and skipping rule.

    Facts: both literals ``p`` and ``not p`` of the propositions some node has a condition on
    (true while the belief allows them: ``rho > 0``, ``rho < 1``; both while uncertain); both
    goal literals of P; per end node "its action is executing" and its complement (a start
    adds it, its end deletes it); per node "available" (not yet done or skipped; a node needs
    it and deletes it: each node happens once); without skipping, per node "done". An
    effect on ``p`` adds the literals it makes true and deletes the others (delete before add,
    as the search). A node ``a`` needs "not executing" of every end node ``b`` the plan orders
    before it: choosing ``a`` would skip ``b``, not valid while ``b``'s action executes. With
    skipping, ``a`` makes the nodes ordered before it unavailable; without, it needs them
    done. (The search also skips the end of a skipped start, but only when that start is
    still open, a condition STRIPS cannot state: the end of a start ordered before ``a`` stays
    available, an over-approximation. It cannot happen anyway while its action is not
    executing, which a skipped start never made it.)
    """

    def __init__(self, p: OrderProblem, skip: bool):
        n = p.num_nodes
        nodes = sorted(range(1, n), key=p.tie_rank.__getitem__)
        conditioned = 0
        for a in nodes:
            conditioned |= p.pos[a] | p.neg[a]
        blocks = _FactBlocks(p, _bits_of(conditioned), _bits_of(p.goal_pos | p.goal_neg), skip)
        self.kind, self.index = blocks.kind, blocks.index
        self.n_facts = len(self.kind) + 1  # the last: "the proposition tested is certain"
        self.nodes = np.array(nodes, dtype=np.int64)
        pred = np.array([_bool_bits(p.pred[a], n) for a in range(n)]).reshape(n, n)
        actions = _Actions(p, self.nodes, pred[self.nodes], _LiteralRows(blocks, p, nodes))
        pre = actions.conditions(blocks, skip)
        adds, dels = actions.effects(blocks, skip)
        self.pre_csr = _csr_of_pairs(pre, len(nodes))
        self.add_csr = _csr_of_pairs(adds, len(nodes))
        self.del_csr = _csr_of_pairs(dels, len(nodes))
        goal_pos = np.array(_bits_of(p.goal_pos), dtype=np.int64)
        goal_neg = np.array(_bits_of(p.goal_neg), dtype=np.int64)
        self.goal = np.concatenate((blocks.literals(2, goal_pos), blocks.literals(3, goal_neg)))
        self._pairs = blocks.pairs
        self._conditions_on = _NodeBits(p.pos, p.neg, nodes)
        self._effects_on = _NodeBits(p.add, p.delete, nodes)

    def initial(self, search: "OrderSearch", one: int, zero: int) -> np.ndarray:
        """The initial facts of the state of ``search`` (an end node whose action neither
        executes nor can start is not available)."""
        p = search.p
        n_props = len(search.state.rho)
        n = p.num_nodes
        one_b, zero_b = _bool_bits(one, n_props), _bool_bits(zero, n_props)
        props = _bool_bits(search.state.props, n_props)
        pending, open_ = _bool_bits(search.root_pending, n), _bool_bits(search.root_open, n)
        partner_open = open_[np.maximum(p.partner, 0)] & (p.partner >= 0)
        available = open_ & ((p.kinds != END) | pending | partner_open)
        kind, index = self.kind, self.index
        value = np.zeros(len(kind), dtype=bool)
        for k, true in enumerate((~zero_b, ~one_b, props, ~props, pending, ~pending, available,
                                  ~open_)):
            mask = kind == k
            value[mask] = true[index[mask]]
        return np.flatnonzero(value).astype(np.int64)

    def complement(self, one: int, zero: int, n_props: int) -> np.ndarray:
        """Per fact its complement (-1: none): literals of propositions certain now (they
        stay certain without ``psi``), goal literals, executing and not."""
        out = np.full(self.n_facts, -1, dtype=np.int64)
        f, g = self._pairs[:, 0], self._pairs[:, 1]
        certain = _bool_bits(one | zero, n_props)
        keep = self.kind[f] != 0
        keep[~keep] = certain[self.index[f[~keep]]]
        out[f[keep]], out[g[keep]] = g[keep], f[keep]
        return out

    def goal_reachable_without_paying(self, prop: int, init: np.ndarray,
                                      complement: np.ndarray) -> bool:
        """Whether h^2 and the counts of :func:`_refuted` leave the goal reachable when the
        nodes with a condition on ``prop`` need the fact "prop is certain", which the nodes
        with an effect on it add."""
        certain = self.n_facts - 1
        gate_pre = np.where(self._conditions_on[prop], certain, -1)
        gate_add = np.where(self._effects_on[prop], certain, -1)
        reach = _h2_pairs(self.n_facts, init, *self.pre_csr, gate_pre, *self.add_csr,
                          gate_add, *self.del_csr)
        return not _refuted(reach, init, self.goal, *self.pre_csr, gate_pre, *self.add_csr,
                            gate_add, *self.del_csr, complement)


#: (action rows, literal ids): one block of the encoding's conditions or effects
_Pairs = Tuple[np.ndarray, np.ndarray]


class _Actions:
    """The conditions and effects of the encoding's actions (the plan's nodes ``rows``) as
    lists of (action index, fact id) arrays, for :func:`_csr_of_pairs`. ``before[k, b]``:
    node ``b`` is ordered before the ``k``-th action."""

    def __init__(self, p: OrderProblem, rows: np.ndarray, before: np.ndarray,
                 lit: "_LiteralRows"):
        n = p.num_nodes
        self.rows, self.before, self.lit = rows, before, lit
        self.is_end, self.is_start = p.kinds[:n] == END, p.kinds[:n] == START
        self.partner = p.partner
        index = np.arange(len(rows))
        self.all = index
        self.ends, self.starts = index[self.is_end[rows]], index[self.is_start[rows]]

    def conditions(self, blocks: "_FactBlocks", skip: bool) -> List[_Pairs]:
        """Condition literals; an end node its action executing; itself available; every end
        node before it not executing; without skipping every node before it done."""
        lit, rows, ends = self.lit, self.rows, self.ends
        pre = [lit(0, "pos"), lit(1, "neg"), (ends, blocks.executing[rows[ends]]),
               (self.all, blocks.available[rows]),
               _pairs_of(self.before & self.is_end, blocks.idle)]
        if not skip:
            pre.append(_pairs_of(self.before, blocks.done))
        return pre

    def effects(self, blocks: "_FactBlocks", skip: bool) -> Tuple[List[_Pairs], List[_Pairs]]:
        """(adds, deletes): literals (delete before add); a start makes its action executing,
        an end not; a node is no longer available, nor with skipping are the nodes ordered
        before it; without skipping it is done."""
        lit, rows, starts, ends = self.lit, self.rows, self.starts, self.ends
        adds = [lit(0, "add"), lit(2, "add"), lit(1, "kept"), lit(3, "kept"),
                (starts, blocks.executing[self.partner[rows[starts]]]),
                (ends, blocks.idle[rows[ends]])]
        dels = [lit(1, "add"), lit(3, "add"), lit(0, "kept"), lit(2, "kept"),
                (self.all, blocks.available[rows]),
                (starts, blocks.idle[self.partner[rows[starts]]]),
                (ends, blocks.executing[rows[ends]])]
        if skip:
            dels.append(_pairs_of(self.before, blocks.available))
        else:
            adds.append((self.all, blocks.done[rows]))
        return adds, dels


class _FactBlocks:
    """The fact ids of :class:`_TaskEncoding`, in blocks: kinds 0/1 (condition literals
    ``p``/``not p``), 2/3 (goal literals), 4/5 (per end node: executing/not), 6 (per node:
    available), 7 (per node: done, without skipping only). ``kind[f]``/``index[f]`` give a
    fact's kind and its proposition or node; ``pairs`` the complementary pairs (k, k + 1)."""

    def __init__(self, p: OrderProblem, conditioned: List[int], goal_props: List[int],
                 skip: bool):
        n = p.num_nodes
        kind: List[int] = []
        index: List[int] = []
        n_props = max(conditioned + goal_props, default=-1) + 1
        self.table = np.full((4, n_props + 1), -1, dtype=np.int64)  # [kind, prop] -> id
        for first, props in ((0, conditioned), (2, goal_props)):
            for i in props:
                for k in (first, first + 1):
                    self.table[k, i] = len(kind)
                    kind.append(k)
                    index.append(i)
        self.executing = np.full(n, -1, dtype=np.int64)
        self.idle = np.full(n, -1, dtype=np.int64)
        for a in range(1, n):
            if p.kinds[a] == END:
                self.executing[a], self.idle[a] = len(kind), len(kind) + 1
                kind += [4, 5]
                index += [a, a]
        self.available = np.arange(len(kind), len(kind) + n, dtype=np.int64)
        kind += [6] * n
        index += list(range(n))
        self.done = np.arange(len(kind), len(kind) + n, dtype=np.int64)
        if not skip:
            kind += [7] * n
            index += list(range(n))
        self.kind = np.array(kind, dtype=np.int64)
        self.index = np.array(index, dtype=np.int64)
        firsts = np.flatnonzero(np.isin(self.kind, (0, 2, 4)))
        self.pairs = np.stack((firsts, firsts + 1), axis=1)
        self.none = np.zeros(0, dtype=np.int64)

    def literals(self, kind: int, props: np.ndarray) -> np.ndarray:
        """The ids of the literals of ``kind`` of ``props`` (indices) that have one."""
        row = self.table[kind]
        ids = row[np.minimum(props, len(row) - 1)]
        return ids[ids >= 0]


class _LiteralRows:
    """``(kind, which)`` -> (action rows, literal ids) of the propositions of the actions'
    ``which`` ("pos", "neg", "add", or "kept": deleted and not added) as literals of
    ``kind``, for :func:`_csr_of_pairs`."""

    def __init__(self, blocks: _FactBlocks, p: OrderProblem, nodes: List[int]):
        self._blocks = blocks
        kept = []
        for a in nodes:
            if p.delete[a] & p.add[a]:  # delete before add
                kept.append(np.array(_bits_of(p.delete[a] & ~p.add[a]), dtype=np.int64))
            else:
                kept.append(p.del_idx[a])
        self._props = {}
        for which, lists in (("pos", [p.pos_idx[a] for a in nodes]),
                             ("neg", [p.neg_idx[a] for a in nodes]),
                             ("add", [p.add_idx[a] for a in nodes]), ("kept", kept)):
            counts = [len(x) for x in lists]
            flat = np.concatenate(lists) if lists else np.zeros(0, dtype=np.int64)
            self._props[which] = (np.repeat(np.arange(len(nodes)), counts),
                                  flat.astype(np.int64))

    def __call__(self, kind: int, which: str) -> Tuple[np.ndarray, np.ndarray]:
        rows, props = self._props[which]
        table = self._blocks.table[kind]
        ids = table[np.minimum(props, len(table) - 1)]
        keep = ids >= 0
        return rows[keep], ids[keep]


def _pairs_of(matrix: np.ndarray, ids: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(rows, ids[columns]) of the true entries of a bool matrix."""
    rows, cols = np.nonzero(matrix)
    return rows, ids[cols]


def _csr_of_pairs(parts, n_rows: int) -> Tuple[np.ndarray, np.ndarray]:
    """Compressed rows from (row, value) arrays: row ``r`` holds its values in part order."""
    rows = np.concatenate([r for r, _ in parts]).astype(np.int64)
    values = np.concatenate([v for _, v in parts]).astype(np.int64)
    order = np.argsort(rows, kind="stable")
    ptr = np.zeros(n_rows + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(np.bincount(rows, minlength=n_rows))
    return ptr, values[order]


def _bool_bits(bits: int, n: int) -> np.ndarray:
    """A Python-int bitset as a bool array of length ``n``."""
    raw = np.frombuffer(bits.to_bytes((n + 7) // 8 or 1, "little"), dtype=np.uint8)
    return np.unpackbits(raw, bitorder="little")[:n].astype(bool)


class _NodeBits:
    """``[prop]`` -> bool array over the encoding's actions: the nodes whose ``first`` or
    ``second`` bitset has ``prop``."""

    def __init__(self, first: List[int], second: List[int], nodes: List[int]):
        self._rows: Dict[int, List[int]] = {}
        for k, a in enumerate(nodes):
            for i in _bits_of(first[a] | second[a]):
                self._rows.setdefault(i, []).append(k)
        self._n = len(nodes)

    def __getitem__(self, prop: int) -> np.ndarray:
        out = np.zeros(self._n, dtype=bool)
        out[self._rows.get(prop, [])] = True
        return out


# the index of a power of two by a table lookup (de Bruijn multiplication)
_DEBRUIJN = np.uint64(0x022FDD63CC95386D)
_DEBRUIJN_INDEX = np.zeros(64, dtype=np.int64)
_DEBRUIJN_INDEX[[((0x022FDD63CC95386D << i) & (2 ** 64 - 1)) >> 58 for i in range(64)]] = \
    np.arange(64)


@njit(cache=True)
def _set_bit(words, f):
    words[f >> 6] |= np.uint64(1) << np.uint64(f & 63)


@njit(cache=True)
def _has_bit(words, f) -> bool:
    return (words[f >> 6] >> np.uint64(f & 63)) & np.uint64(1) != 0


@njit(cache=True)
def _with_extra(ptr, idx, extra):
    """Compressed rows with ``extra[r]`` appended to row ``r`` where it is not -1."""
    n = ptr.shape[0] - 1
    out_ptr = np.zeros(n + 1, dtype=np.int64)
    out_idx = np.empty(idx.shape[0] + n, dtype=np.int64)
    k = 0
    for r in range(n):
        for j in range(ptr[r], ptr[r + 1]):
            out_idx[k] = idx[j]
            k += 1
        if extra[r] >= 0:
            out_idx[k] = extra[r]
            k += 1
        out_ptr[r + 1] = k
    return out_ptr, out_idx[:k]


@njit(cache=True)
def _h2_pairs(n_facts, init, pre_ptr, pre_idx, gate_pre, add_ptr, add_idx, gate_add, del_ptr,
              del_idx):
    """The pairs of facts that h^2 (Haslum & Geffner 2000) finds reachable together.

    ``reach[f]`` is the bitset of facts ``g`` such that the pair {f, g} may hold together
    (``f`` itself: ``f`` may hold). Starting from the initial pairs, an action whose
    conditions are pairwise reachable adds the pairs of its add effects, with each other and
    with every fact that is reachable with all its conditions and that it does not delete;
    until nothing changes. Every pair of facts some reachable state holds is found (by
    induction on the states' depth): a pair left out holds in no reachable state. Actions
    are re-evaluated only when the rows of their conditions changed. ``gate_pre[a]`` and
    ``gate_add[a]`` (-1: none) are one more condition and add effect of action ``a``.
    """
    pre_ptr, pre_idx = _with_extra(pre_ptr, pre_idx, gate_pre)
    add_ptr, add_idx = _with_extra(add_ptr, add_idx, gate_add)
    n_words = (n_facts + 63) >> 6
    n_actions = pre_ptr.shape[0] - 1
    reach = np.zeros((n_facts, n_words), dtype=np.uint64)
    held = np.zeros(n_words, dtype=np.uint64)  # facts that may hold
    for f in init:
        _set_bit(held, f)
    for f in init:
        reach[f, :] = held
    add_words = np.zeros((n_actions, n_words), dtype=np.uint64)
    del_words = np.zeros((n_actions, n_words), dtype=np.uint64)
    for a in range(n_actions):
        for k in range(add_ptr[a], add_ptr[a + 1]):
            _set_bit(add_words[a], add_idx[k])
        for k in range(del_ptr[a], del_ptr[a + 1]):
            _set_bit(del_words[a], del_idx[k])
    stamp = np.zeros(n_facts, dtype=np.int64)   # the sweep that last changed a row
    seen = np.full(n_actions, -1, dtype=np.int64)  # the sweep that last evaluated an action
    compat = np.empty(n_words, dtype=np.uint64)
    sweep = 0
    changed = True
    while changed:
        changed = False
        sweep += 1
        for a in range(n_actions):
            lo, hi = pre_ptr[a], pre_ptr[a + 1]
            if hi > lo:
                fresh = False
                for k in range(lo, hi):
                    if stamp[pre_idx[k]] >= seen[a]:
                        fresh = True
                        break
                if not fresh:
                    continue
            seen[a] = sweep
            compat[:] = held
            for k in range(lo, hi):
                f = pre_idx[k]
                for w in range(n_words):
                    compat[w] &= reach[f, w]
            ok = True
            for k in range(lo, hi):
                if not _has_bit(compat, pre_idx[k]):
                    ok = False
                    break
            if not ok:
                continue
            for w in range(n_words):
                compat[w] &= ~del_words[a, w]  # facts that hold on beside the effects
            for k in range(add_ptr[a], add_ptr[a + 1]):
                f = add_idx[k]
                if not _has_bit(held, f):
                    _set_bit(held, f)
                    changed = True
                for w in range(n_words):
                    v = reach[f, w] | compat[w] | add_words[a, w]
                    if v != reach[f, w]:
                        reach[f, w] = v
                        stamp[f] = sweep
                        changed = True
            for w in range(n_words):
                rest = compat[w] & ~add_words[a, w]
                while rest:
                    low = rest & (~rest + np.uint64(1))
                    rest ^= low
                    g = w * 64 + _DEBRUIJN_INDEX[(low * _DEBRUIJN) >> np.uint64(58)]
                    for w2 in range(n_words):
                        v = reach[g, w2] | add_words[a, w2]
                        if v != reach[g, w2]:
                            reach[g, w2] = v
                            stamp[g] = sweep
                            changed = True
    return reach


@njit(cache=True)
def _refuted(reach, init, goal, pre_ptr, pre_idx, gate_pre, add_ptr, add_idx, gate_add,
             del_ptr, del_idx, complement) -> bool:
    """Whether the h^2 pairs ``reach`` prove that no order reaches the goal.

    Either a pair of goal facts is unreachable, or a count fails. Counting: an action whose
    conditions are not pairwise reachable never happens; a fact false initially that the goal
    or a necessary action needs has an adder in every order, so its only possible adder is
    necessary (backchaining from the goal). For a fact ``f`` with a complement (``p`` and
    ``not p`` of a certain proposition, an action executing or not), ``f`` flips from false to
    true at most once per possible adder (each node happens once), and from true to false at
    most ``init(f)`` times more than that. A necessary action that deletes ``f`` and has a
    condition that never holds together with the complement of ``f`` flips ``f`` from true to
    false; more of them than ``init(f)`` plus the possible adders of ``f`` refute the goal.
    """
    pre_ptr, pre_idx = _with_extra(pre_ptr, pre_idx, gate_pre)
    add_ptr, add_idx = _with_extra(add_ptr, add_idx, gate_add)
    n_facts = reach.shape[0]
    n_actions = pre_ptr.shape[0] - 1
    for i in range(goal.shape[0]):
        for j in range(i, goal.shape[0]):
            if not _has_bit(reach[goal[i]], goal[j]):
                return True
    is_init = np.zeros(n_facts, dtype=np.bool_)
    for f in init:
        is_init[f] = True
    live = np.zeros(n_actions, dtype=np.bool_)
    for a in range(n_actions):
        ok = True
        for k in range(pre_ptr[a], pre_ptr[a + 1]):
            for m in range(k, pre_ptr[a + 1]):
                if not _has_bit(reach[pre_idx[k]], pre_idx[m]):
                    ok = False
        live[a] = ok
    adders = np.zeros(n_facts, dtype=np.int64)
    only_adder = np.full(n_facts, -1, dtype=np.int64)
    for a in range(n_actions):
        if live[a]:
            for k in range(add_ptr[a], add_ptr[a + 1]):
                adders[add_idx[k]] += 1
                only_adder[add_idx[k]] = a
    needed = np.zeros(n_facts, dtype=np.bool_)
    necessary = np.zeros(n_actions, dtype=np.bool_)
    stack = []
    for f in goal:
        if not is_init[f] and not needed[f]:
            needed[f] = True
            stack.append(f)
    while stack:
        f = stack.pop()
        if adders[f] == 0:
            return True
        if adders[f] == 1 and not necessary[only_adder[f]]:
            a = only_adder[f]
            necessary[a] = True
            for k in range(pre_ptr[a], pre_ptr[a + 1]):
                q = pre_idx[k]
                if not is_init[q] and not needed[q]:
                    needed[q] = True
                    stack.append(q)
    downs = np.zeros(n_facts, dtype=np.int64)
    for a in range(n_actions):
        if not necessary[a]:
            continue
        for k in range(del_ptr[a], del_ptr[a + 1]):
            f = del_idx[k]
            c = complement[f]
            if c < 0:
                continue
            held = False
            for m in range(pre_ptr[a], pre_ptr[a + 1]):
                q = pre_idx[m]
                if q == f or not _has_bit(reach[q], c):
                    held = True
                    break
            if held:
                downs[f] += 1
    for f in range(n_facts):
        if downs[f] > adders[f] + (1 if is_init[f] else 0):
            return True
    return False


def generate_plans(problem: OrderProblem, state: OrderState, *, cap: Optional[int] = None,
                   max_seconds: Optional[float] = None, threshold: float = 0.0, psi=None,
                   goal_uses_rho: bool = False, order_epsilon: float = 0.0,
                   skip: bool = True) -> OrderSet:
    """Algorithm 1 (GENERATEPLANS): every valid total order from ``state`` with its Q.

    ``cap`` stops the enumeration after that many orders, ``max_seconds`` after that much
    time; ``complete`` is then False.
    """
    stop_at = None if max_seconds is None else time.perf_counter() + max_seconds
    search = OrderSearch(problem, state, threshold, psi, goal_uses_rho, order_epsilon, skip)
    orders: List[Order] = []
    expanded = 0
    complete = True

    def order_nodes(node: _Node) -> bool:  # returns False to stop at the cap
        nonlocal expanded, complete
        expanded += 1
        if stop_at is not None and expanded % 64 == 0 and time.perf_counter() > stop_at:
            complete = False
            return False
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


def rank(q: float) -> float:
    """Q rounded to 10 significant digits: the precision at which orders are compared (the
    same factors multiplied in another order differ in the last bits)."""
    if q <= 0.0:
        return 0.0
    return round(q, 9 - math.floor(math.log10(q)))


def tie_key(nodes: Sequence[int], problem: Optional["OrderProblem"] = None,
            tie_rank: Optional[Sequence[int]] = None) -> Tuple[int, ...]:
    """What ties between orders of equal Q compare: the nodes' ranks (``tie_rank``, by default
    the plan's schedule: planned time, then node id, so that the plan's own order wins); node
    ids without either."""
    ranks = tie_rank if tie_rank is not None else (
        problem.tie_rank if problem is not None else None)
    if ranks is None:
        return tuple(nodes)
    return tuple(ranks[n] for n in nodes)


def argmax_order(orders: Sequence[Order], problem: Optional["OrderProblem"] = None,
                 tie_rank: Optional[Sequence[int]] = None) -> Optional[Order]:
    """Phase 3 over an enumeration: maximum Q (to 10 significant digits, see :func:`rank`),
    ties to the order whose :func:`tie_key` is lexicographically smallest."""
    best = None
    for o in orders:
        if best is None or rank(o.q) > rank(best.q) or (
                rank(o.q) == rank(best.q) and tie_key(o.nodes, problem, tie_rank) <
                tie_key(best.nodes, problem, tie_rank)):
            best = o
    return best


@dataclass
class BestOrder:
    """The max-probability order (None: no valid order, or the search was stopped)."""

    order: Optional[Order]
    expanded: int
    complete: bool = True  # False when max_expansions / max_seconds stopped the search

    @property
    def first(self) -> Optional[int]:
        return None if self.order is None else self.order.first


def best_order(problem: OrderProblem, state: OrderState, *, threshold: float = 0.0, psi=None,
               goal_uses_rho: bool = False, order_epsilon: float = 0.0,
               max_expansions: Optional[int] = None,
               max_seconds: Optional[float] = None, skip: bool = True,
               tie_rank: Optional[Sequence[int]] = None, lookahead: bool = True) -> BestOrder:
    """The valid order with maximum Q (and so the node to dispatch), by best-first search.

    Q only decreases along a path (each factor is at most 1), so expanding search nodes by
    decreasing Q, ties by lexicographically smaller F, pops the optimal goal first: the same
    order :func:`argmax_order` picks from the full enumeration. Children are evaluated when
    popped (their Q is known from the parent), so a queued node costs no network copy.

    With uncertain beliefs it is A*: ``f = Q x`` :meth:`OrderSearch.relaxed_bound`, an
    admissible bound on what the rest of the order can still multiply in (per uncertain
    proposition every valid order must pay for, the cheapest factor, unless F paid it; LM-cut
    on the delete relaxation for the other uncertain propositions), so that partial
    orders that cannot beat the optimum are not expanded (lazily: a child is queued with its
    parent's f and re-queued with its own when popped). The lexicographic tie-break argument
    holds for f as for Q. Without uncertainty (or with ``psi``/``goal_uses_rho``) f is Q.
    ``max_expansions``/``max_seconds`` stop the search: ``complete`` is then False.
    ``tie_rank`` replaces the problem's schedule ranks in the tie-break (an executor passes
    ranks by the nodes' expected times now, see ``Executor.tie_rank``).

    ``lookahead`` (default on) drops a search node as soon as the end of an executing action
    can no longer be appended to F (:meth:`OrderSearch._ends_can_follow`): no goal lies below
    it, so the first goal popped, and the answer, are the same as without; the search just
    does not try every interleaving of the nodes that could still come before that end (a
    37-node delivery decision: 5975 expansions, 0.8 s, down to 37), and, once the search has
    expanded more nodes than are open at the root (it backtracks), as soon as the nodes every
    goal below needs cannot all follow F (:meth:`OrderSearch._needed_can_follow`; a
    deadline decision with no valid order: 7.3 million expansions to exhaust, now proved
    after 23). Which nodes are dropped depends on the expansion count only, never on the
    clock, and never changes the answer. Fewer expansions also
    mean that a decision the ``max_expansions`` bound used to stop may now finish (with the
    answer an unbounded search gives).
    """
    stop_at = None if max_seconds is None else time.perf_counter() + max_seconds
    search = OrderSearch(problem, state, threshold, psi, goal_uses_rho, order_epsilon, skip,
                         lookahead)
    # the needed nodes' check pays off once the search backtracks: after more expansions
    # than a dive straight to a goal takes (an effort count, not the clock)
    search.needed_check = False
    patience = bin(search.root_open).count("1") + 1
    informed = not psi and not goal_uses_rho

    def bound(node) -> float:
        """rank(f), f = Q x the relaxed bound nudged up by 1e-12 so that rounding never puts
        it below the Q of an optimal completion; a goal's is rank(Q)."""
        if not informed:
            return rank(node.q)
        h = search.relaxed_bound(node)
        return 0.0 if h == 0.0 else rank(min(node.q, node.q * h * (1.0 + 1e-12)))

    ranks = problem.tie_rank if tie_rank is None else tie_rank
    root = search.root()
    count = itertools.count()  # unique third field: entries never compare nodes
    # entries: (-f, tie key of F, counter, parent, last node, its q, evaluated node or None);
    # parent and node are a _Node or None depending on the entry's kind, which a tuple type
    # cannot tie to the other fields: Any
    heap: List[Tuple[float, Tuple[int, ...], int, Any, int, float, Any]] = [
        (-bound(root), (), next(count), root, -1, 1.0, root)]
    expanded = 0
    while heap:
        neg_f, seq, _, parent, a, q, node = heapq.heappop(heap)
        if a == -2:  # a goal re-queued with its goal probability folded in
            return BestOrder(Order(q, node.seq), expanded)
        if node is None:
            node = search.child(parent, a, q)
            if node is None:
                continue
            f = bound(node)
            if f <= 0.0:
                continue  # the goal is unreachable from here, even relaxed
            if f < -neg_f:  # queued with the parent's optimistic key: re-queue exactly
                heapq.heappush(heap, (-f, seq, next(count), None, a, q, node))
                continue
        expanded += 1
        if lookahead and expanded > patience:
            search.needed_check = True
        if search.goal(node):
            if goal_uses_rho:
                final = node.q * search.goal_probability(node)
                if rank(final) < rank(node.q):  # re-queue with its final probability
                    heapq.heappush(heap, (-rank(final), seq, next(count), None, -2, final,
                                          node))
                    continue
            return BestOrder(Order(node.q, node.seq), expanded)
        if (max_expansions is not None and expanded >= max_expansions) or (
                stop_at is not None and expanded % 64 == 0 and time.perf_counter() > stop_at):
            return BestOrder(None, expanded, complete=False)
        f_node = -neg_f if a >= 0 else bound(node)
        for q_child, b in search.valid_nodes(node):
            # the parent's f bounds the child's from above: an optimistic key until popped
            key = min(f_node, rank(node.q * q_child))
            heapq.heappush(heap, (-key, seq + (ranks[b],), next(count), node, b, q_child, None))
    return BestOrder(None, expanded)
