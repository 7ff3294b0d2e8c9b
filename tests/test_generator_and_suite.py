"""The problem generator and the shipped 39-task paper suite."""

import json
import math

import pytest

from planexec_env.domains.delivery import DOMAIN_FILE, SUITE_DIR, generate
from planexec_env.domains.delivery.suite import load_suite
from planexec_env.planning import plan_task
from planexec_env.planning.validate import validate
from planexec_env.task import load_task


def test_same_seed_same_problem():
    a = generate(7, machines=4, locations=6, orders=3)
    b = generate(7, machines=4, locations=6, orders=3)
    assert a.to_pddl() == b.to_pddl()
    assert generate(8, machines=4, locations=6, orders=3).to_pddl() != a.to_pddl()


@pytest.mark.parametrize("seed", range(20))
def test_layout_invariants(seed):
    p = generate(seed, machines=5, locations=8, orders=3)
    places = p.waypoints + p.machines
    assert len(p.robots) == 3 and len(p.machines) == 5 and len(p.waypoints) == 9
    for a in places:
        for b in places:
            if a != b:
                d = p.distances[(a, b)]
                assert d == p.distances[(b, a)] and 1 <= d <= 36
                exact = math.dist(p.positions[a], p.positions[b])
                assert d == max(1, min(36, round(exact)))
    assert len(set(p.destinations)) == 3 and "wp0" not in p.destinations


def test_generated_problem_compiles(tmp_path):
    p = generate(3, machines=3, locations=4, orders=2)
    path = tmp_path / "p.pddl"
    path.write_text(p.to_pddl())
    task = load_task(DOMAIN_FILE, path)
    assert sorted(task.propositions[i] for i in task.goal_pos) == sorted(
        f"(order_delivered {w})" for w in p.destinations)
    assert sum(task.init_props) == 6  # 3 robots at wp0, all localised; machines off
    assert not any("machine_on" in task.propositions[i] for i in task.init_props.nonzero()[0])


def test_bad_generator_arguments():
    with pytest.raises(ValueError, match="orders"):
        generate(0, locations=2, orders=3)
    with pytest.raises(ValueError, match="two robots"):
        generate(0, robots=1)


def test_suite_layout():
    entries = load_suite()
    assert len(entries) == 39
    free = [e for e in entries if not e.deadlines]
    timed = [e for e in entries if e.deadlines]
    assert len(free) == 30 and len(timed) == 9
    assert sorted({e.orders for e in free}) == [2, 3]
    assert all(e.orders == 3 for e in timed)
    for e in free:
        assert 4 <= e.params["locations"] <= 8 and 3 <= e.params["machines"] <= 5
    manifest = json.loads((SUITE_DIR / "manifest.json").read_text())
    for t in manifest["tasks"]:
        if t["deadlines"]:
            assert t["deadline"] == pytest.approx(1.5 * t["best_makespan"], abs=1e-3)
            # the deadline task is its source task with TILs added
            source = (SUITE_DIR / f"{t['from']}.pddl").read_text()
            text = (SUITE_DIR / t["file"]).read_text()
            assert text.count(f"(at {t['deadline']:.3f} (not (delivery_destination") == 3
            kept = [line for line in text.splitlines()[1:] if "(at " not in line]
            assert kept == source.splitlines()[1:]


def test_every_deadline_free_suite_task_is_solved_by_kairos():
    """Kairos' default search solves every deadline-free task. The deadline tasks, due at 1.5x
    the best known makespan, are beyond its effort bound; their shipped reference plans are
    checked in test_suites.py."""
    failures = []
    for entry in [e for e in load_suite() if not e.deadlines]:
        task = entry.task()
        result = plan_task(task, "kairos", time_limit=30)
        if not result.solved:
            failures.append((entry.name, result.status.value, result.reason))
            continue
        check = validate(task, result.plan)
        if not check.valid:
            failures.append((entry.name, "invalid", check.reason))
    assert not failures
