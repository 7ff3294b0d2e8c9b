"""Numeric macro actions (paper 002, Algorithm 1): the paper's hand-worked cases, and macro
execution against executing the sequence step by step."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planexec_env.task import load_task
from planexec_env.task.macros import (CONST, MacroAction, as_macro, bind, build_macro, compose,
                                      linear)
from planexec_env.task.expressions import holds
from planexec_env.task.model import NumericEffect
from planexec_env.task.sequential import sequential_view

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def zeno():
    # capacity kept as a fluent: the macro's condition on it stays symbolic until bound
    return load_task(DATA / "zeno_domain.pddl", DATA / "zeno_problem.pddl",
                     dynamic=("capacity",))


def _step(task, name, *args):
    return task.action(name, list(args)).index


def test_paper_composition_of_two_effects_on_one_fluent():
    """(f, -=, g + 3) then (f, +=, 5) is (f, +=, 2 - g)."""
    f, g = 0, 1
    a = MacroAction("a", (0,), 0, 0, (), 0, 0,
                    (NumericEffect(f, "decrease", ("+", ("f", g), ("c", 3.0))),))
    b = MacroAction("b", (1,), 0, 0, (), 0, 0, (NumericEffect(f, "increase", ("c", 5.0)),))
    [eff] = compose(a, b).num_eff
    assert eff.fluent == f and eff.kind == "increase"
    assert linear(eff.expr) == {g: -1.0, CONST: 2.0}
    values = np.array([10.0, 4.0])
    _, after = compose(a, b).apply(0, values)
    assert after[f] == 10.0 - (4.0 + 3.0) + 5.0


def test_refuel_then_fly_needs_no_fuel_only_capacity(zeno):
    """refuel sets fuel to capacity, so fly's fuel >= 20 regresses to capacity >= 20: no
    condition on fuel is left (refuel's own capacity > fuel is), and binding the macro to a
    task where capacity is 100 drops it; with capacity 10 the macro is infeasible."""
    task = zeno
    fuel, cap = task.fluent_index["(fuel a1)"], task.fluent_index["(capacity a1)"]
    macro = build_macro(task, [_step(task, "refuel", "a1", "c1"),
                               _step(task, "fly", "a1", "c1", "c2")])
    assert macro.name == "(refuel a1 c1)(fly a1 c1 c2)"
    regressed = [c for c in macro.num_pre if fuel not in _fluents(c)]
    assert len(regressed) == 1 and _fluents(regressed[0]) == {cap}
    values = task.init_values.copy()
    for capacity, ok in ((20.0, True), (19.9, False), (100.0, True)):
        values[cap] = capacity
        assert holds(regressed[0], values) == ok     # capacity >= 20
    assert {task.propositions[i] for i in _bits(macro.pre_pos)} == {"(located a1 c1)"}
    effects = {e.fluent: e for e in macro.num_eff}
    assert effects[fuel].kind == "assign" and linear(effects[fuel].expr) == {cap: 1.0,
                                                                            CONST: -20.0}
    values = task.init_values.copy()
    assert len(bind(macro, [cap], values).num_pre) == len(macro.num_pre) - 1
    values[cap] = 10.0
    assert bind(macro, [cap], values) is None


def test_board_then_fly_then_debark(zeno):
    """The running example's plan as one macro: p1 in c1 ends in c2, a1 burns 20."""
    task = zeno
    steps = [_step(task, "board", "p1", "a1", "c1"), _step(task, "fly", "a1", "c1", "c2"),
             _step(task, "debark", "p1", "a1", "c2")]
    macro = build_macro(task, steps)
    pre = {task.propositions[i] for i in _bits(macro.pre_pos)}
    assert pre == {"(located p1 c1)", "(located a1 c1)"}
    add = {task.propositions[i] for i in _bits(macro.add)}
    assert add == {"(located p1 c2)", "(located a1 c2)"}
    delete = {task.propositions[i] for i in _bits(macro.delete)}
    # board adds (in p1 a1) and debark deletes it: the progressed delete list keeps it
    assert delete == {"(located p1 c1)", "(located a1 c1)", "(in p1 a1)"}
    effects = {task.fluents[e.fluent]: e for e in macro.num_eff}
    assert linear(effects["(onboard a1)"].expr) == {CONST: 0.0}  # +1 then -1
    assert effects["(fuel a1)"].kind == "decrease"
    assert linear(effects["(fuel a1)"].expr) == {CONST: 20.0}
    props, values = macro.apply(task.init_bits(), task.init_values)
    assert values[task.fluent_index["(fuel a1)"]] == 10.0
    assert values[task.fluent_index["(total-fuel-used)"]] == 20.0


def test_infeasible_sequences_are_dropped(zeno):
    task = zeno
    # fly away, then board at the city the aircraft left
    assert build_macro(task, [_step(task, "fly", "a1", "c1", "c2"),
                              _step(task, "board", "p1", "a1", "c1")]) is None


def _fluents(c):
    from planexec_env.task.expressions import fluents_of

    return fluents_of(c[1]) | fluents_of(c[2])


def _bits(bits):
    from planexec_env.task.model import bits_of

    return bits_of(bits)


def _walk(task, rng, length, props=None, values=None):
    """A random applicable sequence of the sequential view from a state."""
    view = sequential_view(task)
    props = task.init_bits() if props is None else props
    values = task.init_values.copy() if values is None else values
    steps = []
    for _ in range(length):
        options = [a.index for a in view if a.applicable(props, values)]
        if not options:
            break
        a = int(rng.choice(options))
        steps.append(a)
        props, values = view[a].apply(props, values)
    return steps, props, values


def _run(task, steps, props, values):
    view = sequential_view(task)
    for a in steps:
        if not view[a].applicable(props, values):
            return None
        props, values = view[a].apply(props, values)
    return props, values


@pytest.mark.parametrize("which", ["zeno", "delivery"])
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), length=st.integers(1, 6), offset=st.integers(0, 4))
def test_macro_equals_its_sequence(which, seed, length, offset, zeno, example_task):
    """From states reached by a random walk, a macro is applicable exactly when its sequence
    is, and leads to the same state (propositions and numeric values)."""
    task = zeno if which == "zeno" else example_task
    rng = np.random.default_rng(seed)
    steps, _, _ = _walk(task, rng, length)
    if not steps:
        return
    macro = build_macro(task, steps)
    assert macro is not None and macro.steps == tuple(steps)
    _, props, values = _walk(task, rng, offset)   # another state to try it in
    for state in ((task.init_bits(), task.init_values.copy()), (props, values)):
        expected = _run(task, steps, *state)
        assert macro.applicable(*state) == (expected is not None)
        if expected is not None:
            got = macro.apply(*state)
            assert got[0] == expected[0]
            assert np.allclose(got[1], expected[1], equal_nan=True)


def test_one_step_macro_is_the_action(example_task):
    view = sequential_view(example_task)
    for a in view:
        m = as_macro(example_task, a.index)
        assert m.pre_pos == a.pre_pos_bits and m.add == a.add_bits and m.steps == (a.index,)
