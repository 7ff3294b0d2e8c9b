"""Real planners on the running example, epsilon separation, typed failures, the plan cache."""

import subprocess
import sys
import time

import pytest

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.planning import (KairosPlanner, LPGPlanner, PlanCache, PlanStatus,
                                   TimeTriggeredPlan, plan_task, separate)
from planexec_env.planning.validate import validate
from planexec_env.planning.worker import WorkerProcess
from planexec_env.task import load_task

# Section 3 of paper 000, as printed (durations as in the paper: wp1-m0 14, wp0-m0 9).
PAPER_PLAN = """
0.000: (goto_waypoint r0 wp1 m0) [14.000]
0.000: (goto_waypoint r1 wp0 m0) [ 9.000]
14.001: (switch_machine_on r0 m0) [ 5.000]
19.002: (wait_load_at_machine r1 r0 m0) [15.000]
34.002: (goto_waypoint r1 m0 wp1) [14.000]
48.002: (ask_unload r1 wp1) [ 5.000]
53.003: (wait_unload r1 wp1) [15.000]
"""


def test_paper_plan_needs_epsilon(example_task):
    plan = TimeTriggeredPlan.from_text(PAPER_PLAN)
    assert len(plan) == 7
    check = validate(example_task, plan)
    # ask_unload starts at the instant goto adds (robot_at r1 wp1): not applicable yet
    assert not check.valid and "ask_unload" in check.reason
    fixed = separate(example_task, plan, epsilon=0.001)
    assert validate(example_task, fixed).valid
    starts = {s.action: s.start for s in fixed}
    assert starts["ask_unload"] == pytest.approx(48.004)
    # steps only move later, and only the dependent ones
    for before, after in zip(plan, fixed):
        assert after.start >= before.start
    assert fixed.steps[0].start == 0.0 and fixed.steps[1].start == 0.0


@pytest.mark.parametrize("planner", ["kairos", "lpg"])
def test_real_planner_solves_running_example(example_task, planner):
    result = plan_task(example_task, planner, time_limit=20, cache=PlanCache())
    assert result.status is PlanStatus.SOLVED, result.reason
    assert result.planner == planner and not result.cached
    names = [s.action for s in result.plan]
    assert names.count("wait_load_at_machine") == 1 and names[-1] == "wait_unload"
    assert validate(example_task, result.plan).valid


def test_plan_text_round_trip(example_task):
    result = plan_task(example_task, "kairos", time_limit=20, cache=PlanCache())
    again = TimeTriggeredPlan.from_text(result.plan.to_text())
    assert again == result.plan


def test_lpg_output_quirk_is_parsed():
    plan = TimeTriggeredPlan.from_text("0.0002:   (GOTO_WAYPOINT R1 WP0 M0) [9.0000])\n"
                                       "; comment\n9.0005: (SWITCH_MACHINE_ON R1 M0) [5.0000])")
    assert [(s.start, s.action, s.args, s.duration) for s in plan] == [
        (0.0002, "goto_waypoint", ("r1", "wp0", "m0"), 9.0),
        (9.0005, "switch_machine_on", ("r1", "m0"), 5.0)]
    with pytest.raises(ValueError, match="plan:2"):
        TimeTriggeredPlan.from_text("0.0: (a b) [1]\nnot a step")


def test_lpg_adapts_a_plan_to_a_changed_problem(tmp_path):
    task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    old = plan_task(task, "lpg", time_limit=20, cache=PlanCache()).plan
    changed = tmp_path / "on.pddl"
    changed.write_text(RUNNING_EXAMPLE.read_text().replace(
        "(localised r1)", "(localised r1) (machine_on m0)"))
    new_task = load_task(DOMAIN_FILE, changed)
    result = LPGPlanner().adapt(new_task.domain_pddl, new_task.problem_pddl, old, 20)
    assert result.solved, result.reason + result.stderr
    plan = separate(new_task, result.plan)
    assert validate(new_task, plan).valid
    assert "switch_machine_on" not in [s.action for s in plan]  # the machine is already on


