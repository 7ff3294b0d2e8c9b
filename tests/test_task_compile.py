"""The compiled running example checked against facts worked out by hand from the PDDL."""

import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE, SUITE_DIR
from planexec_env.errors import PDDLError
from planexec_env.task import compile_files, load_task
from planexec_env.task.expressions import evaluate


def names(task, indices):
    return sorted(task.propositions[i] for i in indices)


def test_types_and_objects(example_task):
    t = example_task
    assert t.domain_name == "robot_delivery"
    assert t.types["machine"] == "waypoint"
    assert t.objects == {"r0": "robot", "r1": "robot", "wp0": "waypoint", "wp1": "waypoint",
                         "m0": "machine"}
    # a machine is a waypoint: subtypes count as objects of the parent type
    assert t.objects_of_type("waypoint") == ["wp0", "wp1", "m0"]


def test_ground_action_count(example_task):
    # goto: 2 robots x 3*2 ordered pairs of distinct places (distance ?w ?w is undefined) = 12
    # localise: 2 x 3 = 6; switch_machine_on: 2 x 1 machine = 2; wait_load: 2 ordered robot
    # pairs (r != helper) = 2; ask_unload / wait_unload only at the destination wp1: 2 + 2.
    # recharge: no charging station -> pruned.
    schemas = [a.schema for a in example_task.actions]
    assert len(schemas) == 26
    assert {s: schemas.count(s) for s in set(schemas)} == {
        "goto_waypoint": 12, "localise": 6, "switch_machine_on": 2,
        "wait_load_at_machine": 2, "ask_unload": 2, "wait_unload": 2}


def test_snap_actions_of_load(example_task):
    t = example_task
    a = t.action("wait_load_at_machine", ["r1", "r0", "m0"])
    assert a.durative and a.duration == (15.0, 15.0)
    assert names(t, a.start.pre_pos) == ["(machine_on m0)", "(robot_at r0 m0)",
                                         "(robot_at r1 m0)"]
    assert names(t, a.start.pre_neg) == ["(carrying_order r1)"]
    assert names(t, a.inv_pos) == ["(machine_on m0)", "(robot_at r0 m0)", "(robot_at r1 m0)"]
    assert len(a.start.add) == 0 and len(a.start.delete) == 0
    assert names(t, a.end.add) == ["(carrying_order r1)"]
    assert a.start.name == "(wait_load_at_machine r1 r0 m0)@start"
    assert a.start.kind == "start" and a.end.kind == "end"


def test_goto_numeric(example_task):
    t = example_task
    a = t.action("goto_waypoint", ["r0", "wp1", "m0"])
    assert a.duration == (14.0, 14.0)  # (distance wp1 m0) = 14
    battery = t.fluent_index["(battery r0)"]
    (eff,) = a.start.num_eff
    assert (eff.fluent, eff.kind, eff.expr) == (battery, "decrease", ("c", 14.0))
    (cond,) = a.start.num_pre
    values = t.init_values.copy()
    from planexec_env.task.expressions import holds
    assert holds(cond, values)
    values[battery] = 13.0
    assert not holds(cond, values)
    assert names(t, a.start.delete) == ["(robot_at r0 wp1)"]
    assert names(t, a.end.add) == ["(robot_at r0 m0)"]
    assert "(distance wp1 m0)" in t.static_fluents  # static: folded, not a state fluent
    assert t.fluents == ("(battery r0)", "(battery r1)")


def test_initial_state_and_goal(example_task):
    t = example_task
    assert names(t, np.flatnonzero(t.init_props)) == [
        "(localised r0)", "(localised r1)", "(robot_at r0 wp1)", "(robot_at r1 wp0)"]
    assert names(t, t.goal_pos) == ["(order_delivered wp1)"]
    assert t.metric == "makespan"
    assert list(t.init_values) == [1000.0, 1000.0]
    assert not t.goal_reached(t.init_bits(), t.init_values)


def test_bitsets_match_arrays(example_task):
    for snap in example_task.snap_actions:
        for field in ("pre_pos", "pre_neg", "add", "delete"):
            bits = getattr(snap, field + "_bits")
            assert [i for i in range(example_task.num_props) if bits >> i & 1] == \
                list(getattr(snap, field))


def test_pickle_round_trip_and_stable_hash(example_task, tmp_path):
    clone = pickle.loads(pickle.dumps(example_task))
    assert clone.content_hash == example_task.content_hash
    assert clone.action_index == example_task.action_index
    fresh = compile_files(DOMAIN_FILE, RUNNING_EXAMPLE)
    assert fresh.content_hash == example_task.content_hash
    other = compile_files(DOMAIN_FILE, SUITE_DIR / "delivery_00.pddl")
    assert other.content_hash != example_task.content_hash


def test_disk_cache_compiles_once(tmp_path, monkeypatch):
    first = load_task(DOMAIN_FILE, RUNNING_EXAMPLE, cache=tmp_path)
    assert len(list((tmp_path / "tasks").glob("*.json"))) == 1

    def no_compile(*a, **k):
        raise AssertionError("compiled again despite the cache")
    monkeypatch.setattr("planexec_env.task.loader.compile_files", no_compile)
    second = load_task(DOMAIN_FILE, RUNNING_EXAMPLE, cache=tmp_path)
    assert second.content_hash == first.content_hash


