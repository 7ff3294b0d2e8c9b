"""Plan patching (planexec_env.sim.patch) and the relaxed proof that deadlines are lost
(planexec_env.task.reachability), on the running example worked by hand and against
brute-force and planner oracles."""

import itertools
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planexec_env.sim.patch import patch_sequence
from planexec_env.task import load_task
from planexec_env.task.reachability import _matching_size, unreachable_goals
from planexec_env.task.temporal_groups import temporal_groups
from planexec_env.task.sequential import reaches_goal, sequential_view

# The running example's plan (planexec plan ... running_example.pddl), as a sequence
PLAN = ["(goto_waypoint r0 wp1 m0)", "(goto_waypoint r1 wp0 m0)", "(switch_machine_on r1 m0)",
        "(wait_load_at_machine r0 r1 m0)", "(goto_waypoint r0 m0 wp1)", "(ask_unload r0 wp1)",
        "(wait_unload r0 wp1)"]


def _index(task, name):
    return next(a.index for a in task.actions if a.name == name)


def _prop(task, text):
    return task.propositions.index(text)


def _after(task, names):
    """The state after ``names`` from the initial state (sequential view)."""
    view = sequential_view(task)
    props, values = task.init_bits(), task.init_values.copy()
    for name in names:
        a = view[_index(task, name)]
        assert a.applicable(props, values), name
        props, values = a.apply(props, values)
    return props, values


def test_a_machine_that_switched_itself_on_drops_the_planned_switch_on(example_task):
    t = example_task
    props, values = _after(t, PLAN[:2])
    props |= 1 << _prop(t, "(machine_on m0)")     # the event: m0 started by itself
    rest = [_index(t, n) for n in PLAN[2:]]
    patched = patch_sequence(t, rest, props, values)
    assert patched == tuple(rest[1:])


def test_a_machine_that_switched_itself_off_gets_a_switch_on_before_the_load(example_task):
    t = example_task
    props, values = _after(t, PLAN[:3])
    props &= ~(1 << _prop(t, "(machine_on m0)"))  # the event: m0 stopped
    rest = [_index(t, n) for n in PLAN[3:]]
    patched = patch_sequence(t, rest, props, values)
    # both robots are at m0: the lower ground index of the two switch_on actions is inserted
    switch_ons = sorted(_index(t, f"(switch_machine_on {r} m0)") for r in ("r0", "r1"))
    assert patched == (switch_ons[0],) + tuple(rest)


def test_a_sequence_that_needs_no_patch_or_cannot_be_patched_gives_none(example_task):
    t = example_task
    props, values = _after(t, PLAN[:2])
    rest = [_index(t, n) for n in PLAN[2:]]
    assert patch_sequence(t, rest, props, values) is None             # applies as it is
    assert patch_sequence(t, rest[:1], props, values) is None          # misses the delivery


@settings(max_examples=60, deadline=None)
@given(prefix=st.integers(0, len(PLAN)), flips=st.lists(st.integers(0, 17), max_size=3),
       drop=st.lists(st.integers(0, 6), max_size=2), insert=st.lists(st.integers(0, 25),
                                                                      max_size=2))
def test_every_patch_applies_reaches_the_goal_and_stays_within_its_edits(
        example_task, prefix, flips, drop, insert):
    t = example_task
    props, values = _after(t, PLAN[:prefix])
    for p in flips:
        props ^= 1 << p
    rest = [_index(t, n) for n in PLAN[prefix:]]
    for k in drop:
        if k < len(rest):
            rest.pop(k)
    for a in insert:
        rest.insert(a % (len(rest) + 1), a)
    patched = patch_sequence(t, rest, props, values, max_patches=3)
    if patched is not None:
        assert reaches_goal(t, patched, props, values)
        assert abs(len(patched) - len(rest)) <= 3
    elif not reaches_goal(t, rest, props, values):
        # no patch found: then no single deletion at the first failing step fixes it
        view = sequential_view(t)
        p, v, k = props, np.array(values, float), 0
        while k < len(rest) and view[rest[k]].applicable(p, v):
            p, v = view[rest[k]].apply(p, v)
            k += 1
        if k < len(rest):
            assert not reaches_goal(t, rest[:k] + rest[k + 1:], props, values)


# --- temporal relaxed reachability ----------------------------------------------------------

