"""Algorithm 1 and the max-probability choice: the paper's worked examples, the running
example, and a brute-force oracle over all permutations on thousands of random plans."""

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planexec_env.planning import TimeTriggeredPlan, separate
from planexec_env.plans import (Order, OrderProblem, OrderState, argmax_order, best_order,
                                build_plan_graph, generate_plans)
from planexec_env.plans.graph import END, INSTANT, PLAN_START, START
from planexec_env.plans.orders import OrderSearch
from planexec_env.plans.stn import INF, weight_matrix
from test_planning import PAPER_PLAN
from test_stn import bellman_ford_consistent

EPS = 0.001


def bits(*indices):
    out = 0
    for i in indices:
        out |= 1 << i
    return out


def instant_problem(pos, neg, add, delete, goal, weights=None):
    """Instantaneous nodes 1..n (node 0 is the plan start) from per-node bitsets."""
    n = len(pos) + 1
    return OrderProblem(kinds=np.array([PLAN_START] + [INSTANT] * (n - 1), dtype=np.int8),
                        partner=np.full(n, -1, dtype=np.int32), pos=[0] + pos,
                        neg=[0] + neg, add=[0] + add, delete=[0] + delete, goal_pos=goal,
                        goal_neg=0, weights=weights)


# --- the paper's worked examples ---------------------------------------------------------------

def test_phase2_example_q_is_half():
    # a0: pre p0, adds p1..p5; a1: pre p1..p5. rho(p0) = 0.5, rho(pi) = 0 for i > 0.
    problem = instant_problem(pos=[bits(0), bits(1, 2, 3, 4, 5)], neg=[0, 0],
                              add=[bits(1, 2, 3, 4, 5), bits(6)], delete=[0, 0], goal=bits(6))
    rho = np.zeros(7)
    rho[0] = 0.5
    state = OrderState(bits(0), rho, np.zeros(0))
    result = generate_plans(problem, state)
    assert [(o.q, o.nodes) for o in result.orders] == [(0.5, (1, 2))]
    assert best_order(problem, state).order.q == 0.5


def test_phase3_example_picks_a():
    orders = [Order(0.5, (1, 2, 3)), Order(0.3, (2, 1, 3)), Order(0.3, (2, 3))]
    assert argmax_order(orders).first == 1


def test_phase3_dependent_probabilities():
    # The paper's explanation: b applies with 0.5 after a and 0.3 otherwise, a and c always;
    # the valid orders are exactly {<0.5,[a,b,c]>, <0.3,[b,a,c]>, <0.3,[b,c]>}.
    a, b, c = 1, 2, 3
    problem = instant_problem(pos=[0, bits(0), bits(1)], neg=[0, 0, 0],
                              add=[0, bits(1), bits(2)], delete=[0, 0, 0], goal=bits(1, 2))
    rho = np.array([0.3, 0.0, 0.0])
    state = OrderState(bits(0), rho, np.zeros(0))
    psi = {a: {0: 0.5}}  # a raises the belief in b's condition
    result = generate_plans(problem, state, psi=psi)
    assert sorted((round(o.q, 9), o.nodes) for o in result.orders) == [
        (0.3, (b, a, c)), (0.3, (b, c)), (0.5, (a, b, c))]
    assert best_order(problem, state, psi=psi).first == a


# --- the running example ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def running(example_task):
    plan = separate(example_task, TimeTriggeredPlan.from_text(PAPER_PLAN), EPS)
    graph = build_plan_graph(example_task, plan, EPS)
    return example_task, graph, OrderProblem.from_graph(graph.adaptable())


def test_no_noise_follows_the_plan(running):
    task, graph, problem = running
    state = OrderState.deterministic(task.init_bits(), task.num_props, task.init_values)
    result = generate_plans(problem, state)
    assert result.complete and result.count >= 1
    assert all(o.q == 1.0 for o in result.orders)
    best = best_order(problem, state)
    assert best.order == argmax_order(result.orders, problem)
    names = [graph.node_name(n) for n in best.order.nodes]
    assert "(switch_machine_on r0 m0)@start" in names  # the machine is off: it is needed


