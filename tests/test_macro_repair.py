"""SPMA, CLMA and LPG-ADAPT (paper 002) on the paper's running example (numeric ZenoTravel:
a1 carries p1 from c1 to c2; the new goal also wants p2 in c3) and on the delivery domain."""

from pathlib import Path

import pytest

from baselines.macro_repair import (LpgAdaptRepairer, MacroRepairer, clma_macros,
                                    macro_distance, plan_distance, spma_macros,
                                    splitting_points)
from planexec_env.planning.validate import validate
from planexec_env.sim.repair import RepairRequest
from planexec_env.task import load_task
from planexec_env.task.classical import classical_domain
from planexec_env.task.macros import build_macro
from planexec_env.task.sequential import sequential_view

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def zeno():
    return load_task(DATA / "zeno_domain.pddl", DATA / "zeno_problem.pddl")


def _plan(task, *steps):
    return [task.action(name, list(args)).index for name, *args in steps]


PAPER_PLAN = (("board", "p1", "a1", "c1"), ("fly", "a1", "c1", "c2"),
              ("debark", "p1", "a1", "c2"))


def _with_fuel(task, fuel):
    values = task.init_values.copy()
    values[task.fluent_index["(fuel a1)"]] = fuel
    return values


def test_plan_distance():
    assert plan_distance([1, 2, 3], [1, 2, 3]) == 0
    assert plan_distance([1, 2, 3], [3, 2, 1]) == 0          # actions, not their order
    assert plan_distance([1, 2, 3], [1, 4]) == 3             # 2, 3 out; 4 in
    assert plan_distance([1, 1, 2], [1, 2]) == 1             # multisets


def test_clma_keeps_the_whole_plan_when_only_the_goal_changed(zeno):
    """Paper 002, running example: every action is still applicable, the only open
    condition is in the goal, so CLMA makes one macro: the whole plan."""
    steps = _plan(zeno, *PAPER_PLAN)
    assert splitting_points(zeno, steps, zeno.init_bits(), zeno.init_values) == [0, 3]
    [macro] = clma_macros(zeno, steps, zeno.init_bits(), zeno.init_values)
    assert macro.steps == tuple(steps)


def test_spma_takes_prefixes_and_suffixes(zeno):
    """K = 6: three prefixes and three suffixes of two or more actions; here there are two of
    each, the whole plan among both: three distinct macros (the paper also counts three)."""
    steps = _plan(zeno, *PAPER_PLAN)
    macros = spma_macros(zeno, steps, zeno.init_bits(), zeno.init_values)
    assert sorted(m.steps for m in macros) == sorted(
        [tuple(steps[:2]), tuple(steps), tuple(steps[1:])])


def test_distance_D_by_hand(zeno):
    """D = unmet preconditions + goals not added + goals deleted + Euclidean distance of the
    unmet numeric conditions. Goal: p1 in c2 and p2 in c3."""
    steps = _plan(zeno, *PAPER_PLAN)
    whole, tail = build_macro(zeno, steps), build_macro(zeno, steps[1:])
    props = zeno.init_bits()
    assert macro_distance(whole, zeno, props, zeno.init_values) == 1       # p2 in c3
    assert macro_distance(tail, zeno, props, zeno.init_values) == 2        # + (in p1 a1)
    # with 10 units of fuel, fly's fuel >= 20 is 10 away (a hyperplane with normal (1))
    assert macro_distance(whole, zeno, props, _with_fuel(zeno, 10.0)) == pytest.approx(11.0)


def test_clma_splits_at_open_preconditions_and_goal_threats(zeno):
    task = zeno
    steps = _plan(task, *PAPER_PLAN)
    # too little fuel: fly (index 1) has an open precondition
    assert splitting_points(task, steps, task.init_bits(), _with_fuel(task, 10.0)) == [0, 1, 3]
    [macro] = clma_macros(task, steps, task.init_bits(), _with_fuel(task, 10.0))
    assert macro.steps == tuple(steps[1:])          # one-action fragments are left out
    # boarding p1 again in c2 deletes the goal fact (located p1 c2): a point after it
    longer = _plan(task, *PAPER_PLAN, ("board", "p1", "a1", "c2"), ("fly", "a1", "c2", "c3"))
    assert splitting_points(task, longer, task.init_bits(), task.init_values) == [0, 4, 5]


def test_enhanced_domain_expands_macros(zeno):
    steps = _plan(zeno, *PAPER_PLAN)
    macro = build_macro(zeno, steps)
    domain = classical_domain(zeno, [macro])
    assert domain.expand(["pe_macro_0", f"pe_{steps[0]}"]) == steps + [steps[0]]
    assert "(:action pe_macro_0" in domain.text
    with pytest.raises(KeyError, match="pe_nope"):
        domain.expand(["pe_nope"])


@pytest.mark.parametrize("strategy", ["clma", "spma", "none"])
def test_macro_repair_gives_a_valid_plan(zeno, strategy):
    """The repaired plan, re-timed, is valid for the task by unified-planning's validator
    (the request's state is the initial state here)."""
    steps = _plan(zeno, *PAPER_PLAN)
    request = RepairRequest(zeno, zeno.init_bits(), zeno.init_values.copy(), [], None, 0.0,
                            pending=tuple(steps))
    repairer = MacroRepairer(strategy, "kairos", time_limit=30)
    result = repairer.repair(request)
    assert result.ok, result.reason
    assert validate(zeno, result.plan), validate(zeno, result.plan).reason
    assert repairer.last["distance"] == plan_distance(steps, repairer.last["actions"])
    view = sequential_view(zeno)
    props, values = zeno.init_bits(), zeno.init_values.copy()
    for a in repairer.last["actions"]:
        assert view[a].applicable(props, values)
        props, values = view[a].apply(props, values)
    assert zeno.goal_reached(props, values)


def test_lpg_adapt_repairs_the_delivery_example(example_task):
    plan_actions = _plan(example_task, ("goto_waypoint", "r0", "wp1", "m0"),
                         ("goto_waypoint", "r1", "wp0", "m0"),
                         ("switch_machine_on", "r1", "m0"))
    request = RepairRequest(example_task, example_task.init_bits(),
                            example_task.init_values.copy(), [], None, 0.0,
                            pending=tuple(plan_actions))
    result = LpgAdaptRepairer(time_limit=20).repair(request)
    assert result.ok, result.reason
    assert validate(example_task, result.plan)


def test_macro_repair_needs_idle(zeno):
    request = RepairRequest(zeno, zeno.init_bits(), zeno.init_values.copy(), [(0, 0.0)], None,
                            1.0)
    assert not MacroRepairer("clma").repair(request).ok
    with pytest.raises(ValueError, match="unknown strategy"):
        MacroRepairer("nope")