def test_invalid_plans_are_rejected(example_task):
    wrong_order = TimeTriggeredPlan.from_text("""
0.000: (goto_waypoint r1 wp0 m0) [9.000]
9.001: (wait_load_at_machine r1 r0 m0) [15.000]""")
    assert not validate(example_task, wrong_order).valid
    unknown = TimeTriggeredPlan.from_text("0.000: (goto_waypoint r1 wp0 wp0) [1.000]")
    check = validate(example_task, unknown)
    assert not check.valid and "goto_waypoint r1 wp0 wp0" in check.reason


def test_infeasible_deadline_times_out_without_hanging(deadline_example):
    task = load_task(DOMAIN_FILE, deadline_example(3))
    began = time.perf_counter()
    result = plan_task(task, "kairos", time_limit=1.0, cache=PlanCache())
    elapsed = time.perf_counter() - began
    assert result.status in (PlanStatus.TIMEOUT, PlanStatus.UNSOLVABLE)
    assert result.plan is None and result.reason
    assert elapsed < 1.0 + 2.0 + 5.0  # time limit + grace + process start-up


def test_worker_kills_a_call_that_ignores_its_limit():
    worker = WorkerProcess()
    try:
        began = time.perf_counter()
        outcome = worker.call("time", "sleep", (600,), hard_limit=0.5)
        assert outcome.kind == "timeout"
        assert time.perf_counter() - began < 10
        assert worker.call("math", "sqrt", (16.0,), hard_limit=30).value == 4.0  # restarted
    finally:
        worker.kill()


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for its reaper does not)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_worker_dies_with_its_parent():
    parent = subprocess.Popen(
        [sys.executable, "-c", "from planexec_env.planning.worker import WorkerProcess\n"
         "w = WorkerProcess(); w._ensure(); print(w._proc.pid, flush=True)\n"
         "w.call('time', 'sleep', (600,), hard_limit=600)"], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    assert _alive(child)
    time.sleep(0.5)  # the child is in its call
    parent.kill()
    parent.wait()
    deadline = time.perf_counter() + 10
    while _alive(child) and time.perf_counter() < deadline:
        time.sleep(0.05)
    assert not _alive(child), "the planner worker outlived the process that started it"


def test_worker_reports_a_crash_and_an_exception():
    worker = WorkerProcess()
    try:
        crashed = worker.call("os", "_exit", (3,), hard_limit=30)
        assert crashed.kind == "crash" and "exit code 3" in crashed.message
        raised = worker.call("math", "sqrt", (-1.0,), hard_limit=30)
        assert raised.kind == "error" and "ValueError" in raised.message
    finally:
        worker.kill()


def test_plan_cache_hit_and_disk_round_trip(example_task, tmp_path):
    cache = PlanCache(tmp_path)
    first = plan_task(example_task, "kairos", time_limit=20, cache=cache)
    assert not first.cached
    second = plan_task(example_task, "kairos", time_limit=20, cache=cache)
    assert second.cached and second.plan == first.plan
    fresh = PlanCache(tmp_path)  # a new process reads the disk entry
    third = plan_task(example_task, "kairos", time_limit=20, cache=fresh)
    assert third.cached and third.plan == first.plan
    # other settings are another key
    other = plan_task(example_task, KairosPlanner(search="goals"), time_limit=20, cache=cache)
    assert not other.cached


def test_unknown_planner():
    with pytest.raises(ValueError, match="unknown planner"):
        plan_task(load_task(DOMAIN_FILE, RUNNING_EXAMPLE), "popf")


def test_a_preset_is_bounded_by_expanded_states_not_by_the_clock(example_task):
    """A preset whose plan comes after its bound does not count; with no preset left the call
    fails deterministically ("no plan within the bounds", not clock-limited), and a generous
    bound gives the plan, the same in two calls."""
    tight = plan_task(example_task, KairosPlanner(search=[("goals", 1)]), 30.0,
                      cache=PlanCache())
    assert tight.status is PlanStatus.TIMEOUT and not tight.clock_limited
    assert "expansion bounds" in tight.reason and "goals: over its bound" in tight.reason
    loose = [plan_task(example_task, KairosPlanner(search=[("goals", 5000)]), 30.0,
                       cache=PlanCache()) for _ in range(2)]
    assert all(r.solved and not r.clock_limited for r in loose)
    assert loose[0].plan == loose[1].plan
