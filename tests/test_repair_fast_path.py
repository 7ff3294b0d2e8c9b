"""The repair fast paths (the rest of the current plan re-timed from now, then patched, then
the relaxed proof that deadlines are lost) against the reference path (the planner) on the
repair problems of real episodes: every answer is valid under unified-planning's validator,
the reuse path answers only when the rest of the plan still solves the problem, a patch
differs from the rest of the plan by at most three single deletions or insertions, a proof is
given only where the planner finds no plan either, and otherwise both paths return the same
plan."""

import functools
import re

import numpy as np
import pytest

from planexec_env.envs import make_delivery_env
from planexec_env.planning import PlanCache
from planexec_env.planning.validate import validate_texts
from planexec_env.sim import ReplanRepairer
from planexec_env.task.writer import problem_text


class _Recorder:
    """The env's repairer, recording every request it gets."""

    def __init__(self, inner):
        self.inner, self.requests = inner, []
        self.name, self.needs_idle = inner.name, inner.needs_idle

    def repair(self, request):
        self.requests.append(request)
        return self.inner.repair(request)


@pytest.fixture(scope="module")
def repair_requests():
    """Requests of a random masked policy's episodes on two suite tasks (fixed seeds)."""
    requests = []
    for task in ("delivery_00", "delivery_deadline_01"):
        env = make_delivery_env("paper", task=task)
        recorder = _Recorder(env.repairer)
        env.repairer = recorder
        rng = np.random.default_rng(0)
        for seed in range(6):
            _, info = env.reset(seed=seed)
            env.executor.repairer = recorder
            done = False
            while not done:
                valid = np.flatnonzero(env.action_masks()[:env.REPAIR])
                action = env.REPAIR if info["triggers"] or not len(valid) else int(
                    rng.choice(valid))
                _, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
        requests += recorder.requests
    assert len(requests) >= 12
    return requests


def _changes(a, b) -> int:
    """Deletions and insertions between the multisets of actions ``a`` and ``b``."""
    from collections import Counter

    return sum(((Counter(a) - Counter(b)) + (Counter(b) - Counter(a))).values())


_OVER_ALL = re.compile(r"\(over all (\([^()]*\))\)")


@functools.lru_cache(maxsize=4)
def _strict(domain_pddl: str) -> str:
    return _OVER_ALL.sub(r"(over all \1) (at start \1)", domain_pddl)


def _strict_domain(task) -> str:
    """The task's domain with every over-all atom also an at-start condition, for
    unified-planning's validator: its TimeTriggeredPlanValidator (1.3) checks an over-all
    condition only after happenings strictly inside the action, so one that is false from the
    start (a deadline passed before the action started, nothing else happening until its end)
    goes unseen. The at-start copy is the same requirement as PDDL2.1's over all right after
    the start here: no action's start effect adds or deletes one of its own over-all atoms."""
    for a in task.actions:
        inv = sum(1 << int(p) for p in a.inv_pos)
        assert not inv & (a.start.add_bits | a.start.delete_bits), a.name
    strict = _strict(task.domain_pddl)
    assert strict != task.domain_pddl
    return strict


def test_the_strict_domain_catches_an_over_all_condition_false_from_the_start():
    """The blind spot _strict_domain covers: an over all deleted by a deadline before the
    action starts, nothing happening inside the action (unified-planning accepts the plan;
    VAL's semantics, and Kairos', reject it), and one deleted inside it (both reject it)."""
    from planexec_env.plans.time_triggered import TimeTriggeredPlan

    domain = """(define (domain d) (:requirements :durative-actions :timed-initial-literals)
      (:predicates (p) (q) (g))
      (:durative-action a :parameters () :duration (= ?duration 5)
        :condition (and (at start (q)) (over all (p))) :effect (at end (g))))"""
    plan = TimeTriggeredPlan.from_text("2.000: (a) [5.000]\n", "blind")
    for til, up in (("(at 1 (not (p)))", True), ("(at 3 (not (p)))", False)):
        problem = f"(define (problem x) (:domain d) (:init (p) (q) {til}) (:goal (g)))"
        assert bool(validate_texts(domain, problem, plan)) == up, til
        assert not validate_texts(_strict(domain), problem, plan), til
    problem = "(define (problem x) (:domain d) (:init (p) (q) (at 8 (not (p)))) (:goal (g)))"
    assert validate_texts(_strict(domain), problem, plan)   # a valid plan stays valid


def _text(request):
    return problem_text(request.task, request.props, request.values,
                        tils=request.relative_tils(), name=f"{request.task.name}_replan")


def test_fast_and_reference_paths_agree(repair_requests):
    fast = ReplanRepairer("portfolio", 30.0, cache=PlanCache())
    reference = ReplanRepairer("portfolio", 30.0, cache=PlanCache(), reuse=False, patch=False,
                               prove=False)
    reused = planned = patched = 0
    for request in repair_requests:
        text = _text(request)
        a, b = fast.repair(request), reference.repair(request)
        assert b.planner_result is None or b.planner_result.planner == "portfolio"
        source = a.planner_result.planner if a.planner_result else None
        if source == "reachability":
            assert not a.ok and not b.ok, b.reason
        elif a.ok and source == "patch":
            patched += 1
            assert validate_texts(_strict_domain(request.task), text, a.plan)
            rest = [request.task.actions[k].name for k in request.pending]
            assert 0 < _changes(rest, [s.name for s in a.plan.steps]) <= 3
        elif a.ok and source == "reuse":
            reused += 1
            assert validate_texts(_strict_domain(request.task), text, a.plan)
            assert [s.name for s in a.plan.steps] == sorted(
                [request.task.actions[k].name for k in request.pending],
                key=[s.name for s in a.plan.steps].index)
        else:
            planned += 1
            assert a.ok == b.ok and (not a.ok or a.plan == b.plan), (a.reason, b.reason)
            if a.ok:
                assert validate_texts(_strict_domain(request.task), text, a.plan)
    assert reused > 0 and patched > 0


def test_reuse_is_refused_exactly_when_unified_planning_rejects_the_rest(repair_requests):
    from planexec_env.planning.schedule import separate
    from planexec_env.plans.retiming import retime

    repairer = ReplanRepairer("portfolio", 30.0, cache=PlanCache())
    refused = 0
    for request in repair_requests:
        if not request.pending:
            continue
        text = _text(request)
        answer = repairer.reuse_pending(request, text)
        rest = separate(request.task, retime(request.task, request.pending, 0.001,
                                              values=request.values), 0.001)
        assert (answer is not None) == bool(validate_texts(_strict_domain(request.task), text,
                                                           rest))
        refused += answer is None
    assert refused > 0