def test_machine_on_skips_switch_on(running):
    task, graph, problem = running
    a, b = graph.find("(goto_waypoint r0 wp1 m0)@start"), graph.find(
        "(goto_waypoint r1 wp0 m0)@start")
    done = [a, b, graph.partner[a], graph.partner[b]]
    props = task.init_bits()
    for n in done:
        props = (props & ~graph.conditions[n].delete) | graph.conditions[n].add
    machine_on = task.prop_index["(machine_on m0)"]
    props |= 1 << machine_on  # observed on, with high probability
    rho = np.array([(props >> i) & 1 for i in range(task.num_props)], dtype=float)
    rho[machine_on] = 0.95
    values = task.init_values - np.array([14.0, 9.0])
    state = OrderState(props, rho, values, {a: 0.0, b: 0.0, graph.partner[a]: 14.0,
                                            graph.partner[b]: 9.0}, now=14.0)
    best = best_order(problem, state)
    assert graph.node_name(best.first) == "(wait_load_at_machine r1 r0 m0)@start"
    assert best.order.q == pytest.approx(0.95)
    assert graph.find("(switch_machine_on r0 m0)@start") not in best.order.nodes
    assert best.order == argmax_order(generate_plans(problem, state).orders, problem)


def test_late_action_end_violates_the_plan(running):
    """The end of an executing action later than its duration allows: no valid order."""
    task, graph, problem = running
    a = graph.find("(goto_waypoint r0 wp1 m0)@start")
    props = (task.init_bits() & ~graph.conditions[a].delete) | graph.conditions[a].add
    state = OrderState.deterministic(props, task.num_props, task.init_values, {a: 0.0},
                                     now=20.0)  # goto takes 14
    assert best_order(problem, state).order is None
    assert generate_plans(problem, state).count == 0


def test_cap_flags_an_incomplete_set(running):
    task, _, problem = running
    state = OrderState.deterministic(task.init_bits(), task.num_props, task.init_values)
    full = generate_plans(problem, state)
    assert full.count > 2
    capped = generate_plans(problem, state, cap=2)
    assert capped.count == 2 and not capped.complete
    assert [o.nodes for o in capped.orders] == [o.nodes for o in full.orders[:2]]


# --- brute-force oracle ----------------------------------------------------------------------

def consistent(n, constraints):
    """Bellman-Ford (independent of planexec's STN code), with slack for epsilon sums."""
    return bellman_ford_consistent(n, constraints, tolerance=1e-9)


def oracle(spec, state_spec):
    """Every (order, Q) by checking every permutation of every subset of the open nodes
    against the declarative conditions of the paper's Algorithm 1 (see orders.py)."""
    kinds, partner, pos, neg, add, delete, goal, cons, _ = spec
    props0, rho0, executed, now = state_spec
    n = len(kinds)
    # b < a: every schedule of the POP puts b strictly before a (LP duality: shortest path)
    pred = {a: set() for a in range(n)}
    for a in range(1, n):
        for b in range(1, n):
            if a != b and not consistent(n, cons + [(a, b, 0.0, INF)]):
                pred[a].add(b)  # t(b) >= t(a) is impossible
    open0 = [a for a in range(1, n) if a not in executed]
    pending0 = {int(partner[e]) for e in executed if kinds[e] == START
                and partner[e] not in executed}
    results = set()

    def goal_ok(props, pending):
        return not pending and (props & goal) == goal

    def temporally_ok(seq):
        nodes = [0] + sorted(e for e in executed if e) + list(seq)
        index = {m: i for i, m in enumerate(nodes)}
        cs = []
        for u, v, lb, ub in cons:
            if u in index and v in index:
                cs.append((index[u], index[v], lb, ub))
        for e, t in executed.items():
            cs.append((0, index[e], t, t))
        for m in seq:
            cs.append((0, index[m], now, INF))
        for x, y in zip(seq, seq[1:]):
            cs.append((index[x], index[y], 0.0, INF))
        return consistent(len(nodes), cs)

    for k in range(0, len(open0) + 1):
        for seq in itertools.permutations(open0, k):
            props, rho, pending, opened, q = props0, list(rho0), set(pending0), set(open0), 1.0
            ok = True
            for i, a in enumerate(seq):
                if goal_ok(props, pending) or a not in opened:
                    ok = False
                    break
                if kinds[a] == END and a not in pending:
                    ok = False
                    break
                qa = 1.0
                for p in range(len(rho)):
                    if pos[a] >> p & 1:
                        qa *= rho[p]
                    if neg[a] >> p & 1:
                        qa *= 1.0 - rho[p]
                if not qa > 0.0:
                    ok = False
                    break
                skipped = {b for b in opened if b in pred[a]}
                skipped |= {int(partner[b]) for b in skipped if kinds[b] == START}
                if skipped & pending:
                    ok = False
                    break
                if not temporally_ok(seq[:i + 1]):
                    ok = False
                    break
                opened -= skipped | {a}
                props = (props & ~delete[a]) | add[a]
                for p in range(len(rho)):
                    if add[a] >> p & 1:
                        rho[p] = 1.0
                    if delete[a] >> p & 1:
                        rho[p] = 0.0
                if kinds[a] == START:
                    pending.add(int(partner[a]))
                elif kinds[a] == END:
                    pending.discard(a)
                q *= qa
            if ok and goal_ok(props, pending):
                results.add((seq, round(q, 9)))
    return results


