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

import numpy as np
from numba import njit

#: comparison codes of ``fluent op constant`` conditions in :func:`plan_vectors`
OPS = {"<=": 0, "<": 1, ">=": 2, ">": 3, "==": 4}


def csr(rows):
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


@njit(cache=True)
def _all_done(status, ptr, idx, i):
    """Whether every node in row ``i`` of a CSR adjacency has status done (2)."""
    for k in range(ptr[i], ptr[i + 1]):
        if status[idx[k]] != 2:
            return False
    return True


@njit(cache=True)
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


@njit(cache=True)
def plan_vectors(status, startlike, pop_ptr, pop_idx, plan_ptr, plan_idx, padded, pos, neg,
                 num_node, num_fluent, num_const, num_op, values, general_false,
                 d_pop, pop_consistent, d_plan, plan_consistent, now, threshold, tol,
                 q, due, due_plan, mask, false_due):
    """Fills, per node: ``q`` (joint belief of its conditions, 0 where a numeric condition
    is false), ``due``/``due_plan`` (pending start/instant whose adaptable-POP / plan
    predecessors are done), ``mask`` (due, temporally startable now, ``q > threshold``; not
    yet the running-action exclusions) and ``false_due`` (due in the plan, its time come,
    ``q <= threshold``: trigger 2).

    Returns ``(next_start, late, any_false)``: the earliest future start of a due node
    (relative time, inf if none), whether a pending node's latest start has passed, and
    whether ``false_due`` has a node. Status codes: 0 pending, 2 done.
    """
    n = status.shape[0]
    for i in range(n):
        p = 1.0
        for j in range(pos.shape[1]):
            p *= padded[pos[i, j]]
        r = 1.0
        for j in range(neg.shape[1]):
            r *= 1.0 - padded[neg[i, j]]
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
        candidate = pending and startlike[i]
        due[i] = candidate and _all_done(status, pop_ptr, pop_idx, i)
        due_plan[i] = candidate and _all_done(status, plan_ptr, plan_idx, i)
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
def fill_observation(feats, status_one_hot, status, failed, kinds, end_kind, q, d, now,
                     clock_now, time_scale, mask, base, rho, beliefs, values, value_scale,
                     fluents, clock, til_times, deadlines):
    """Writes the step-dependent parts of the observation into preallocated arrays
    (``feats`` already holds the plan's static columns). ``now`` is relative to the plan's
    start (the STN's times), ``clock_now`` absolute (the clock and the TILs)."""
    k = min(status.shape[0], feats.shape[0])
    for i in range(k):
        s = status[i]
        for j in range(3):
            feats[i, 4 + j] = status_one_hot[s, j]
        feats[i, 7] = 1.0 if failed[i] > 0 else 0.0
        feats[i, base] = q[i] if (s == 0 and kinds[i] != end_kind and i > 0) else 0.0
        feats[i, base + 1] = np.tanh((-d[i, 0] - now) / time_scale)
        feats[i, base + 2] = np.tanh((d[0, i] - now) / time_scale)
        feats[i, base + 4] = mask[i]
    for i in range(min(rho.shape[0], beliefs.shape[0])):
        beliefs[i] = rho[i]
    for i in range(min(values.shape[0], fluents.shape[0])):
        v = values[i] / value_scale
        if np.isnan(v):
            v = 0.0
        fluents[i] = min(max(v, -10.0), 10.0)
    clock[0] = min(clock_now / time_scale, 10.0)
    for i in range(min(til_times.shape[0], deadlines.shape[0])):
        deadlines[i] = min(max((til_times[i] - clock_now) / time_scale, -1.0), 10.0)


@njit(cache=True)
def observe_beliefs(rho, last_value, last_time, unsensed, truth_bytes, touched_bytes,
                    sensed_prop, witness_ptr, witness_idx, prior, half_life, time):
    """Belief.observe on arrays: unsensed facts copy the truth; a sensed fact is observed
    while one of its witnesses holds or the agent's own action touched it, and otherwise
    ages towards its prior. ``truth_bytes``/``touched_bytes`` are little-endian bitsets."""
    for k in range(unsensed.shape[0]):
        i = unsensed[k]
        rho[i] = float(_bit(truth_bytes, i))
    for r in range(sensed_prop.shape[0]):
        i = sensed_prop[r]
        seen = (i >> 3) < touched_bytes.shape[0] and _bit(touched_bytes, i) == 1
        for k in range(witness_ptr[r], witness_ptr[r + 1]):
            if seen:
                break
            seen = _bit(truth_bytes, witness_idx[k]) == 1
        if seen:
            value = float(_bit(truth_bytes, i))
            rho[i] = value
            last_value[i] = value
            last_time[i] = time
        else:
            decay = 0.5 ** ((time - last_time[i]) / half_life[r])
            rho[i] = prior[r] + (last_value[i] - prior[r]) * decay


@njit(cache=True)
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


@njit(cache=True)
def _stn_edge(d, u, v, w, tol):
    """Adds the edge ``u -> v`` of weight ``w`` to the shortest-path matrix ``d`` in place
    (``d = min(d, d[:, u] + w + d[v, :])``, the column and row read before any write, ties to
    the new value as in ``np.minimum``); False,
    with ``d`` unchanged, when it closes a negative cycle."""
    if w >= d[u, v]:
        return True
    if w + d[v, u] < -tol:
        return False
    _relax(d, d[:, u] + w, d[v, :].copy())
    return True


@njit(cache=True)
def stn_add_constraint(d, u, v, lb, ub, tol):
    """``lb <= t(v) - t(u) <= ub`` into the shortest-path matrix ``d``; whether it stays
    consistent."""
    if not _stn_edge(d, u, v, ub, tol):
        return False
    return _stn_edge(d, v, u, -lb, tol)


@njit(cache=True)
def floyd_warshall_inplace(d):
    """All-pairs shortest paths in place: for each ``k``, ``d = min(d, d[:, k] + d[k, :])``
    with the column and row read before the writes, and ties resolved to the new value as
    ``np.minimum`` does (so signed zeros match the numpy formulation)."""
    for k in range(d.shape[0]):
        _relax(d, d[:, k].copy(), d[k, :].copy())
