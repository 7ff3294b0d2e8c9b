"""Simple temporal networks as dense all-pairs shortest-path matrices.

A constraint ``lb <= t(v) - t(u) <= ub`` is two edges of the distance graph: ``u -> v`` with
weight ``ub`` and ``v -> u`` with weight ``-lb``. The network is consistent iff the distance
graph has no negative cycle (Dechter, Meiri & Pearl 1991). Node 0 is the reference (the plan
start, at time 0): ``earliest(n) = -D[n, 0]``, ``latest(n) = D[0, n]``.

:meth:`STN.add_constraint` updates the matrix in O(n^2) (a compiled kernel) instead of
recomputing Floyd-Warshall, which is what fixing an executed node's actual time needs on every
step.
"""

from __future__ import annotations

from typing import Iterable, Tuple

import numpy as np

from ..kernels import floyd_warshall_inplace, stn_add_constraint, stn_fix_pair
from .time_triggered import TIME_TOLERANCE

INF = float("inf")
#: Slack for rounding: times are sums of durations and epsilons (34.003 - 34.002 < 0.001).
TOLERANCE = TIME_TOLERANCE


def floyd_warshall(weights: np.ndarray) -> np.ndarray:
    """All-pairs shortest paths of a dense weight matrix (``inf`` = no edge), O(n^3)."""
    d = np.array(weights, dtype=np.float64, copy=True)
    np.fill_diagonal(d, np.minimum(np.diag(d), 0.0))
    floyd_warshall_inplace(d)
    return d


def weight_matrix(n: int, constraints: Iterable[Tuple[int, int, float, float]]) -> np.ndarray:
    """The distance-graph weights of ``(u, v, lb, ub)`` constraints (parallel edges: minimum)."""
    w = np.full((n, n), INF)
    np.fill_diagonal(w, 0.0)
    for u, v, lb, ub in constraints:
        if ub < w[u, v]:
            w[u, v] = ub
        if -lb < w[v, u]:
            w[v, u] = -lb
    return w


class STN:
    """A simple temporal network kept as its shortest-path matrix.

    Args:
        n: number of nodes (node 0 is the time reference).
        constraints: initial ``(u, v, lb, ub)`` constraints (one Floyd-Warshall).
    """

    def __init__(self, n: int, constraints: Iterable[Tuple[int, int, float, float]] = ()):
        self.n = n
        self.d = floyd_warshall(weight_matrix(n, constraints))
        self.consistent = bool(np.all(np.diag(self.d) >= -TOLERANCE))

    def copy(self) -> "STN":
        other = STN.__new__(STN)
        other.n, other.d, other.consistent = self.n, self.d.copy(), self.consistent
        return other

    def add_constraint(self, u: int, v: int, lb: float, ub: float) -> bool:
        """Adds ``lb <= t(v) - t(u) <= ub``; returns whether the network is still consistent.

        An inconsistent constraint sets ``consistent`` False (the matrix then holds the first
        of its two edges when only the second closes a negative cycle; nothing reads it).
        """
        if not self.consistent:
            return False
        self.consistent = bool(stn_add_constraint(self.d, int(u), int(v), float(lb),
                                                  float(ub), TOLERANCE))
        return self.consistent

    def fix(self, node: int, time: float) -> bool:
        """Fixes ``t(node) = time`` (an executed node's actual time)."""
        return self.add_constraint(0, node, time, time)

    def fix_if_consistent(self, node: int, time: float) -> bool:
        """Fixes ``t(node) = time`` only when that keeps the network consistent (otherwise
        nothing changes); whether it did."""
        return self.would_be_consistent(node, time) and self.fix(node, time)

    def would_be_consistent(self, node: int, time: float) -> bool:
        """Whether ``t(node) = time`` keeps the network consistent (no change made)."""
        return self.consistent and self.earliest(node) <= time + TOLERANCE and \
            time <= self.latest(node) + TOLERANCE

    def earliest(self, node: int) -> float:
        return 0.0 - float(self.d[node, 0])  # not -0.0 when the node may start at 0

    def latest(self, node: int) -> float:
        return float(self.d[0, node])

    def precedes(self, a: int, b: int) -> bool:
        """Whether every solution has ``t(a) < t(b)``."""
        return bool(self.d[b, a] < 0)


def fix_pair(stn: STN, conditional: STN, node: int, time: float) -> bool:
    """``stn.fix(node, time)`` and ``conditional.fix_if_consistent(node, time)`` in one
    compiled call (the executor fixes each executed node in the adaptable POP's network and,
    when it fits, in the plan's); whether ``stn`` is still consistent."""
    stn.consistent, conditional.consistent = stn_fix_pair(
        stn.d, stn.consistent, conditional.d, conditional.consistent, int(node), float(time),
        TOLERANCE)
    return stn.consistent
