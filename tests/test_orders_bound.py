"""The A* bound of the max-probability choice is admissible: on random plans, at the root and
at every node of the search tree, Q times the bound is never below the best Q of an order
that extends the node (brute-force enumeration), the landmark propositions are paid for by
every order, and best_order keeps picking the enumeration's argmax."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planexec_env.planning import TimeTriggeredPlan, separate
from planexec_env.plans import (OrderProblem, OrderState, argmax_order, best_order,
                                build_plan_graph, generate_plans)
from planexec_env.plans.orders import OrderSearch
from test_orders import bits, build, instant_problem, random_plans
from test_planning import PAPER_PLAN

EPS = 0.001


def search_tree(search, node):
    """Every node of ORDERNODES' tree below ``node`` (the enumeration's recursion)."""
    yield node
    if search.goal(node):
        return
    for q, a in search.valid_nodes(node):
        child = search.child(node, a, q)
        if child is not None:
            yield from search_tree(search, child)


def check_admissible(problem, state, skip):
    """The bound at every tree node against the enumeration; returns the landmarks."""
    orders = generate_plans(problem, state, skip=skip).orders
    search = OrderSearch(problem, state, skip=skip)
    landmarks = search.landmarks()
    for node in search_tree(search, search.root()):
        k = len(node.seq)
        best = max((o.q for o in orders if o.nodes[:k] == node.seq), default=0.0)
        bound = node.q * search.relaxed_bound(node)
        assert bound >= best * (1.0 - 1e-9), (node.seq, bound, best)
        if search.goal(node):  # a valid order: it paid for every landmark proposition
            assert landmarks & ~node.paid == 0, (node.seq, bin(landmarks), bin(node.paid))
    return landmarks


@settings(max_examples=1200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_plans(), st.booleans())
def test_bound_never_below_the_best_completion(case, skip_first):
    """Both skipping rules on the same problem, in either order: the landmark cache keeps
    them apart (without skipping fewer orders are valid, so more is proved)."""
    problem, state = build(*case)
    for skip in (skip_first, not skip_first):
        check_admissible(problem, state, skip)


@st.composite
def token_plans(draw):
    """Instantaneous plans over a consumable token (prop 0), goals 1..3, and two uncertain
    propositions 4, 5 (rho 0.3 or 0.6) that some producers and consumers need: the counts of
    producers and consumers decide which uncertain propositions every order pays for."""
    n_goals = draw(st.integers(1, 3))
    pos, neg, add, delete = [], [], [], []
    for g in range(n_goals):  # consumers: need the token, use it up, achieve a goal
        extra = draw(st.sampled_from([0, bits(4), bits(5)]))
        pos.append(bits(0) | extra)
        neg.append(0)
        add.append(bits(1 + g))
        delete.append(bits(0))
    for _ in range(draw(st.integers(1, 7 - n_goals))):  # producers: make a token
        extra = draw(st.sampled_from([0, bits(4), bits(5), bits(4, 5)]))
        pos.append(extra)
        neg.append(bits(0) if draw(st.booleans()) else 0)
        add.append(bits(0))
        delete.append(0)
    order = draw(st.permutations(range(len(pos))))
    goal = 0
    for g in range(n_goals):
        goal |= bits(1 + g)
    problem = instant_problem([pos[i] for i in order], [neg[i] for i in order],
                              [add[i] for i in order], [delete[i] for i in order], goal)
    rho = np.zeros(6)
    rho[4] = draw(st.sampled_from([0.3, 0.6]))
    rho[5] = draw(st.sampled_from([0.3, 0.6]))
    props = bits(4) if rho[4] > 0.5 else 0
    return problem, OrderState(props, rho, np.zeros(0))


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(token_plans(), st.booleans())
def test_token_plans_bound_and_argmax(case, skip):
    problem, state = case
    check_admissible(problem, state, skip)
    enumerated = argmax_order(generate_plans(problem, state, skip=skip).orders, problem)
    best = best_order(problem, state, skip=skip).order
    assert (best is None) == (enumerated is None)
    if best is not None:
        assert best.nodes == enumerated.nodes and best.q == enumerated.q


def test_counting_proves_what_pairs_cannot():
    """Three consumers of a token, two free producers and a third that needs an uncertain
    machine: every pair of goals is reachable without the machine, all three are not (the
    token is made at most twice), so every order pays for the machine."""
    token, machine = 0, 4
    consumers = [(bits(token), 0, bits(1 + g), bits(token)) for g in range(3)]
    producers = [(0, bits(token), bits(token), 0), (0, bits(token), bits(token), 0),
                 (bits(machine), bits(token), bits(token), 0)]
    pos, neg, add, delete = (list(x) for x in zip(*(consumers + producers)))
    problem = instant_problem(pos, neg, add, delete, goal=bits(1, 2, 3))
    rho = np.zeros(5)
    rho[machine] = 0.3
    state = OrderState(0, rho, np.zeros(0))
    search = OrderSearch(problem, state)
    assert search.landmarks() == bits(machine)
    assert search.relaxed_bound(search.root()) == pytest.approx(0.3)
    assert best_order(problem, state).order.q == pytest.approx(0.3)


def test_running_example_machine_landmark(example_task):
    """The running example with the machine believed on with 0.3: every order pays for
    (machine_on m0) (switch it on, 0.7, or load hoping it is on, 0.3), the root bound is the
    optimum, and best_order is the enumeration's argmax."""
    plan = separate(example_task, TimeTriggeredPlan.from_text(PAPER_PLAN), EPS)
    graph = build_plan_graph(example_task, plan, EPS)
    problem = OrderProblem.from_graph(graph.adaptable())
    exact = OrderState.deterministic(example_task.init_bits(), example_task.num_props,
                                     example_task.init_values)
    rho = exact.rho.copy()
    machine = example_task.prop_index["(machine_on m0)"]
    rho[machine] = 0.3
    state = OrderState(exact.props, rho, exact.values)
    for skip in (True, False):
        search = OrderSearch(problem, state, skip=skip)
        assert search.landmarks() == 1 << machine
        assert math.isclose(search.relaxed_bound(search.root()), 0.7)
        enumerated = argmax_order(generate_plans(problem, state, skip=skip).orders, problem)
        best = best_order(problem, state, skip=skip)
        assert best.order.nodes == enumerated.nodes and best.order.q == enumerated.q
        assert best.order.q == pytest.approx(0.7)


def test_executed_start_does_not_make_its_end_unavailable():
    """A node the plan orders after a start (3 after 1) skips the start's end only while the
    start is open: after the start has happened its end stays available. The landmark task
    used to make the end unavailable anyway, so it proved a landmark the order 1, 3, 2 does
    not pay for (3 adds the uncertain proposition 0 that the end needs) and best_order
    returned 1, 2, 3 (Q 0.25) instead of 1, 3, 2 (Q 1)."""
    from planexec_env.plans.stn import INF
    from test_orders import build

    spec = ([0, 1, 2, 3], [-1, 2, 1, -1], [0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 2, 1],
            [0, 0, 0, 0], 3, [(1, 2, 1.0, 1.0), (1, 2, 0.001, INF), (1, 3, 0.001, INF),
                              (0, 1, 0.0, 0.0)], [0.0, 0.0, 1.0, 1.0])
    problem, state = build(spec, (0, [0.25, 0.0, 0.0, 0.0], {}, 0.0))
    assert OrderSearch(problem, state).landmarks() == 0
    check_admissible(problem, state, True)
    best = best_order(problem, state).order
    assert best.nodes == (1, 3, 2) and best.q == 1.0
