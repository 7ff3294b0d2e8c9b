"""Paper 001's experiment drivers (training/situated.py) and plan validation in repairers."""

import json

from baselines.replanner import SituatedReplanRepairer
from planexec_env.planning import PlannerResult, PlanStatus, TimeTriggeredPlan
from planexec_env.sim.repair import RepairRequest
from training import situated
from training.runs import read_rows


class _WrongPlanner:
    """A test double: answers every call with a plan that is not valid for the task."""

    name = "wrong"

    def settings(self):
        return {}

    def solve_pddl(self, domain, problem, time_limit, epsilon):
        plan = TimeTriggeredPlan.from_text("0.000: (wait_unload r0 wp1) [15.000]")
        return PlannerResult(PlanStatus.SOLVED, plan, self.name, 0.01)


def test_repairer_rejects_an_invalid_plan_when_validating(example_task):
    request = RepairRequest(example_task, example_task.init_bits(),
                            example_task.init_values.copy(), [], None, 0.0)
    checked = SituatedReplanRepairer(_WrongPlanner(), validate_plans=True).repair(request)
    assert not checked.ok and "invalid" in checked.reason
    trusted = SituatedReplanRepairer(_WrongPlanner(), validate_plans=False).repair(request)
    assert trusted.ok   # mapped onto the task: the executor would then find it failing


def test_a_planner_is_checked_unless_it_checks_its_own_plans(example_task):
    from planexec_env.sim.repair import PlannerRepairer

    request = RepairRequest(example_task, example_task.init_bits(),
                            example_task.init_values.copy(), [], None, 0.0)
    assert not SituatedReplanRepairer(_WrongPlanner()).repair(request).ok
    trusting = _WrongPlanner()
    trusting.checks_own_plans = True  # type: ignore[attr-defined]
    assert SituatedReplanRepairer(trusting).repair(request).ok
    assert [PlannerRepairer(name).validate_plans for name in ("lpg", "kairos", "portfolio")] \
        == [True, False, False]


def test_fault_sweep_rows_resume_and_table(tmp_path):
    cases = situated.fault_cases(tmp_path / "tasks", robots=(2,), instances=1,
                                 time_limit=60)
    assert [c.deadlines for c in cases] == [False, True]
    for c in cases:
        assert 0 <= c.fail_time <= c.makespan
        assert 0.1 * c.makespan - 1e-3 <= c.fix_time - c.fail_time <= 0.3 * c.makespan + 1e-3
    out = tmp_path / "runs.jsonl"
    rows = situated.run_sweep(cases, out, time_limit=60)
    assert len(rows) == 4 and {r["method"] for r in rows} == {"R", "B"}
    for r in rows:
        if r["solved"]:
            assert r["gat"] > 0 and r["replans"] >= 1
    size = out.stat().st_size
    assert len(situated.run_sweep(cases, out, time_limit=60)) == 4
    assert out.stat().st_size == size     # nothing ran again
    with out.open("a") as f:
        f.write('{"name": "cut sh')        # a kill mid-write
    assert len(read_rows(out)) == 4
    table = situated.gat_table(rows, False, (2,))
    assert "| SOLVED |" in table and table.count("\n") == 5


def test_battery_case_with_bailouts(tmp_path):
    [case] = situated.battery_cases(tmp_path / "office", count=1, time_limit=30)
    stations = set(case.stations)
    assert "wp0" in stations and len(stations) == 3
    deadlines = dict(case.deadlines)
    assert len(deadlines) in (4, 5)
    row = situated.run_battery_case(case, "stations", time_limit=30)
    json.dumps(row)
    assert row["trigger"] is not None
    if row["solved"]:
        assert row["gat"] > 0
        assert all(b.split("-> ")[1] in stations | {"m0"} for b in row["bailouts"])
    else:
        assert row["failure_reason"]
