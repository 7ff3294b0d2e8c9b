"""The Fast Downward (LAMA) adapter on small classical tasks written here."""

import os
import subprocess
import time

import pytest

from planexec_env.planning import FastDownwardPlanner, PlanStatus, make_planner
from planexec_env.planning import external
from planexec_env.planning.fd_planner import classify, read_fd_plan

pytest.importorskip("up_fast_downward")

DOMAIN = """
(define (domain rover)
  (:requirements :strips :typing)
  (:types rover waypoint sample)
  (:predicates (at ?r - rover ?w - waypoint) (road ?a ?b - waypoint)
               (sample_at ?s - sample ?w - waypoint) (carrying ?r - rover ?s - sample)
               (stored ?s - sample) (base ?w - waypoint))
  (:action navigate
    :parameters (?r - rover ?from ?to - waypoint)
    :precondition (and (at ?r ?from) (road ?from ?to))
    :effect (and (not (at ?r ?from)) (at ?r ?to)))
  (:action pick
    :parameters (?r - rover ?s - sample ?w - waypoint)
    :precondition (and (at ?r ?w) (sample_at ?s ?w))
    :effect (and (not (sample_at ?s ?w)) (carrying ?r ?s)))
  (:action drop
    :parameters (?r - rover ?s - sample ?w - waypoint)
    :precondition (and (at ?r ?w) (carrying ?r ?s) (base ?w))
    :effect (and (not (carrying ?r ?s)) (stored ?s))))
"""


def problem(roads, goal="(stored s1) (stored s2)", n=4):
    waypoints = " ".join(f"w{i}" for i in range(1, n + 1))
    init = " ".join(f"(road {a} {b})" for a, b in roads)
    return f"""
(define (problem tour) (:domain rover)
  (:objects rover0 - rover {waypoints} - waypoint s1 s2 - sample)
  (:init (at rover0 w1) (base w1) (sample_at s1 w3) (sample_at s2 w4) {init})
  (:goal (and {goal})))
"""


LINE = [("w1", "w2"), ("w2", "w1"), ("w2", "w3"), ("w3", "w2"), ("w3", "w4"), ("w4", "w3")]


def simulate(plan, init, goal):
    """An independent STRIPS check for this domain: applies the plan to a set of facts."""
    facts = set(init)
    for step in plan.steps:
        a = step.args
        if step.action == "navigate":
            pre, add, dele = [("at", a[0], a[1]), ("road", a[1], a[2])], [("at", a[0], a[2])], \
                [("at", a[0], a[1])]
        elif step.action == "pick":
            pre, add, dele = [("at", a[0], a[2]), ("sample_at", a[1], a[2])], \
                [("carrying", a[0], a[1])], [("sample_at", a[1], a[2])]
        elif step.action == "drop":
            pre = [("at", a[0], a[2]), ("carrying", a[0], a[1]), ("base", a[2])]
            add, dele = [("stored", a[1])], [("carrying", a[0], a[1])]
        else:
            return False
        if not all(p in facts for p in pre):
            return False
        facts = (facts - set(dele)) | set(add)
    return all(g in facts for g in goal)


def test_lama_plan_is_valid():
    result = FastDownwardPlanner().solve_pddl(DOMAIN, problem(LINE), time_limit=10)
    assert result.status is PlanStatus.SOLVED, result.reason
    assert result.planner == "lama" and 0 < result.time < 10
    steps = result.plan.steps
    assert [s.start for s in steps] == [float(k) for k in range(len(steps))]
    assert all(s.duration is None for s in steps)
    init = [("at", "rover0", "w1"), ("base", "w1"), ("sample_at", "s1", "w3"),
            ("sample_at", "s2", "w4")] + [("road", a, b) for a, b in LINE]
    assert simulate(result.plan, init, [("stored", "s1"), ("stored", "s2")])
    from planexec_env.planning.validate import validate_texts

    assert validate_texts(DOMAIN, problem(LINE), result.plan)


def test_unsolvable():
    one_way = [("w1", "w2"), ("w2", "w3"), ("w3", "w4")]  # no way back to the base
    result = make_planner("lama").solve_pddl(DOMAIN, problem(one_way), time_limit=10)
    assert result.status is PlanStatus.UNSOLVABLE and result.plan is None
    assert result.reason


# Pigeonhole: k + 1 items into k slots. Unsolvable, but not in the delete relaxation, so
# LAMA searches for long (k = 8: more than 30 s).
SLOTS = """
(define (domain slots)
  (:requirements :strips :typing)
  (:types item slot)
  (:predicates (free ?s - slot) (in ?i - item ?s - slot) (loose ?i - item) (placed ?i - item))
  (:action put
    :parameters (?i - item ?s - slot)
    :precondition (and (loose ?i) (free ?s))
    :effect (and (not (loose ?i)) (not (free ?s)) (in ?i ?s) (placed ?i)))
  (:action take
    :parameters (?i - item ?s - slot)
    :precondition (in ?i ?s)
    :effect (and (loose ?i) (free ?s) (not (in ?i ?s)) (not (placed ?i)))))
"""


