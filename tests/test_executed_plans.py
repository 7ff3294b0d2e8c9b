"""What the env executes is a valid PDDL2.1 plan.

In a deterministic world (no failures, nominal durations, no exogenous events) a sound
executive runs a plan of the task without a replanning trigger, and the timeline the world
ran (:func:`planexec_env.sim.timeline.executed_plan`: every action at its actual start, with
its actual duration, across repairs) solves the task's original problem by unified-planning's
validator. Checked on a domain with required concurrency (``planexec_env/domains/doors``: a
robot passes a door only while another robot holds it open) and on the 39 paper-suite tasks, for RO
and RP, and for the repairers of the macro and repairing-tree baselines.
"""

from __future__ import annotations

from collections import defaultdict
from types import SimpleNamespace
from typing import Dict, List, Tuple

import pytest

import baselines
from planexec_env.domains.delivery.suite import load_suite
from planexec_env.envs import DispatchEnv, make_delivery_env
from planexec_env.planning import PlanStatus, plan_task
from planexec_env.plans.time_triggered import TimeTriggeredPlan
from planexec_env.planning.validate import validate, validate_texts
from planexec_env.sim.repair import RepairRequest, RepairResult
from planexec_env.sim.timeline import executed_intervals, executed_plan, validate_executed
from planexec_env.sim.world import WorldEvent
from planexec_env.domains import doors
from planexec_env.task import load_task
from planexec_env.task.writer import problem_text

DOORS = doors.HERE
DOORS_TASK = ("doors", str(DOORS / "domain.pddl"), str(DOORS / "problem.pddl"))
POLICIES = ("ro", "rp")
SUITE = [e.name for e in load_suite("paper")]
#: the concurrency episodes are short: a dispatcher that loops (replans for ever) is cut here
DOORS_MAX_STEPS = 200


# --- helpers --------------------------------------------------------------------------------

def play(env: DispatchEnv, policy, obs, info: dict) -> dict:
    """Steps ``env`` with ``policy`` from (obs, info) until the episode ends; the last info."""
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            return info


def episode(env: DispatchEnv, name: str, **options) -> dict:
    """One episode of baseline ``name`` (with ``options``) on the env's (first) task, seed 0;
    the last info."""
    policy = baselines.make(name, env, **options)
    policy.reset()
    obs, info = env.reset(seed=0)
    return play(env, policy, obs, info)


def problems(env: DispatchEnv, info: dict, replans: int = 0) -> List[str]:
    """Everything that is wrong with a finished deterministic episode: no success, a replan
    count other than ``replans``, a trigger, an executed timeline that does not validate."""
    out = []
    if not info["success"]:
        out.append(f"no success ({env.failure_reason or 'truncated'}, "
                   f"clock {info['clock']:g})")
    if info["replans"] != replans:
        out.append(f"{info['replans']} replans (expected {replans}): "
                   f"{env.executor.metrics.replan_causes}")
    if info["triggers"]:
        out.append(f"triggers {env.trigger_names}")
    check = validate_executed(env.executor)
    if not check:
        out.append(f"executed timeline invalid: {check.reason}")
    return out


def passes_inside_holds(plan: TimeTriggeredPlan) -> bool:
    """Whether every ``pass`` of the plan runs strictly inside a ``hold-door`` of its door."""
    holds = [s for s in plan if s.action == "hold-door"]
    return all(any(h.args[1] == p.args[1] and h.start < p.start and p.end < h.end
                   for h in holds) for p in plan if p.action == "pass")


