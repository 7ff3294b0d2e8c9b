"""The sequential view of a temporal task and re-timing back into a time-triggered plan."""

import pytest

from planexec_env.planning import PlanCache, plan_task
from planexec_env.planning.validate import validate
from planexec_env.task import load_task
from planexec_env.task.expressions import evaluate
from planexec_env.plans.retiming import retime
from planexec_env.task.sequential import sequential_view, simulate


def names(task, idx):
    return sorted(task.propositions[i] for i in idx)


def test_goto_merged(example_task):
    t = example_task
    a = t.action("goto_waypoint", ["r0", "wp1", "m0"])
    s = sequential_view(t)[a.index]
    assert names(t, s.pre_pos) == ["(localised r0)", "(robot_at r0 wp1)"]
    assert names(t, s.add) == ["(robot_at r0 m0)"]
    assert names(t, s.delete) == ["(robot_at r0 wp1)"]
    (eff,) = s.num_eff
    assert eff.kind == "decrease" and eff.expr == ("c", 14.0)


def test_wait_unload_merged(example_task):
    t = example_task
    s = sequential_view(t)[t.action("wait_unload", ["r1", "wp1"]).index]
    assert names(t, s.pre_pos) == ["(carrying_order r1)", "(robot_at r1 wp1)",
                                   "(unload_requested r1 wp1)"]
    assert names(t, s.add) == ["(order_delivered wp1)"]
    assert names(t, s.delete) == ["(carrying_order r1)", "(unload_requested r1 wp1)"]


def test_numeric_effects_compose_by_substitution(tmp_path):
    domain = tmp_path / "d.pddl"
    domain.write_text("""(define (domain tank)
  (:requirements :typing :durative-actions :numeric-fluents)
  (:predicates (busy))
  (:functions (level))
  (:durative-action pump :parameters ()
    :duration (= ?duration 2)
    :condition (at start (>= (level) 3))
    :effect (and (at start (decrease (level) 3)) (at start (busy))
                 (at end (increase (level) (* (level) 2))) (at end (not (busy))))))""")
    problem = tmp_path / "p.pddl"
    problem.write_text("""(define (problem p) (:domain tank) (:init (= (level) 5))
  (:goal (>= (level) 6)))""")
    task = load_task(domain, problem, use_cache=False)
    s = sequential_view(task)[0]
    (eff,) = s.num_eff
    assert eff.kind == "assign"
    # (5 - 3) + (5 - 3) * 2 = 6: the end effect reads the level the start left
    assert evaluate(eff.expr, task.init_values) == pytest.approx(6.0)
    # busy: added at start, deleted at end -> the merged action leaves it false
    assert len(s.add) == 0 and names(task, s.delete) == ["(busy)"]
    ok, props, values, _ = simulate(task, [0])
    assert ok and task.goal_reached(props, values)


@pytest.mark.parametrize("planner", ["kairos", "lpg"])
def test_round_trip_through_the_sequential_view(example_task, planner):
    plan = plan_task(example_task, planner, time_limit=20, cache=PlanCache()).plan
    order = [example_task.action(s.action, s.args).index for s in plan]
    ok, props, values, _ = simulate(example_task, order)
    assert ok and example_task.goal_reached(props, values)
    timed = retime(example_task, order)
    assert validate(example_task, timed).valid
    assert timed.makespan <= sum(s.duration for s in plan) + 0.001 * len(plan)


def test_simulate_reports_the_first_inapplicable_action(example_task):
    t = example_task
    order = [t.action("goto_waypoint", ["r1", "wp0", "m0"]).index,
             t.action("wait_load_at_machine", ["r1", "r0", "m0"]).index]
    ok, _, _, where = simulate(t, order)
    assert not ok and where == 1


def test_retimed_independent_actions_overlap(example_task):
    t = example_task
    order = [t.action("goto_waypoint", ["r0", "wp1", "m0"]).index,
             t.action("goto_waypoint", ["r1", "wp0", "m0"]).index,
             t.action("switch_machine_on", ["r1", "m0"]).index]
    plan = retime(t, order)
    starts = [s.start for s in plan]
    assert starts[:2] == [0.0, 0.0]  # two robots drive at once
    assert plan.steps[2].start == pytest.approx(9.001)  # after r1 arrives
