"""PlanGraph of the paper's running example (Figures 2 and 3), exports."""

import pytest

from planexec_env.planning import TimeTriggeredPlan, separate
from planexec_env.plans import CAUSAL, DURATION, INTERFERENCE, build_plan_graph
from test_planning import PAPER_PLAN

EPS = 0.001
INF = float("inf")

# Worked out by hand from domain.pddl for the paper's plan, steps A..G in plan order:
# A goto r0 wp1 m0, B goto r1 wp0 m0, C switch_on r0 m0, D load r1 r0 m0, E goto r1 m0 wp1,
# F ask_unload r1 wp1, G wait_unload r1 wp1; "+" start node, "-" end node, "0" plan start.
CAUSAL_EDGES = {
    ("0", "A+"), ("0", "B+"), ("0", "C+"), ("0", "D+"), ("0", "E+"),  # initial state
    ("A-", "C+"), ("A-", "D+"),            # (robot_at r0 m0)
    ("B-", "D+"), ("B-", "E+"),            # (robot_at r1 m0)
    ("B+", "E+"),                          # (battery r1), last written by B's start
    ("C-", "D+"),                          # (machine_on m0)
    ("D-", "F+"), ("D-", "G+"),            # (carrying_order r1)
    ("E-", "F+"), ("E-", "G+"),            # (robot_at r1 wp1)
    ("F-", "G+"),                          # (unload_requested r1 wp1)
}
INTERFERENCE_EDGES = {
    ("B+", "E+"),                          # E reads (battery r1), B decreases it
    ("B-", "E+"),                          # B adds (robot_at r1 m0), E deletes it
    ("D+", "E+"), ("D-", "E+"),            # E deletes D's over-all (robot_at r1 m0)
    ("D-", "G-"),                          # D adds (carrying_order r1), G deletes it
    ("F+", "G-"),                          # G deletes F's at-start (carrying_order r1)
    ("F-", "G-"),                          # F adds (unload_requested ...), G deletes it
}
DURATIONS = {"A": 14, "B": 9, "C": 5, "D": 15, "E": 14, "F": 5, "G": 15}


@pytest.fixture(scope="module")
def graph(example_task):
    plan = separate(example_task, TimeTriggeredPlan.from_text(PAPER_PLAN), EPS)
    return build_plan_graph(example_task, plan, EPS)


def short(graph, n):
    if n == 0:
        return "0"
    return "ABCDEFG"[graph.steps[n]] + ("+" if graph.kinds[n] == 1 else "-")


def edges(graph, label):
    return {(short(graph, s), short(graph, t)): (lb, ub)
            for s, t, lb, ub, _ in graph.edge_set(label)}


def test_nodes(graph):
    assert graph.num_nodes == 1 + 2 * 7
    assert graph.node_name(0) == "plan-start"
    a = graph.find("(goto_waypoint r0 wp1 m0)@start")
    assert graph.partner[a] == graph.find("(goto_waypoint r0 wp1 m0)@end")


def test_figure_2_causal(graph):
    causal = edges(graph, CAUSAL)
    assert set(causal) == CAUSAL_EDGES
    for (source, _), bounds in causal.items():  # 0 < ... < inf -> eps, but the initial
        assert bounds == ((0.0, INF) if source == "0" else (EPS, INF))  # state holds at 0


def test_figure_2_interference(graph):
    interference = edges(graph, INTERFERENCE)
    assert set(interference) == INTERFERENCE_EDGES
    assert all(bounds == (EPS, INF) for bounds in interference.values())


def test_figure_2_durations(graph):
    assert edges(graph, DURATION) == {(f"{k}+", f"{k}-"): (d, d) for k, d in DURATIONS.items()}


def test_figure_3_adaptable_pop(graph):
    pop = graph.adaptable()
    assert not pop.edge_set(CAUSAL)
    assert pop.edge_set() == graph.edge_set(INTERFERENCE) | graph.edge_set(DURATION)
    # switch_on is now free: no edge but its duration
    c = graph.find("(switch_machine_on r0 m0)@start")
    assert {(e.source, e.target) for e in pop.edges if c in (e.source, e.target)} == {
        (c, graph.partner[c])}


def test_networkx_and_dot(graph):
    g = graph.to_networkx()
    assert g.number_of_nodes() == graph.num_nodes
    assert g.number_of_edges() == len(graph.edges)
    labels = {d["label"] for _, _, d in g.edges(data=True)}
    assert labels == {CAUSAL, INTERFERENCE, DURATION}
    dot = graph.to_dot()
    assert dot.startswith('digraph "plan"') and dot.rstrip().endswith("}")
    assert dot.count("color=green") == len(graph.edge_set(CAUSAL))
    assert dot.count("color=red") == len(graph.edge_set(DURATION))
    assert dot.count("color=blue") == len(graph.edge_set(INTERFERENCE))
    assert "[14, 14]" in dot and "[0.001, inf]" in dot



@pytest.mark.parametrize("deadline, consistent", [(100, True), (60, False)])
def test_til_deadline_bounds_the_nodes(deadline_example, deadline, consistent):
    """ask_unload needs the destination at start, wait_unload over all: a TIL removing it
    bounds both nodes of wait_unload and ask_unload's start. At 60 it falls inside the plan's
    wait_unload (53-68): the end must still come before it, so the STN is inconsistent."""
    from planexec_env.domains.delivery import DOMAIN_FILE
    from planexec_env.plans.stn import STN
    from planexec_env.task import load_task

    task = load_task(DOMAIN_FILE, deadline_example(deadline))
    plan = separate(task, TimeTriggeredPlan.from_text(PAPER_PLAN), EPS)
    g = build_plan_graph(task, plan, EPS)
    bounded = {(short(g, t), ub) for s, t, lb, ub, label in g.edge_set(INTERFERENCE)
               if s == 0 and ub < INF}
    assert bounded == {("F+", deadline - EPS), ("G+", deadline - EPS), ("G-", deadline - EPS)}
    stn = STN(g.num_nodes, [(e.source, e.target, e.lb, e.ub) for e in g.edges])
    assert stn.consistent == consistent