@st.composite
def random_plans(draw):
    """Random plans of up to 8 nodes (plan start included) over 4 propositions, with a
    schedule that satisfies every edge, so the POP is consistent."""
    n_props = 4
    kinds, partner, times = [PLAN_START], [-1], [0.0]
    n_actions = draw(st.integers(1, 4))
    cons = []
    for _ in range(n_actions):
        if len(kinds) >= 8:
            break
        start_t = float(draw(st.integers(0, 6)))
        if len(kinds) <= 6 and draw(st.booleans()):
            d = float(draw(st.integers(1, 4)))
            s, e = len(kinds), len(kinds) + 1
            kinds += [START, END]
            partner += [e, s]
            times += [start_t, start_t + d]
            slack = float(draw(st.integers(0, 2)))
            cons.append((s, e, d - slack, d + draw(st.sampled_from([0.0, 1.0, INF]))))
        else:
            kinds.append(INSTANT)
            partner.append(-1)
            times.append(start_t)
    n = len(kinds)
    for u in range(1, n):
        for v in range(1, n):
            if times[u] < times[v] and draw(st.integers(0, 4)) == 0:
                cons.append((u, v, EPS, INF))
    for v in range(1, n):
        if draw(st.integers(0, 5)) == 0:
            cons.append((0, v, 0.0, times[v] + float(draw(st.integers(0, 3)))))
    sets = st.integers(0, 2 ** n_props - 1)
    sparse = st.builds(lambda x, y: x & y, sets, sets)  # about one proposition in four
    pos = [0] + [draw(sparse) for _ in range(n - 1)]
    neg = [0] + [draw(sets) & ~pos[i + 1] & (draw(sets) & draw(sets))
                 for i in range(n - 1)]
    add = [0] + [draw(sets) for _ in range(n - 1)]
    delete = [0] + [draw(sparse) & ~add[i + 1] for i in range(n - 1)]
    props0 = draw(sets)
    reachable = props0
    for x in add:
        reachable |= x
    goal = draw(sets) & reachable or reachable or 1  # mostly reachable goals
    rho = [draw(st.sampled_from([1.0, 0.9, 0.5] if props0 >> p & 1 else [0.0, 0.25, 0.5]))
           for p in range(n_props)]
    executed, now = {}, 0.0
    starts = [a for a in range(1, n) if kinds[a] == START]
    if starts and draw(st.booleans()):
        a = draw(st.sampled_from(starts))
        executed = {a: times[a]}
        now = times[a] + float(draw(st.integers(0, 2)))
    spec = (kinds, partner, pos, neg, add, delete, goal, cons, times)
    return spec, (props0, rho, executed, now)


def build(spec, state_spec):
    kinds, partner, pos, neg, add, delete, goal, cons, times = spec
    props0, rho, executed, now = state_spec
    problem = OrderProblem(np.array(kinds, dtype=np.int8), np.array(partner, dtype=np.int32),
                           list(pos), list(neg), list(add), list(delete), goal, 0,
                           weights=weight_matrix(len(kinds), cons), times=np.array(times))
    return problem, OrderState(props0, np.array(rho, dtype=float), np.zeros(0), dict(executed),
                               now)


@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_plans())
def test_enumeration_equals_brute_force(case):
    spec, state_spec = case
    problem, state = build(spec, state_spec)
    got = {(o.nodes, round(o.q, 9)) for o in generate_plans(problem, state).orders}
    assert got == oracle(spec, state_spec)


@settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_plans())
def test_best_first_equals_argmax_of_enumeration(case):
    problem, state = build(*case)
    enumerated = argmax_order(generate_plans(problem, state).orders, problem)
    best = best_order(problem, state).order
    if enumerated is None:
        assert best is None
    else:
        assert best is not None
        assert best.nodes == enumerated.nodes and best.q == enumerated.q


