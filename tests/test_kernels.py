"""The compiled kernels against plain-Python/numpy oracles written from their definitions."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planexec_env.kernels import (FLAG_ROWS, OPS, fill_observation, floyd_warshall_inplace,
                                  observe_beliefs, pack, plan_tables, plan_vectors,
                                  stn_add_constraint)


def _weights(seed: int, n: int) -> np.ndarray:
    """A random distance graph with signed zeros, negative and infinite weights."""
    rng = np.random.default_rng(seed)
    w = np.where(rng.random((n, n)) < 0.3, np.round(rng.random((n, n)) * 6, 0) - 1.0, np.inf)
    w[rng.random((n, n)) < 0.1] = -0.0
    np.fill_diagonal(w, 0.0)
    return w


def _numpy_floyd_warshall(w: np.ndarray) -> np.ndarray:
    d = w.copy()
    for k in range(d.shape[0]):
        np.minimum(d, d[:, k, None] + d[None, k, :], out=d)
    return d


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal values and equal signs of zero."""
    return np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 12))
def test_floyd_warshall_matches_numpy_and_bellman_ford(seed, n):
    w = _weights(seed, n)
    d = w.copy()
    floyd_warshall_inplace(d)
    assert _same(d, _numpy_floyd_warshall(w))
    if np.all(np.diag(d) >= 0):  # no negative cycle: the shortest paths, by Bellman-Ford
        for s in range(n):
            dist = np.full(n, np.inf)
            dist[s] = 0.0
            for _ in range(n):
                for u in range(n):
                    for v in range(n):
                        if dist[u] + w[u, v] < dist[v]:
                            dist[v] = dist[u] + w[u, v]
            assert np.allclose(d[s], dist)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 10), st.data())
def test_stn_constraint_matches_numpy_update(seed, n, data):
    d = _weights(seed, n)
    floyd_warshall_inplace(d)
    if not np.all(np.diag(d) >= 0):
        return
    u = data.draw(st.integers(0, n - 1))
    v = data.draw(st.integers(0, n - 1).filter(lambda x: x != u))
    lb = float(data.draw(st.integers(-3, 3)))
    ub = lb + float(data.draw(st.integers(0, 3)))
    expected, consistent = d.copy(), True
    for a, b, weight in ((u, v, ub), (v, u, -lb)):
        if weight >= expected[a, b]:
            continue
        if weight + expected[b, a] < -1e-9:
            consistent = False
            break
        np.minimum(expected, expected[:, a, None] + weight + expected[None, b, :], out=expected)
    got = d.copy()
    assert stn_add_constraint(got, u, v, lb, ub, 1e-9) == consistent
    if consistent:
        assert _same(got, expected)


def _plan_vectors_oracle(status, startlike, pop_preds, plan_preds, rho, pos, neg, numeric,
                         values, d_pop, d_plan, now, threshold, tol):
    n = len(status)
    q = np.array([math.prod(rho[p] for p in pos[i]) * math.prod(1 - rho[p] for p in neg[i])
                  for i in range(n)])
    for node, fluent, op, const in numeric:
        v = values[fluent]
        if not {"<=": v <= const, "<": v < const, ">=": v >= const, ">": v > const,
                "==": v == const}[op]:
            q[node] = 0.0
    pending = status == 0
    # a predecessor has happened once it is not pending: an executing action's start counts
    due = np.array([pending[i] and startlike[i] and all(status[p] != 0 for p in pop_preds[i])
                    for i in range(n)])
    due_plan = np.array([pending[i] and startlike[i] and all(status[p] != 0
                                                             for p in plan_preds[i])
                         for i in range(n)])
    earliest, latest = -d_pop[:, 0], d_pop[0, :]
    mask = due & (earliest <= now + tol) & (now <= latest + tol) & (q > threshold)
    later = [earliest[i] for i in range(n) if due[i] and earliest[i] > now + tol]
    plan_earliest = -d_plan[:, 0]
    later += [plan_earliest[i] for i in range(n) if due_plan[i] and plan_earliest[i] > now + tol]
    false_due = due_plan & (plan_earliest <= now + tol) & (q <= threshold)
    late = bool((pending & (latest < now - tol)).any())
    return q, due, due_plan, mask, false_due, min(later, default=math.inf), late