def test_changed_file_invalidates_cache(tmp_path):
    problem = tmp_path / "p.pddl"
    problem.write_text(RUNNING_EXAMPLE.read_text())
    a = load_task(DOMAIN_FILE, problem, cache=tmp_path)
    problem.write_text(RUNNING_EXAMPLE.read_text().replace("(distance wp1 m0) 14",
                                                           "(distance wp1 m0) 15"))
    b = load_task(DOMAIN_FILE, problem, cache=tmp_path)
    assert a.content_hash != b.content_hash
    assert b.action("goto_waypoint", ["r0", "wp1", "m0"]).duration == (15.0, 15.0)


def test_timed_initial_literals_are_deadlines():
    task = load_task(DOMAIN_FILE, SUITE_DIR / "delivery_deadline_00.pddl")
    import json
    manifest = json.loads((SUITE_DIR / "manifest.json").read_text())
    entry = next(t for t in manifest["tasks"] if t["name"] == "delivery_deadline_00")
    assert len(task.tils) == 3
    for til in task.tils:
        assert til.time == pytest.approx(entry["deadline"])
        assert not til.value
        assert task.propositions[til.prop].startswith("(delivery_destination ")
    # the destination is dynamic now (a TIL deletes it): wait_unload keeps it over all
    w = task.propositions[task.tils[0].prop].split()[1].rstrip(")")
    unload = task.action("wait_unload", ["r0", w])
    assert task.tils[0].prop in unload.inv_pos


def test_instantaneous_actions_negative_goals_and_assign(tmp_path):
    domain = tmp_path / "d.pddl"
    domain.write_text("""(define (domain lamp)
  (:requirements :strips :typing :negative-preconditions :numeric-fluents)
  (:types lamp)
  (:predicates (on ?l - lamp) (broken ?l - lamp))
  (:functions (uses ?l - lamp) (limit))
  (:action toggle_on :parameters (?l - lamp)
    :precondition (and (not (on ?l)) (not (broken ?l)) (< (uses ?l) (limit)))
    :effect (and (on ?l) (increase (uses ?l) 1)))
  (:action reset :parameters (?l - lamp)
    :precondition (on ?l)
    :effect (and (not (on ?l)) (assign (uses ?l) 0))))""")
    problem = tmp_path / "p.pddl"
    problem.write_text("""(define (problem p) (:domain lamp) (:objects a b - lamp)
  (:init (broken b) (= (uses a) 0) (= (uses b) 0) (= (limit) 2))
  (:goal (and (on a) (not (on b)))))""")
    task = load_task(domain, problem, use_cache=False)
    on = task.action("toggle_on", ["a"])
    assert not on.durative and on.end is None and on.start.kind == "instant"
    # broken is static (no action changes it): (not (broken a)) is folded away and
    # toggle_on b, whose static condition is false, is pruned
    assert names(task, on.start.pre_neg) == ["(on a)"]
    with pytest.raises(KeyError, match="toggle_on b"):
        task.action("toggle_on", ["b"])
    assert names(task, task.goal_neg) == ["(on b)"]
    reset = task.action("reset", ["a"])
    (eff,) = reset.start.num_eff
    assert eff.kind == "assign" and evaluate(eff.expr, task.init_values) == 0.0
    assert on.start.applicable(task.init_bits(), task.init_values)
    values = task.init_values.copy()
    values[task.fluent_index["(uses a)"]] = 2  # not below the limit
    assert not on.start.applicable(task.init_bits(), values)


@pytest.mark.parametrize("use_cache", [True, False])
def test_problem_naming_another_domain_is_rejected(tmp_path, use_cache):
    problem = tmp_path / "p.pddl"
    problem.write_text(RUNNING_EXAMPLE.read_text().replace(
        "(:domain robot_delivery)", "; (:domain robot_delivery) in a comment does not count\n"
        "  (:domain  Warehouse )"))
    with pytest.raises(PDDLError, match="problem declares domain 'Warehouse' but the domain "
                                        "file defines 'robot_delivery'") as info:
        load_task(DOMAIN_FILE, problem, cache=tmp_path, use_cache=use_cache)
    assert info.value.file == str(problem)
    assert info.value.line == 6  # the (:domain ...) clause, after the comment line
    assert not (tmp_path / "tasks").exists()


def test_domain_names_compare_case_insensitively(tmp_path):
    problem = tmp_path / "p.pddl"
    problem.write_text(RUNNING_EXAMPLE.read_text().replace("(:domain robot_delivery)",
                                                           "(:DOMAIN Robot_Delivery)"))
    task = load_task(DOMAIN_FILE, problem, cache=tmp_path)
    assert task.domain_name == "robot_delivery"


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12))
def test_number_literals_read_back_exactly_and_have_no_exponent(x):
    from planexec_env.task.writer import number_literal

    text = number_literal(x)
    assert "e" not in text.lower() and float(text) == x