# By hand: r0 reaches m0 at 14 (r1 at 9, and m0 is on at 14) and loads until 29. Deletes
# ignored, r0 is still "at" wp1, so it asks at once (29-34), and wait_unload, which needs
# (delivery_destination wp1) over all of its 15, ends at 49: the relaxation alone proves a
# deadline before 49 lost. The pairs add that the robot loaded at m0 (it holds (robot_at r0 m0)
# over the load) reaches wp1 only 14 later: it asks 43-48 and unloads 48-63, the makespan of
# the real plan, so every deadline before 63 is proved lost.
@pytest.mark.parametrize("deadline, weak, strong", [
    (10, True, True), (48.5, True, True), (49.5, False, True), (62.5, False, True),
    (63.5, False, False), (80, False, False)])
def test_the_running_example_deadline_is_proved_lost_before_49_then_63(
        deadline_example, domain_file, deadline, weak, strong):
    t = load_task(domain_file, deadline_example(deadline))
    tils = [(x.time, x.prop, x.value) for x in t.tils]
    relaxed = unreachable_goals(t, t.init_bits(), t.init_values, tils, strong=False)
    paired = unreachable_goals(t, t.init_bits(), t.init_values, tils)
    assert (relaxed is not None, paired is not None) == (weak, strong)
    for why in (relaxed, paired):
        assert why is None or "(order_delivered wp1)" in why


def test_without_deadlines_nothing_is_proved(example_task):
    t = example_task
    assert unreachable_goals(t, t.init_bits(), t.init_values, []) is None


@pytest.mark.parametrize("deadline", [30, 48.5, 55, 62.5, 63.5, 70])
def test_a_proof_agrees_with_the_planner(deadline_example, domain_file, deadline):
    """The planners (the independent oracle) solve exactly the deadlines not proved lost here:
    on this example the proof is tight (63, the optimal makespan)."""
    from planexec_env.planning import make_planner

    t = load_task(domain_file, deadline_example(deadline))
    tils = [(x.time, x.prop, x.value) for x in t.tils]
    why = unreachable_goals(t, t.init_bits(), t.init_values, tils)
    result = make_planner("portfolio").solve_pddl(t.domain_pddl, t.problem_pddl, 60.0, 0.001)
    assert result.solved == (why is None), (result.status, result.reason, why)


def test_one_load_cannot_serve_two_deliveries(domain_file, tmp_path):
    """tests/data/competing_goals_repair.pddl (worked in its header): only r1's order can reach
    wp1 or wp5 in time, and it serves one of them; with the deadline at 45, r2 delivers wp1
    by 37 and nothing is proved."""
    from planexec_env.planning import make_planner

    source = Path(__file__).parent / "data" / "competing_goals_repair.pddl"
    for deadline, lost in ((None, True), (45, False)):
        text = source.read_text()
        if deadline is not None:
            text = re.sub(r"\(at [0-9.]+ \(not", f"(at {deadline} (not", text)
        problem = tmp_path / f"competing_{deadline}.pddl"
        problem.write_text(text)
        t = load_task(domain_file, problem)
        tils = [(x.time, x.prop, x.value) for x in t.tils]
        assert unreachable_goals(t, t.init_bits(), t.init_values, tils, strong=False) is None
        why = unreachable_goals(t, t.init_bits(), t.init_values, tils)
        assert (why is not None) == lost, why
        if lost:
            assert "use up (carrying_order r1)" in why
            assert "(order_delivered wp1)" in why and "(order_delivered wp5)" in why
        else:
            result = make_planner("portfolio").solve_pddl(t.domain_pddl, problem.read_text(),
                                                           60.0, 0.001)
            assert result.solved, result.reason


def test_robot_positions_are_temporal_groups_and_their_pairs_are_not(example_task):
    t = example_task
    groups = {frozenset(t.propositions[p] for p in g)
              for g in temporal_groups(t, t.init_bits(), frozenset())}
    assert frozenset({"(robot_at r0 wp0)", "(robot_at r0 wp1)", "(robot_at r0 m0)"}) in groups
    # two robots may stand at one waypoint, and a robot may carry while localised
    assert not any("(robot_at r1 wp0)" in g and "(robot_at r0 wp0)" in g for g in groups)
    assert not any("(carrying_order r0)" in g for g in groups)


