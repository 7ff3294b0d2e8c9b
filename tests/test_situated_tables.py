"""Paper 001's Tables 1/2 (training/situated.py): what counts as solved, the variant with
binding deadlines, and instance 00's numbers as docs/paper-001.md states them."""

import math
import re
from dataclasses import replace

import pytest

from planexec_env.domains.delivery import DOMAIN_FILE
from planexec_env.planning import plan_task
from planexec_env.task import load_task
from training import situated


@pytest.fixture(scope="module")
def instance_00(tmp_path_factory):
    """Instance 00 with 2 robots, both rules: the docs' (deadlines at 1.5 x Kairos' first
    plan) and the binding variant at 1.2 x the best known makespan."""
    folder = tmp_path_factory.mktemp("tasks")
    docs = situated.fault_cases(folder, robots=(2,), instances=1, time_limit=60)
    binding = situated.fault_cases(folder, robots=(2,), instances=1, time_limit=60,
                                   deadline_factor=1.2)
    return {c.name: c for c in docs + binding}


def _table_cells(table, instance="00"):
    line = next(x for x in table.splitlines() if x.startswith(f"| {instance} |"))
    return [c.strip() for c in line.strip("|").split("|")[1:]]


def test_goal_reached_before_the_failure_is_solved(instance_00):
    case = instance_00["fault_00_r2"]
    late = replace(case, name="fault_00_r2_late", fail_time=round(case.makespan + 10, 3),
                   fix_time=round(case.makespan + 40, 3))
    row = situated.run_case(late, "R", time_limit=60)
    assert row["solved"] and row["before_failure"]
    assert row["gat"] is None and row["replans"] == 0
    assert row["goal_time"] <= case.makespan + 1e-3
    twin = {**row, "method": "B"}
    table = situated.gat_table([row, twin], False, (2,))
    assert _table_cells(table) == ["before", "before"]
    assert "| SOLVED | 1 | 1 |" in table and "| Avg. GAT | - | - |" in table


def test_binding_deadlines_at_the_factor_of_the_best_known_makespan(instance_00):
    free, timed = instance_00["fault_00_r2_best"], instance_00["fault_00_r2_deadline_x120"]
    task = load_task(DOMAIN_FILE, free.problem_file, dynamic=situated.FAULT_PREDICATES)
    makespans = [plan_task(task, planner=p, time_limit=60).plan.makespan
                 for p in ("kairos", situated.BEST_PLANNER)]
    assert timed.best_makespan == free.best_makespan == round(min(makespans), 3)
    assert timed.deadline == math.ceil(1.2 * min(makespans) * 1000) / 1000
    assert timed.deadline_factor == 1.2 and free.deadline is None
    with open(timed.problem_file) as f:
        text = f.read()
    tils = re.findall(r"\(at ([0-9.]+) \(not \(delivery_destination (wp\d+)\)\)\)", text)
    assert len(tils) == 3 and {float(t) for t, _ in tils} == {timed.deadline}
    # the first plans are the best planner's; the failure is drawn from the same numbers
    assert free.first_planner == timed.first_planner == "best"
    assert free.makespan == round(makespans[1], 3)
    assert free.machine == timed.machine
    assert free.fail_time / free.makespan == pytest.approx(timed.fail_time / timed.makespan,
                                                           abs=1e-4)
    # the docs' rule: 1.5 x the first (Kairos) plan's makespan, which is far looser
    docs = instance_00["fault_00_r2_deadline"]
    assert docs.deadline == math.ceil(1.5 * makespans[0] * 1000) / 1000
    assert docs.deadline > 2 * timed.best_makespan


def test_instance_00_gives_the_documented_numbers(instance_00, tmp_path):
    """docs/paper-001.md, instance 00 with 2 robots (the sweep is deterministic: Kairos and
    LPG-td are bounded by search effort, the world by nominal durations)."""
    rows = situated.run_sweep(instance_00.values(), tmp_path / "runs.jsonl", time_limit=60)
    if any(r["clock_limited"] for r in rows):
        pytest.skip("a planner call hit its wall-clock safety net (machine too loaded)")
    gat = {(r["name"], r["method"]): r["gat"] for r in rows}
    assert all(r["solved"] and not r["before_failure"] for r in rows)
    expected = {"fault_00_r2": (77.65, 87.65), "fault_00_r2_deadline": (37.136, 37.136),
                "fault_00_r2_best": (66.211, 66.211),
                "fault_00_r2_deadline_x120": (92.189, 92.189)}
    assert {name: (gat[(name, "R")], gat[(name, "B")]) for name in expected} == expected
