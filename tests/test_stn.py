"""STN against independent oracles: Bellman-Ford for consistency, recomputed Floyd-Warshall
for the incremental updates."""

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planexec_env.plans.stn import INF, STN, fix_pair, floyd_warshall, weight_matrix


def bellman_ford_consistent(n, constraints, tolerance=1e-12):
    """Negative-cycle detection, written from the textbook, no shared code with planexec."""
    edges = []
    for u, v, lb, ub in constraints:
        if ub < INF:
            edges.append((u, v, ub))
        if lb > -INF:
            edges.append((v, u, -lb))
    dist = [0.0] * n  # a virtual source at distance 0 to every node
    for _ in range(n):
        changed = False
        for u, v, w in edges:
            if dist[u] + w < dist[v] - tolerance:
                dist[v] = dist[u] + w
                changed = True
        if not changed:
            return True
    return not any(dist[u] + w < dist[v] - tolerance for u, v, w in edges)


constraint = st.tuples(st.integers(0, 5), st.integers(0, 5),
                       st.integers(-10, 10), st.integers(-10, 10)).filter(
    lambda c: c[0] != c[1] and c[2] <= c[3])


@settings(max_examples=1500, deadline=None)
@given(st.lists(constraint, max_size=12))
def test_consistency_matches_bellman_ford(constraints):
    cs = [(u, v, float(lb), float(ub)) for u, v, lb, ub in constraints]
    assert STN(6, cs).consistent == bellman_ford_consistent(6, cs)


@settings(max_examples=1000, deadline=None)
@given(st.lists(constraint, max_size=12))
def test_incremental_equals_recomputed(constraints):
    cs = [(u, v, float(lb), float(ub)) for u, v, lb, ub in constraints]
    net = STN(6)
    for k, c in enumerate(cs):
        ok = net.add_constraint(*c)
        expected = bellman_ford_consistent(6, cs[:k + 1])
        assert ok == expected
        if not ok:
            break
        np.testing.assert_allclose(net.d, floyd_warshall(weight_matrix(6, cs[:k + 1])))


def test_earliest_latest_and_fix():
    # 0 -> 1 in [2, 5], 1 -> 2 in [3, 3]
    net = STN(3, [(0, 1, 2, 5), (1, 2, 3, 3)])
    assert (net.earliest(1), net.latest(1)) == (2, 5)
    assert (net.earliest(2), net.latest(2)) == (5, 8)
    assert net.precedes(1, 2) and not net.precedes(2, 1)
    assert net.would_be_consistent(1, 4) and not net.would_be_consistent(1, 6)
    assert net.fix(1, 4)
    assert (net.earliest(2), net.latest(2)) == (7, 7)
    assert not net.fix(2, 8) and not net.consistent


def test_brute_force_on_integer_grid():
    """A solution exists iff some integer assignment in a small box satisfies all bounds."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        cs = []
        for _ in range(rng.integers(1, 6)):
            u, v = rng.choice(3, 2, replace=False)
            lb = int(rng.integers(-4, 4))
            cs.append((int(u), int(v), lb, lb + int(rng.integers(0, 4))))
        cs.append((0, 0, 0, 0))
        brute = any(all(lb <= t[v] - t[u] <= ub for u, v, lb, ub in cs)
                    for t in itertools.product(range(-12, 13), repeat=3) if t[0] == 0)
        assert STN(3, [c for c in cs if c[0] != c[1]]).consistent == brute


def test_fix_if_consistent_fixes_inside_the_window_only():
    # 0 -> 1 in [2, 5], 1 -> 2 in [1, 1]
    stn = STN(3, [(0, 1, 2.0, 5.0), (1, 2, 1.0, 1.0)])
    before = stn.d.copy()
    assert not stn.fix_if_consistent(1, 6.0)           # after the latest time: untouched
    assert stn.consistent and np.array_equal(stn.d, before)
    assert stn.fix_if_consistent(1, 3.0)
    assert stn.earliest(2) == stn.latest(2) == 4.0     # the fix propagated to node 2
    assert not stn.fix_if_consistent(2, 4.5) and stn.consistent


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(-4, 6),
                          st.integers(0, 8)), min_size=1, max_size=6),
       st.lists(st.tuples(st.integers(1, 3), st.integers(0, 10)), min_size=1, max_size=4))
def test_fix_pair_is_fix_and_fix_if_consistent(constraints, fixes):
    cs = [(u, v, lb, lb + w) for u, v, lb, w in constraints if u != v]
    pop, plan = STN(4, cs[: len(cs) // 2 + 1]), STN(4, cs)
    pop_ref, plan_ref = pop.copy(), plan.copy()
    for node, t in fixes:
        assert fix_pair(pop, plan, node, float(t)) == pop_ref.fix(node, float(t))
        plan_ref.fix_if_consistent(node, float(t))
        assert pop.consistent == pop_ref.consistent and plan.consistent == plan_ref.consistent
        assert np.array_equal(plan.d, plan_ref.d)
        if pop.consistent:
            assert np.array_equal(pop.d, pop_ref.d)