def _csr(rows):
    ptr = np.cumsum([0] + [len(r) for r in rows]).astype(np.int64)
    return ptr, np.array([i for r in rows for i in r], dtype=np.int64)


def _padded_indices(lists, width, pad):
    out = np.full((len(lists), width), pad, dtype=np.int64)
    for i, items in enumerate(lists):
        out[i, :len(items)] = items
    return out


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 14))
def test_plan_vectors_match_their_definitions(seed, n):
    rng = np.random.default_rng(seed)
    props, fluents = 6, 2
    status = rng.integers(0, 3, n).astype(np.int8)
    startlike = rng.random(n) < 0.7
    pop_preds = [sorted(set(rng.integers(0, n, rng.integers(0, 3)).tolist()) - {i})
                 for i in range(n)]
    plan_preds = [sorted(set(p) | set(rng.integers(0, n, rng.integers(0, 2)).tolist()) - {i})
                  for i, p in enumerate(pop_preds)]
    rho = np.where(rng.random(props) < 0.5, rng.random(props), rng.integers(0, 2, props))
    pos = [sorted(set(rng.integers(0, props, rng.integers(0, 3)).tolist())) for _ in range(n)]
    neg = [sorted(set(rng.integers(0, props, rng.integers(0, 2)).tolist())) for _ in range(n)]
    numeric = [(int(rng.integers(n)), int(rng.integers(fluents)), op, float(rng.integers(0, 4)))
               for op in rng.choice(list(OPS), rng.integers(0, 4))]
    values = np.array([float(rng.integers(0, 4)), math.nan])
    d_pop = np.round(rng.normal(0, 5, (n, n)), 1)
    d_plan = np.round(rng.normal(0, 5, (n, n)), 1)
    now, threshold, tol = float(rng.integers(-3, 4)), float(rng.choice([0.0, 0.5])), 1e-6
    padded = np.concatenate([rho, [1.0, 0.0]])
    width = max(1, max(map(len, pos)), max(map(len, neg)))
    q_out, flags = np.zeros(n), np.zeros((len(FLAG_ROWS), n), dtype=np.bool_)
    tables = plan_tables(
        startlike, *_csr(pop_preds), *_csr(plan_preds),
        _padded_indices(pos, width, props), _padded_indices(neg, width, props + 1),
        np.array([c[0] for c in numeric], dtype=np.int64),
        np.array([c[1] for c in numeric], dtype=np.int64),
        np.array([OPS[c[2]] for c in numeric], dtype=np.int64))
    next_start, late, any_false = plan_vectors(
        status, tables, padded, values, np.array([c[3] for c in numeric], dtype=np.float64),
        d_pop, d_plan, q_out, flags, True, True, now, threshold, tol)
    q, due, due_plan, mask, false_due, expected_next, expected_late = _plan_vectors_oracle(
        status, startlike, pop_preds, plan_preds, rho, pos, neg, numeric, values, d_pop, d_plan,
        now, threshold, tol)
    assert np.allclose(q_out, q)
    for got, want in zip(flags[:4], (due, due_plan, mask, false_due)):
        assert np.array_equal(got, want)
    assert next_start == expected_next and late == expected_late
    assert any_false == bool(false_due.any())


@given(st.lists(st.lists(st.integers(-5, 50), max_size=5), max_size=6))
def test_pack_round_trips(parts):
    arrays = [np.array(p, dtype=np.int64) for p in parts]
    packed = pack(arrays)
    for k, a in enumerate(arrays):
        assert packed[packed[k]:packed[k + 1]].tolist() == a.tolist()


