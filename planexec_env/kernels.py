"""Compiled kernels of the execution hot path (numba, cached on disk next to this file).

One call per executor state computes every per-node vector a step reads (condition
probabilities, the due sets of the adaptable POP and of the plan, the dispatch mask, the
next earliest start, the trigger conditions); one call fills the observation; one updates the
belief; one tightens an STN. They replace about forty numpy calls a step, each of which cost
more in call overhead than in arithmetic on vectors of a hundred nodes.

The kernels keep numpy's order of floating-point operations, so trajectories are the same as
with the numpy formulation they replace (a fixed-seed trajectory digest checks this).

Numeric condition operators are coded as in :data:`OPS`.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np
from numba import njit

#: comparison codes of ``fluent op constant`` conditions in :func:`plan_vectors`
OPS = {"<=": 0, "<": 1, ">=": 2, ">": 3, "==": 4}


def csr(rows) -> Tuple[np.ndarray, np.ndarray]:
    """Compressed rows ``(ptr, idx)`` of a list of index collections (row ``r`` is
    ``idx[ptr[r]:ptr[r + 1]]``, sorted), the kernels' format for adjacency lists."""
    ptr = np.zeros(len(rows) + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([len(r) for r in rows])
    idx = np.array([i for r in rows for i in sorted(r)], dtype=np.int64)
    return ptr, idx


@njit(cache=True)
def _bit(bitset_bytes, i):
    """Bit ``i`` of a little-endian byte array."""
    return (bitset_bytes[i >> 3] >> (i & 7)) & 1


@njit("boolean(int8[::1], int64[::1], int64[::1], int64)", cache=True)
def _all_happened(status, ptr, idx, i):
    """Whether every node in row ``i`` of a CSR adjacency has happened: it is not pending (a
    start node is executing or done, an end or instant node done). A start that happened
    supports its successors while its action still runs (required concurrency)."""
    for k in range(ptr[i], ptr[i + 1]):
        if status[idx[k]] == 0:
            return False
    return True


@njit("boolean(float64, int64, float64)", cache=True)
def _compare(v, op, c):
    if op == 0:
        return v <= c
    if op == 1:
        return v < c
    if op == 2:
        return v >= c
    if op == 3:
        return v > c
    return v == c


def pack(parts) -> np.ndarray:
    """Several integer arrays as one int64 array: a header of ``len(parts) + 1`` offsets,
    then each part flattened. Part ``k`` is ``_part(packed, k)``. A kernel call pays for
    every array argument it unboxes (about as much as a small kernel's work), so the
    per-plan tables travel as one array."""
    sizes = [int(np.size(p)) for p in parts]
    offsets = len(parts) + 1 + np.concatenate([[0], np.cumsum(sizes, dtype=np.int64)])
    return np.concatenate([offsets.astype(np.int64)] +
                          [np.ravel(p).astype(np.int64) for p in parts])


@njit("int64[::1](int64[::1], int64)", cache=True)
def _part(packed, k):
    return packed[packed[k]:packed[k + 1]]


#: the rows of :func:`plan_vectors`' ``flags``: four outputs, then one input
FLAG_ROWS = ("due", "due_plan", "mask", "false_due", "general_false")


def plan_tables(startlike, pop_ptr, pop_idx, plan_ptr, plan_idx, pos, neg, num_node,
                num_fluent, num_op) -> np.ndarray:
    """The per-plan tables of :func:`plan_vectors` packed: ``startlike`` per node, the CSR
    predecessor lists of the adaptable POP and of the plan (causal links included), ``pos``
    and ``neg`` (n, width) indices into ``padded`` of each node's positive and negative
    conditions, and the ``fluent op constant`` conditions (node, fluent, :data:`OPS` code;
    their constants go separately, as floats)."""
    return pack([startlike, pop_ptr, pop_idx, plan_ptr, plan_idx, pos, neg, num_node,
                 num_fluent, num_op])


@njit(cache=True)
def plan_vectors(status, tables, padded, values, num_const, d_pop, d_plan, q, flags,
                 pop_consistent, plan_consistent, now, threshold, tol):
    """Fills, per node: ``q`` (joint belief of its conditions, 0 where a numeric condition
    is false or ``general_false`` is set) and the rows of ``flags`` (:data:`FLAG_ROWS`):
    ``due``/``due_plan`` (pending start/instant whose adaptable-POP / plan predecessors have
    happened: an executing action's start counts), ``mask`` (due, temporally startable now, ``q >
    threshold``; not yet the running-action exclusions) and ``false_due`` (due in the plan, its time
    come, ``q <= threshold``: trigger 2). ``tables`` is :func:`plan_tables`.

    Returns ``(next_start, late, any_false)``: the earliest future start of a due node
    (relative time, inf if none), whether a pending node's latest start has passed, and
    whether ``false_due`` has a node. Status codes: 0 pending, 1 executing, 2 done.
    """
    n = status.shape[0]
    startlike = _part(tables, 0)
    pop_ptr, pop_idx = _part(tables, 1), _part(tables, 2)
    plan_ptr, plan_idx = _part(tables, 3), _part(tables, 4)
    pos, neg = _part(tables, 5), _part(tables, 6)
    num_node, num_fluent, num_op = _part(tables, 7), _part(tables, 8), _part(tables, 9)
    due, due_plan, mask, false_due, general_false = \
        flags[0], flags[1], flags[2], flags[3], flags[4]
    pos_width, neg_width = pos.shape[0] // n, neg.shape[0] // n
    for i in range(n):
        p = 1.0
        for j in range(pos_width):
            p *= padded[pos[i * pos_width + j]]
        r = 1.0
        for j in range(neg_width):
            r *= 1.0 - padded[neg[i * neg_width + j]]
        q[i] = p * r
    for k in range(num_node.shape[0]):
        if not _compare(values[num_fluent[k]], num_op[k], num_const[k]):
            q[num_node[k]] = 0.0
    next_start = np.inf
    late = False
    any_false = False
    for i in range(n):
        if general_false[i]:
            q[i] = 0.0
        pending = status[i] == 0
        candidate = pending and startlike[i] != 0
        due[i] = candidate and _all_happened(status, pop_ptr, pop_idx, i)
        due_plan[i] = candidate and _all_happened(status, plan_ptr, plan_idx, i)
        earliest = -d_pop[i, 0]
        mask[i] = due[i] and earliest <= now + tol and now <= d_pop[0, i] + tol \
            and q[i] > threshold
        if due[i] and pop_consistent and earliest > now + tol and earliest < next_start:
            next_start = earliest
        if pending and d_pop[0, i] < now - tol:
            late = True
        false_due[i] = False
        if due_plan[i] and plan_consistent:
            plan_earliest = -d_plan[i, 0]
            if plan_earliest > now + tol and plan_earliest < next_start:
                next_start = plan_earliest
            if plan_earliest <= now + tol and q[i] <= threshold:
                false_due[i] = True
                any_false = True
    return next_start, late, any_false


@njit(cache=True)
def fill_observation(buf, features, base, beliefs_at, fluents_at, clock_at, status, failed,
                     kinds, end_kind, q, d, mask, rho, values, til_times, now, clock_now,
                     time_scale, value_scale):
    """Writes the step-dependent parts of the observation into ``buf``, the flat observation
    already holding the plan's static node columns: rows of ``features`` node features
    from 0, then beliefs, fluents, the clock and the deadlines from the given offsets
    (the deadlines run to the end). Status ``s`` sets column ``4 + s`` (pending 0,
    executing 1, done 2; the columns are zero before). ``now`` is relative to the plan's
    start (the STN's times), ``clock_now`` absolute (the clock and the TILs)."""
    k = min(status.shape[0], beliefs_at // features)
    for i in range(k):
        row = i * features
        s = status[i]
        buf[row + 4 + s] = 1.0
        buf[row + 7] = 1.0 if failed[i] > 0 else 0.0
        buf[row + base] = q[i] if (s == 0 and kinds[i] != end_kind and i > 0) else 0.0
        buf[row + base + 1] = np.tanh((-d[i, 0] - now) / time_scale)
        buf[row + base + 2] = np.tanh((d[0, i] - now) / time_scale)
        buf[row + base + 4] = mask[i]
    for i in range(min(rho.shape[0], fluents_at - beliefs_at)):
        buf[beliefs_at + i] = rho[i]
    for i in range(min(values.shape[0], clock_at - fluents_at)):
        v = values[i] / value_scale
        if np.isnan(v):
            v = 0.0
        buf[fluents_at + i] = min(max(v, -10.0), 10.0)
    buf[clock_at] = min(clock_now / time_scale, 10.0)
    for i in range(min(til_times.shape[0], buf.shape[0] - clock_at - 1)):
        buf[clock_at + 1 + i] = min(max((til_times[i] - clock_now) / time_scale, -1.0), 10.0)


@njit(cache=True)
def observe_beliefs(state, tables, rates, bits, nbytes, time):
    """Belief.observe on arrays: unsensed facts copy the truth; a sensed fact is observed
    while one of its witnesses holds or the agent's own action touched it, and otherwise
    ages towards its prior.

    ``state`` rows: rho (padded), the last observed value, its time. ``tables``
    (:func:`pack`): the unsensed facts, the sensed fact of each rule, the rules' CSR witness
    lists. ``rates`` rows: each rule's prior and half-life. ``bits``: the true facts and the
    touched facts, two little-endian bitsets of ``nbytes`` bytes each, one after the other.
    """
    rho, last_value, last_time = state[0], state[1], state[2]
    unsensed, sensed_prop = _part(tables, 0), _part(tables, 1)
    witness_ptr, witness_idx = _part(tables, 2), _part(tables, 3)
    for k in range(unsensed.shape[0]):
        i = unsensed[k]
        rho[i] = float(_bit(bits, i))
    for r in range(sensed_prop.shape[0]):
        i = sensed_prop[r]
        seen = _bit(bits, nbytes * 8 + i) == 1
        for k in range(witness_ptr[r], witness_ptr[r + 1]):
            if seen:
                break
            seen = _bit(bits, witness_idx[k]) == 1
        if seen:
            value = float(_bit(bits, i))
            rho[i] = value
            last_value[i] = value
            last_time[i] = time
        else:
            decay = 0.5 ** ((time - last_time[i]) / rates[1, r])
            rho[i] = rates[0, r] + (last_value[i] - rates[0, r]) * decay


@njit("void(float64[:, ::1], float64[::1], float64[::1])", cache=True)
def _relax(d, col, row):
    """``d[i, j] = min(d[i, j], col[i] + row[j])`` in place, ties to the new value as
    ``np.minimum`` does (``col`` and ``row`` are copies, read before any write)."""
    n = d.shape[0]
    for i in range(n):
        a = col[i]
        if a == np.inf:
            continue
        for j in range(n):
            x = a + row[j]
            if x <= d[i, j]:
                d[i, j] = x


@njit("boolean(float64[:, ::1], int64, int64, float64, float64)", cache=True)
def _stn_edge(d, u, v, w, tol):
    """Adds the edge ``u -> v`` of weight ``w`` to the shortest-path matrix ``d`` in place
    (``d = min(d, d[:, u] + w + d[v, :])``, the column and row read before any write, ties to
    the new value as in ``np.minimum``); False, with ``d`` unchanged, when it closes a
    negative cycle."""
    if w >= d[u, v]:
        return True
    if w + d[v, u] < -tol:
        return False
    _relax(d, d[:, u] + w, d[v, :].copy())
    return True


@njit("boolean(float64[:, ::1], int64, int64, float64, float64, float64)", cache=True)
def stn_add_constraint(d, u, v, lb, ub, tol):
    """``lb <= t(v) - t(u) <= ub`` into the shortest-path matrix ``d``; whether it stays
    consistent."""
    if not _stn_edge(d, u, v, ub, tol):
        return False
    return _stn_edge(d, v, u, -lb, tol)


@njit(cache=True)
def stn_fix_pair(d, consistent, d_cond, cond_consistent, node, t, tol):
    """``t(node) = t`` into ``d`` (when consistent) and into ``d_cond`` only when that keeps
    it consistent (``earliest <= t <= latest`` there); the two networks' new consistency."""
    if consistent:
        consistent = stn_add_constraint(d, 0, node, t, t, tol)
    if cond_consistent and -d_cond[node, 0] <= t + tol and t <= d_cond[0, node] + tol:
        cond_consistent = stn_add_constraint(d_cond, 0, node, t, t, tol)
    return consistent, cond_consistent


@njit(cache=True)
def floyd_warshall_inplace(d):
    """All-pairs shortest paths in place: for each ``k``, ``d = min(d, d[:, k] + d[k, :])``
    with the column and row read before the writes, and ties resolved to the new value as
    ``np.minimum`` does (so signed zeros match the numpy formulation)."""
    for k in range(d.shape[0]):
        _relax(d, d[:, k].copy(), d[k, :].copy())