class RecordingRepairer:
    """Delegates to ``inner`` and keeps every (request, result) pair."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.needs_idle = getattr(inner, "needs_idle", True)
        self.calls: List[Tuple[RepairRequest, RepairResult]] = []

    def repair(self, request: RepairRequest) -> RepairResult:
        result = self.inner.repair(request)
        self.calls.append((request, result))
        return result


def doors_env(repairer=None) -> DispatchEnv:
    return DispatchEnv([DOORS_TASK], stochastic=None, repairer=repairer,
                       max_steps=DOORS_MAX_STEPS)


def repaired_plan_problems(request: RepairRequest, result: RepairResult) -> List[str]:
    """Whether the repaired plan solves the problem the repairer was asked (the believed state
    at the repair, the future TILs shifted)."""
    if not result.ok:
        return [f"repair failed: {result.reason}"]
    task = request.task
    text = problem_text(task, request.props, request.values, tils=request.relative_tils(),
                        name=f"{task.name}_repair")
    check = validate_texts(task.domain_pddl, text, result.plan)
    return [] if check else [f"repaired plan invalid from the repair state: {check.reason}"]


# --- the timeline from events ---------------------------------------------------------------

def fake_task(durative: Dict[int, bool]):
    return SimpleNamespace(actions={a: SimpleNamespace(durative=d) for a, d in durative.items()})


def test_intervals_keep_completed_actions_and_drop_failed_refused_and_unfinished():
    task = fake_task({0: True, 1: True, 2: False, 3: False, 4: True, 5: True})
    events = [WorldEvent(0.0, "start", 0), WorldEvent(0.0, "start", 1),
              WorldEvent(0.0, "failure", 0, reason="already executing"),  # 0 still runs
              WorldEvent(1.0, "start", 2),                                 # instant, ok
              WorldEvent(1.5, "start", 3), WorldEvent(1.5, "failure", 3, reason="action failed"),
              WorldEvent(2.0, "failure", 1, reason="over-all condition violated"),
              WorldEvent(2.5, "failure", 4, reason="conditions false at start"),
              WorldEvent(3.0, "til", prop=7, value=False),
              WorldEvent(4.0, "end", 0), WorldEvent(4.0, "start", 1), WorldEvent(5.0, "end", 1),
              WorldEvent(6.0, "start", 5)]                                 # never ends
    assert executed_intervals(task, events) == [(0, 0.0, 4.0), (2, 1.0, None), (1, 4.0, 5.0)]


# --- the concurrency domain -----------------------------------------------------------------

@pytest.fixture(scope="module")
def doors_task():
    return load_task(DOORS_TASK[1], DOORS_TASK[2])


def test_doors_need_concurrency_and_kairos_solves_them(doors_task):
    assert doors_task.objects_of_type("robot") == ["r1", "r2"]
    result = plan_task(doors_task, "kairos", 10)
    assert result.solved, result.reason
    assert validate(doors_task, result.plan), validate(doors_task, result.plan).reason
    assert passes_inside_holds(result.plan)


def test_doors_with_lpg(doors_task):
    """LPG-td 1.4 gives up on required concurrency (its search limit: a TIMEOUT, LPG-td's
    verdicts are no proofs); a plan it does return must be valid."""
    result = plan_task(doors_task, "lpg", 10)
    if not result.solved:
        assert result.status in (PlanStatus.UNSOLVABLE, PlanStatus.TIMEOUT), result.reason
        pytest.skip(f"LPG-td finds no plan with required concurrency ({result.status.value})")
    assert validate(doors_task, result.plan), validate(doors_task, result.plan).reason
    assert passes_inside_holds(result.plan)


@pytest.mark.parametrize("name", POLICIES)
def test_doors_executed_plan_is_valid(name):
    env = doors_env()
    info = episode(env, name)
    found = problems(env, info)
    assert not found, "; ".join(found)


@pytest.mark.parametrize("name", ["clma", "spma"])
def test_macro_repair_cannot_express_required_concurrency(name):
    """By design: macro repair plans on the sequential view, where hold-door is one action
    whose net effect leaves the door closed, so no pass is ever applicable; the REPAIR fails
    cleanly (the episode ends with the reason) instead of executing an invalid plan."""
    env = doors_env(baselines.spec(name).repairer(planner="kairos", time_limit=10.0))
    env.reset(seed=0)
    first = baselines.PlanOrderPolicy.next_plan_action(env, env.executor)
    env.step(first)
    _, _, terminated, _, info = env.step(env.REPAIR)
    assert terminated and not info["success"]
    assert env.failure_reason.startswith("repair failed")


def test_repair_tree_repairs_mid_episode_and_rp_reaches_the_goal():
    """One forced REPAIR after the first dispatch (the repairing tree, on the sequential
    view, holds no repair and falls back to replanning the temporal task), then RP."""
    repairer = RecordingRepairer(baselines.spec("repair_tree").repairer(
        planner="kairos", time_limit=10.0))
    env = doors_env(repairer)
    policy = baselines.PlanOrderPolicy(env)  # RP's dispatching on the env's (tree) repairer
    policy.reset()
    obs, info = env.reset(seed=0)
    obs, _, _, _, info = env.step(policy.act(obs, info))
    obs, _, terminated, _, info = env.step(env.REPAIR)
    assert not terminated, env.failure_reason
    found = repaired_plan_problems(*repairer.calls[0])
    found += problems(env, play(env, policy, obs, info), replans=1)
    assert not found, "; ".join(found)


# --- the paper suite ------------------------------------------------------------------------

class SuiteEnvs:
    """One deterministic env per suite task, built on first use (``-k delivery_25`` compiles
    and plans that task only). make_delivery_env's default is the domain's stochastic model:
    ``stochastic=None`` makes the world deterministic."""

    def __init__(self):
        self._envs: Dict[str, DispatchEnv] = {}

    def __call__(self, task: str) -> DispatchEnv:
        if task not in self._envs:
            self._envs[task] = make_delivery_env("paper", task=task, stochastic=None)
        return self._envs[task]


@pytest.fixture(scope="module")
def suite_envs() -> SuiteEnvs:
    return SuiteEnvs()


@pytest.mark.parametrize("name", POLICIES)
@pytest.mark.parametrize("task", SUITE)
def test_suite_executed_plan_is_valid(suite_envs, task, name):
    env = suite_envs(task)
    # RO's decisions capped at 2,000 expansions instead of 20,000 (a capped decision takes the
    # plan's next node, as RO does): on delivery_01 ten decisions hit the cap, 45 s at 20,000
    info = episode(env, name, **({"max_expansions": 2000} if name == "ro" else {}))
    found = problems(env, info)
    assert not found, "; ".join(found)


def test_executed_plan_keeps_the_worlds_times(suite_envs):
    """The timeline is the world's: every start event's float time, each duration its end
    event's time minus its start (not the planned times)."""
    env = suite_envs(SUITE[0])
    info = episode(env, "rp")
    assert info["success"]
    task, events = env.task, env.executor.events
    starts = sorted((e.time, task.actions[e.action].name) for e in events if e.kind == "start")
    ends = defaultdict(list)
    for e in (e for e in events if e.kind == "end"):
        ends[task.actions[e.action].name].append(e.time)
    plan = executed_plan(env.executor)
    assert [(s.start, s.name) for s in plan] == starts
    for step in plan:
        assert any(abs(step.start + step.duration - t) < 1e-9 for t in ends[step.name])
