"""Paper 002's experiment pieces: the ZenoTravel generator and perturbations, repair runs,
and the IPC scores (hand-worked)."""

import numpy as np
import pytest

from planexec_env.domains.zenotravel import DOMAIN_FILE, generate, perturb
from planexec_env.planning import plan_task
from planexec_env.planning.validate import validate
from planexec_env.task import load_task
from training import macro_experiments as mx


def test_generator_is_seeded_and_solvable(tmp_path):
    a, b = generate(3, 5, 2, 4), generate(3, 5, 2, 4)
    assert a.to_pddl() == b.to_pddl() != generate(4, 5, 2, 4).to_pddl()
    path = tmp_path / "z.pddl"
    path.write_text(a.to_pddl())
    task = load_task(DOMAIN_FILE, path)
    result = plan_task(task, planner="kairos", time_limit=60)
    assert result.solved and validate(task, result.plan)


def test_perturbation_changes_facts_and_goals():
    problem = generate(0, 6, 2, 5)
    rng = np.random.default_rng(1)
    changed = [perturb(problem, rng) for _ in range(20)]
    for c in changed:
        assert 1 <= len(c.changes) <= 6
        facts = [x for x in c.changes if not x.startswith("goal")]
        assert 1 <= len(facts) <= 3 and len(c.changes) - len(facts) <= 3
        for plane in c.planes.values():
            assert 0 <= plane.fuel <= plane.capacity
    assert any(c.goals != problem.goals for c in changed)
    assert any(c.people != problem.people or c.planes != problem.planes for c in changed)


def test_ipc_scores_by_hand():
    rows = [
        {"name": "c1", "method": "clma", "solved": True, "time": 1.0, "distance": 2},
        {"name": "c1", "method": "scratch", "solved": True, "time": 4.0, "distance": 5},
        {"name": "c2", "method": "clma", "solved": False, "time": 30.0, "distance": None},
        {"name": "c2", "method": "scratch", "solved": True, "time": 2.0, "distance": 0},
    ]
    s = mx.ipc_scores(rows, ("clma", "scratch"))
    assert s["clma"] == {"coverage": 1, "time": 1.0, "distance": 1.0}
    # c1: time 1/4, distance (1+2)/(1+5); c2: best
    assert s["scratch"]["coverage"] == 2
    assert s["scratch"]["time"] == pytest.approx(0.25 + 1.0)
    assert s["scratch"]["distance"] == pytest.approx(3 / 6 + 1.0)
    assert "| coverage | 1.0 | 2.0 |" in mx.scores_table(rows, ("clma", "scratch"))


def test_driverlog_generator_and_perturbation(tmp_path):
    from planexec_env.domains import driverlog

    problem = driverlog.generate(0, 5, 2, 2, 3)
    assert problem.to_pddl() == driverlog.generate(0, 5, 2, 2, 3).to_pddl()
    # the road network is connected (a spanning tree is drawn first)
    reach, frontier = {problem.locations[0]}, [problem.locations[0]]
    while frontier:
        a = frontier.pop()
        for (x, y) in problem.links:
            if x == a and y not in reach:
                reach.add(y)
                frontier.append(y)
    assert reach == set(problem.locations)
    changed = driverlog.perturb(problem, np.random.default_rng(0))
    assert changed.changes and changed.to_pddl() != problem.to_pddl()
    path = tmp_path / "d.pddl"
    path.write_text(changed.to_pddl())
    assert load_task(driverlog.DOMAIN_FILE, path).actions


@pytest.mark.parametrize("domain", sorted(mx.DOMAINS))
def test_repair_case_runs(tmp_path, domain):
    """One case per domain through two systems. A perturbation may leave a case unsolvable,
    so only the known-solvable ZenoTravel case must be solved; every solved row was accepted
    by the validator inside run_repair."""
    [case] = mx.repair_cases(tmp_path, instances=1, per_instance=1, domain=domain)
    rows = mx.run_cases([case], tmp_path / "runs.jsonl", systems=("clma", "scratch"),
                        time_limit=10)
    assert {r["method"] for r in rows} == {"clma", "scratch"}
    for r in rows:
        assert r["domain"] == domain
        if r["solved"]:
            assert r["distance"] >= 0 and r["length"] > 0 and not r["reason"]
        else:
            assert r["reason"]
    if domain == "zenotravel":
        assert all(r["solved"] for r in rows)
    assert "%" in mx.time_histogram(rows, ("clma", "scratch"))