def test_an_action_that_adds_before_it_deletes_breaks_a_group(tmp_path):
    """``(at ?b *)`` is one place at a time when moving deletes the old place at the start,
    but not when a teleport adds the new place at its start and deletes the old at its end."""
    domain = tmp_path / "d.pddl"
    problem = tmp_path / "p.pddl"
    problem.write_text("""(define (problem p) (:domain d) (:objects b - ball x y - spot)
      (:init (at b x)) (:goal (at b y)))""")
    move = """(:durative-action move :parameters (?b - ball ?f ?t - spot)
      :duration (= ?duration 1)
      :condition (and (at start (at ?b ?f)))
      :effect (and (at start (not (at ?b ?f))) (at end (at ?b ?t))))"""
    teleport = """(:durative-action teleport :parameters (?b - ball ?f ?t - spot)
      :duration (= ?duration 1)
      :condition (and (at start (at ?b ?f)))
      :effect (and (at start (at ?b ?t)) (at end (not (at ?b ?f)))))"""
    for action, group in ((move, True), (teleport, False)):
        domain.write_text(f"""(define (domain d) (:requirements :typing :durative-actions)
          (:types ball spot) (:predicates (at ?b - ball ?s - spot)) {action})""")
        t = load_task(domain, problem)
        found = {frozenset(t.propositions[p] for p in g)
                 for g in temporal_groups(t, t.init_bits(), frozenset())}
        assert (frozenset({"(at b x)", "(at b y)"}) in found) == group


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.integers(0, 5), st.sets(st.integers(0, 4), max_size=3), max_size=6))
def test_the_matching_is_maximum(options):
    """Against brute force over every choice of one option (or none) per key."""
    keys = list(options)
    best = 0
    for choice in itertools.product(*[[None] + sorted(options[k]) for k in keys]):
        used = [c for c in choice if c is not None]
        if len(used) == len(set(used)):
            best = max(best, len(used))
    assert _matching_size(options) == best


def test_a_passed_window_is_lost_from_a_later_state(deadline_example, domain_file):
    """From the state after the drive back (r0 at wp1 with the order; 43 in the plan), the
    request and the unloading take 5 + 15 = 20: a deadline 20.5 ahead may be met, 19.5 is
    lost."""
    t = load_task(domain_file, deadline_example(63.5))
    props, values = _after(t, PLAN[:5])
    til = t.tils[0]
    assert math.isfinite(til.time) and not til.value
    assert unreachable_goals(t, props, values, [(20.5, til.prop, til.value)]) is None
    assert unreachable_goals(t, props, values, [(19.5, til.prop, til.value)]) is not None


def _tightened_states(entry, prefixes, factors):
    """States along ``entry``'s initial plan, its shipped reference plan (sequential view;
    "now" the next step's planned start), with its deadlines brought ``factor`` times as
    near."""
    from planexec_env.planning.reference import shipped_plan

    task = entry.task()
    plan = shipped_plan(task, entry.plan_file).plan
    view = sequential_view(task)
    steps = list(plan.steps)
    for k in prefixes:
        props, values = task.init_bits(), task.init_values.copy()
        for step in steps[:k]:
            props, values = view[_index(task, step.name)].apply(props, values)
        now = steps[k].start
        for factor in factors:
            yield task, props, values, [((x.time - now) * factor, x.prop, x.value)
                                        for x in task.tils if x.time > now]


@pytest.mark.parametrize("name", ["delivery_deadline_00", "delivery_deadline_03"])
def test_no_plan_exists_where_the_stronger_tests_prove_the_goal_lost(name):
    """Soundness against the planner: on states along a plan, with the deadlines 0.35, 0.5 and
    0.75 times as far, the portfolio finds no plan wherever the pairs or the competing goals
    prove the goal lost (and it finds one for some state nothing proves lost).

    The deadlines are due at 1.5x the best known makespan (about 95); these factors bring them
    to about 33, 47 and 71 from the start, as 0.2, 0.3 and 0.45 did to the old 162: on both
    tasks some state is then lost by the relaxed schedule alone, some by the stronger tests
    only, and some by neither."""
    from planexec_env.domains.delivery.suite import load_suite
    from planexec_env.planning import make_planner
    from planexec_env.task.writer import problem_text

    entry = next(e for e in load_suite() if e.name == name)
    # the portfolio's first two rungs (its third, 16x the expansions, took 146 s here and met
    # Kairos' wall clock): a plan from either would refute the proof
    planner = make_planner("portfolio", levels=2)
    proved = solved = 0
    for task, props, values, tils in _tightened_states(entry, (0, 4, 8), (0.35, 0.5, 0.75)):
        if unreachable_goals(task, props, values, tils, strong=False) is not None:
            continue
        why = unreachable_goals(task, props, values, tils)
        text = problem_text(task, props, values, tils=tils, name="tightened")
        if why is not None:
            proved += 1
            result = planner.solve_pddl(task.domain_pddl, text, 60.0, 0.001)
            assert not result.solved, why
        elif not solved:
            solved += planner.solve_pddl(task.domain_pddl, text, 60.0, 0.001).solved
    assert proved >= 1 and solved >= 1, (proved, solved)
