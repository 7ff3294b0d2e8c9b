"""Plan patching (planexec_env.sim.patch) and the relaxed proof that deadlines are lost
(planexec_env.task.reachability), on the running example worked by hand and against
brute-force and planner oracles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planexec_env.sim.patch import patch_sequence
from planexec_env.task import load_task
from planexec_env.task.reachability import unreachable_goals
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
# (delivery_destination wp1) over all of its 15, ends at 49: a deadline before 49 is proved
# lost. (The real plan drives back first and ends at 63: deadlines in 49-63 are lost too,
# but not proved here; the planner is called for them.)
@pytest.mark.parametrize("deadline, lost", [(10, True), (48.5, True), (49.5, False),
                                            (63.5, False), (80, False)])
def test_the_running_example_deadline_is_proved_lost_before_49(deadline_example, domain_file,
                                                                deadline, lost):
    t = load_task(domain_file, deadline_example(deadline))
    tils = [(x.time, x.prop, x.value) for x in t.tils]
    why = unreachable_goals(t, t.init_bits(), t.init_values, tils)
    assert (why is not None) == lost
    if lost:
        assert "(order_delivered wp1)" in why


def test_without_deadlines_nothing_is_proved(example_task):
    t = example_task
    assert unreachable_goals(t, t.init_bits(), t.init_values, []) is None


@pytest.mark.parametrize("deadline", [30, 48.5, 63.5, 70])
def test_a_proof_agrees_with_the_planner(deadline_example, domain_file, deadline):
    """The planners (the independent oracle) solve exactly the deadlines not proved lost here
    (on this example; in 49-63 neither finds a plan)."""
    from planexec_env.planning import make_planner

    t = load_task(domain_file, deadline_example(deadline))
    tils = [(x.time, x.prop, x.value) for x in t.tils]
    why = unreachable_goals(t, t.init_bits(), t.init_values, tils)
    result = make_planner("portfolio").solve_pddl(t.domain_pddl, t.problem_pddl, 60.0, 0.001)
    assert result.solved == (why is None), (result.status, result.reason, why)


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