def pigeonhole(k=8):
    items, slots = [f"i{j}" for j in range(k + 1)], [f"s{j}" for j in range(k)]
    return (f"(define (problem ph) (:domain slots) (:objects {' '.join(items)} - item "
            f"{' '.join(slots)} - slot) (:init {' '.join(f'(loose {i})' for i in items)} "
            f"{' '.join(f'(free {s})' for s in slots)}) "
            f"(:goal (and {' '.join(f'(placed {i})' for i in items)})))")


def test_hard_timeout_kills_the_process_group(monkeypatch):
    popen = subprocess.Popen
    started = []

    def recording_popen(*args, **kwargs):
        started.append(popen(*args, **kwargs))
        return started[-1]

    monkeypatch.setattr(external, "GRACE_SECONDS", 0.2)
    monkeypatch.setattr(external.subprocess, "Popen", recording_popen)
    began = time.perf_counter()
    result = FastDownwardPlanner().solve_pddl(SLOTS, pigeonhole(), time_limit=0.2)
    # killed at 0.4 s; had the search survived the driver, FD's own limit would stop it at >1 s
    assert time.perf_counter() - began < 0.9
    assert result.status is PlanStatus.TIMEOUT and result.plan is None
    assert "killed" in result.reason
    assert live_members(started[0].pid) == []


def test_fd_own_time_limit_is_a_timeout(monkeypatch):
    monkeypatch.setattr(external, "GRACE_SECONDS", 5.0)
    result = FastDownwardPlanner().solve_pddl(SLOTS, pigeonhole(), time_limit=0.3)
    assert result.status is PlanStatus.TIMEOUT and "exit code 23" in result.reason


def live_members(pgid):
    """Pids of the process group that are not dead (zombies wait for init, which may never
    reap them in a container)."""
    if not os.path.isdir("/proc"):
        return []
    time.sleep(0.1)
    live = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()  # after "pid (comm)"
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] not in "ZX":
            live.append(int(pid))
    return live


def test_short_time_limit_still_plans():
    # FD rounds its remaining CPU time down: a 1 s overall limit left the translator 0 s
    result = FastDownwardPlanner().solve_pddl(DOMAIN, problem(LINE), time_limit=0.5)
    assert result.status is PlanStatus.SOLVED, result.reason


@pytest.mark.parametrize("text", [
    "(define (problem bad) (:domain rover) (:objects rover0 - rover (:init",
    problem(LINE, goal="(stored s9)"),                                   # an unknown object
])
def test_broken_problem_is_a_result_not_an_exception(text):
    result = FastDownwardPlanner().solve_pddl(DOMAIN, text, time_limit=10)
    assert result.status in (PlanStatus.CRASH, PlanStatus.UNSUPPORTED)
    assert result.reason and result.plan is None


def test_temporal_domain_is_unsupported():
    from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE

    result = FastDownwardPlanner().solve_pddl(DOMAIN_FILE.read_text(),
                                              RUNNING_EXAMPLE.read_text(), time_limit=10)
    assert result.status is PlanStatus.UNSUPPORTED, result.reason
    assert "durative" in result.reason


@pytest.mark.parametrize("code,has_plan,status", [
    (0, True, PlanStatus.SOLVED), (2, True, PlanStatus.SOLVED), (0, False, PlanStatus.CRASH),
    (10, False, PlanStatus.UNSOLVABLE), (12, False, PlanStatus.UNSOLVABLE),
    (23, False, PlanStatus.TIMEOUT), (22, False, PlanStatus.CRASH),
    (34, False, PlanStatus.UNSUPPORTED), (32, False, PlanStatus.CRASH),
    (247, False, PlanStatus.CRASH),
])
def test_exit_codes(code, has_plan, status):
    assert classify(code, has_plan, time_limit=10)[0] is status


def test_cpu_limit_kill_is_a_timeout():
    assert classify(247, False, elapsed=9.5, time_limit=10)[0] is PlanStatus.TIMEOUT


def test_read_fd_plan():
    plan = read_fd_plan("(navigate rover0 w1 w2)\n(PICK rover0 s1 w2)\n; cost = 2 (unit cost)\n")
    assert [(s.start, s.action, s.args) for s in plan.steps] == [
        (0.0, "navigate", ("rover0", "w1", "w2")), (1.0, "pick", ("rover0", "s1", "w2"))]
    with pytest.raises(ValueError):
        read_fd_plan("0.000: (navigate rover0 w1 w2) [1.0]")


def test_make_planner():
    planner = make_planner("lama", alias="lama-first", extra_args=[])
    assert isinstance(planner, FastDownwardPlanner)
    assert planner.settings() == {"alias": "lama-first", "extra_args": []}