@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_plans(), st.randoms(use_true_random=False))
def test_best_first_without_skipping_and_any_tie_ranks_equals_argmax(case, rnd):
    """skip=False (the env's mask: predecessors first) and a state's own tie ranks (as
    Executor.tie_rank gives): the A* bound with "done" literals stays admissible, and ties
    follow the given ranks."""
    problem, state = build(*case)
    ranks = list(range(problem.num_nodes))
    rnd.shuffle(ranks)
    enumerated = argmax_order(generate_plans(problem, state, skip=False).orders, problem,
                              tie_rank=ranks)
    best = best_order(problem, state, skip=False, tie_rank=ranks).order
    if enumerated is None:
        assert best is None
    else:
        assert best is not None
        assert best.nodes == enumerated.nodes and best.q == enumerated.q


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_plans(), st.booleans())
def test_lookahead_drops_only_nodes_without_valid_orders(case, skip):
    """best_order's lookahead (a node is dropped once the end of an executing action, or the
    nodes every goal below needs, can no longer follow F) against the enumeration: at every
    node of Algorithm 1's tree, the needed nodes are in every valid order below it (after the
    adders they wait for), a node it drops is a prefix of no valid order, and the search with
    it returns the same order."""
    problem, state = build(*case)
    orders = generate_plans(problem, state, skip=skip).orders
    plain = OrderSearch(problem, state, skip=skip)
    ahead = OrderSearch(problem, state, skip=skip, lookahead=True)

    def walk(node):
        if plain.goal(node):
            return
        for q, a in plain.valid_nodes(node):
            child = plain.child(node, a, q)
            if child is None:
                continue
            k = len(child.seq)
            below = [o.nodes[k:] for o in orders if o.nodes[:k] == child.seq]
            if ahead.child(node, a, q) is None:
                assert not below, child.seq
            needed = ahead._needed(child)
            if needed < 0:
                assert not below, child.seq
            for rest in below:  # every valid order below appends the needed nodes,
                assert all(needed >> b & 1 == 0 or b in rest for b in range(1, 8)), rest
                for u, e in ahead._before:  # each after the only adder it waits for
                    assert rest.index(u) < rest.index(e), (rest, u, e)
            walk(child)

    walk(plain.root())
    enumerated = argmax_order(orders, problem)
    for lookahead in (False, True):
        best = best_order(problem, state, skip=skip, lookahead=lookahead).order
        assert (best is None) == (enumerated is None)
        if best is not None:
            assert best.nodes == enumerated.nodes and best.q == enumerated.q


def test_lookahead_stops_interleaving_behind_a_late_end():
    """An action that must end within 0.5 of its start, and a chain of four instantaneous
    nodes 1 apart that the schedule (the tie ranks) puts before its end and the POP does not
    order with the action: once two of them follow the start, the end cannot, and the
    lookahead drops that node instead of trying the rest of the chain first."""
    n = 7  # 0 plan start, 1/2 the action, 3..6 instants
    kinds = [PLAN_START, START, END] + [INSTANT] * 4
    partner = [-1, 2, 1, -1, -1, -1, -1]
    cons = [(1, 2, 0.0, 0.5)] + [(a, a + 1, 1.0, INF) for a in range(3, 6)]
    add = [0, 0, bits(0), 0, 0, 0, bits(1)]
    problem = OrderProblem(np.array(kinds, dtype=np.int8), np.array(partner, dtype=np.int32),
                           [0] * n, [0] * n, add, [0] * n, bits(0, 1), 0,
                           weights=weight_matrix(n, cons),
                           times=np.array([0.0, 0.0, 10.0, 1.0, 2.0, 3.0, 4.0]))
    state = OrderState.deterministic(0, 2)
    for skip in (True, False):
        enumerated = argmax_order(generate_plans(problem, state, skip=skip).orders, problem)
        plain = best_order(problem, state, skip=skip, lookahead=False)
        ahead = best_order(problem, state, skip=skip)
        assert plain.order.nodes == ahead.order.nodes == enumerated.nodes
        assert ahead.expanded < plain.expanded, (ahead.expanded, plain.expanded)


def test_recorded_decisions_replay_the_same():
    """RO decisions recorded from real episodes (pickles of ``{"problem", "state", "kw", "q",
    "nodes", "complete"}`` in the directory ``PLANEXEC_RO_RECORDINGS``; skipped without it):
    every decision the recording's search finished gives the same Q and order again."""
    import glob
    import os
    import pickle

    folder = os.environ.get("PLANEXEC_RO_RECORDINGS")
    if not folder:
        pytest.skip("PLANEXEC_RO_RECORDINGS is not set")
    files = sorted(glob.glob(os.path.join(folder, "*.pkl")))
    assert files
    for path in files:
        with open(path, "rb") as f:
            rec = pickle.load(f)
        if not rec["complete"]:
            continue
        rec["problem"].landmark_cache = {}
        best = best_order(rec["problem"], rec["state"], **rec["kw"])
        assert best.complete, path
        got = None if best.order is None else (best.order.q, best.order.nodes)
        want = None if rec["nodes"] is None else (rec["q"], rec["nodes"])
        assert got == want, path