def test_beliefs_observe_and_age_towards_the_prior():
    # facts 0..4; fact 3 is sensed while fact 0 or 1 holds (prior 0.3, half-life 10)
    state = np.zeros((3, 5))
    state[0] = state[1] = [1.0, 0.0, 0.0, 1.0, 0.0]
    rho, last_time = state[0], state[2]
    tables = pack([[0, 1, 2, 4], [3], [0, 2], [0, 1]])
    rates = np.array([[0.3], [10.0]])

    def observe(truth_bits, touched_bits, time):
        bits = truth_bits.to_bytes(1, "little") + touched_bits.to_bytes(1, "little")
        observe_beliefs(state, tables, rates, bits, 1, time)

    observe(0b00100, 0, 5.0)    # no witness: fact 3 ages from 1 at t=0 towards 0.3
    assert rho[:3].tolist() == [0.0, 0.0, 1.0] and rho[4] == 0.0
    assert math.isclose(rho[3], 0.3 + 0.7 * 0.5 ** 0.5)
    observe(0b00101, 0, 20.0)   # witness 0 holds: fact 3 observed false
    assert rho[3] == 0.0 and last_time[3] == 20.0
    observe(0b01000, 0, 30.0)   # no witness again: ages from 0 at t=20
    assert math.isclose(rho[3], 0.3 - 0.3 * 0.5)
    observe(0b01000, 0b01000, 31.0)  # the agent's own action touched it: observed true
    assert rho[3] == 1.0


def _fill(max_nodes, features, base, props, fluents, deadlines, til_times):
    """fill_observation into a zero buffer; the five parts as views."""
    a = max_nodes * features
    b, c = a + props, a + props + fluents
    buf = np.zeros(c + 1 + deadlines, dtype=np.float32)
    d = np.array([[0.0, 50.0, np.inf], [0.0, 0.0, 0.0], [-20.0, 0.0, 0.0]])
    fill_observation(buf, features, base, a, b, c, np.array([2, 0, 1], dtype=np.int8),
                     np.array([0, 1, 0], dtype=np.int32), np.array([0, 1, 2], dtype=np.int8), 2,
                     np.array([0.9, 0.8, 0.7]), d, np.array([0, 1, 0, 0, 1, 1], dtype=np.int8),
                     np.array([0.25, 1.0, 0.5]), np.array([5000.0, np.nan]), til_times, 10.0,
                     110.0, 100.0, 1000.0)
    return (buf[:a].reshape(max_nodes, features), buf[a:b], buf[b:c], buf[c:c + 1],
            buf[c + 1:], d)


def test_observation_fill_pads_and_clips():
    n, base = 3, 9
    feats, beliefs, fluents, clock, deadlines, d = _fill(4, 14, base, 2, 3, 2,
                                                         np.array([100.0, 150.0, 999.0]))
    assert feats[:n, 4:7].tolist() == [[0, 0, 1], [1, 0, 0], [0, 1, 0]]
    assert feats[:n, 7].tolist() == [0, 1, 0]
    assert np.allclose(feats[:n, base], [0.0, 0.8, 0.0])  # pending non-end nodes only
    assert np.allclose(feats[:n, base + 1], np.tanh((-d[:n, 0] - 10.0) / 100.0))
    assert np.allclose(feats[:n, base + 2], [np.tanh(-0.1), np.tanh(0.4), 1.0])
    assert feats[:n, base + 4].tolist() == [0, 1, 0] and not feats[n:].any()
    assert beliefs.tolist() == [0.25, 1.0]
    assert fluents.tolist() == [5.0, 0.0, 0.0]
    assert np.allclose(clock, [1.1]) and np.allclose(deadlines, [-0.1, 0.4])
    # fewer node rows than plan nodes: only the rows there are written; more deadline slots
    # than TILs: the rest keep the buffer's value
    feats, beliefs, fluents, clock, deadlines, d = _fill(2, 14, base, 4, 1, 3, np.array([150.0]))
    assert feats[:, 4:7].tolist() == [[0, 0, 1], [1, 0, 0]]
    assert beliefs.tolist() == [0.25, 1.0, 0.5, 0.0] and fluents.tolist() == [5.0]
    assert np.allclose(deadlines, [0.4, 0.0, 0.0])
