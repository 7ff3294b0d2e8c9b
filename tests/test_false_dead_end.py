"""No false dead ends (issue #30): the repair portfolio's effort ladder solves a solvable repair
that its cheap first level misses, LPG-td's negative verdicts are no proofs, and a real proof
still ends a repair at once.

The data (``tests/data/false_dead_end``): a two-rover domain with required concurrency
(``take-image`` needs ``(lit ?l)`` over all, which only the other rover's ``illuminate`` gives);
``p_repair19.pddl`` is the state of a stochastic episode of ``p1.pddl`` (seed 19) at which the
bounded portfolio declared the repair failed ("planner timeout") although Kairos solves it.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import baselines
import planexec_env  # noqa: F401  (registers the envs)
from planexec_env.planning import KairosPlanner, LPGPlanner, PlannerResult, PlanStatus, \
    PortfolioPlanner
from planexec_env.planning.lpg_planner import bounded_lpg
from planexec_env.planning.portfolio import LEVELS, bounded_kairos, escalate
from planexec_env.sim.repair import PlannerRepairer, RepairRequest, ReplanRepairer
from planexec_env.task import load_task

DATA = Path(__file__).parent / "data" / "false_dead_end"
DOMAIN = DATA / "domain.pddl"


def task_of(name: str):
    return load_task(DOMAIN, DATA / name)


@pytest.fixture(scope="module")
def repair19():
    return task_of("p_repair19.pddl")


def test_ladder_solves_the_false_dead_end_deterministically(repair19):
    """Level 0 (today's portfolio) finds no plan on its effort bounds, no clock involved;
    the ladder solves it at level 2, with the same plan on every call (fresh caches)."""
    d, p = repair19.domain_pddl, repair19.problem_pddl
    first = PortfolioPlanner().solve_level(0, d, p, 30)
    assert first.status is PlanStatus.TIMEOUT and not first.clock_limited, first.reason
    runs = [PlannerRepairer("portfolio", 30).solve(repair19, d, p) for _ in range(2)]
    assert all(r.ok for r in runs), [r.reason for r in runs]
    assert runs[0].plan == runs[1].plan
    assert [r.effort_level for r in runs] == [2, 2]
    result = runs[0].planner_result
    assert result is not None and not result.clock_limited and not result.effort_limited


def test_lpg_gives_up_without_claiming_a_proof(repair19):
    """``planexec plan --planner lpg`` printed "unsolvable": LPG-td's local search ran out of
    restarts (it cannot plan required concurrency) and the adapter's last branch called that
    UNSOLVABLE. It is a TIMEOUT that no clock decided."""
    for planner in (LPGPlanner(), bounded_lpg()):
        result = planner.solve_pddl(repair19.domain_pddl, repair19.problem_pddl, 20)
        assert result.status is PlanStatus.TIMEOUT, result.reason
        assert not result.clock_limited and "not a proof" in result.reason


def test_a_real_dead_end_is_proved_without_the_ladder():
    """No road to the island: relaxed reachability proves it before any planner runs (the
    repair's reason says "no plan exists"), and the portfolio alone gets Kairos' proof at
    level 0 (LPG-td's "goals cannot be reached" does not end the call, Kairos' proof does)."""
    task = task_of("p_island.pddl")
    props = sum(1 << int(i) for i in np.flatnonzero(task.init_props))
    request = RepairRequest(task, props, task.init_values.copy(), [], None, 0.0)
    proof = ReplanRepairer("portfolio", 20).repair(request)
    assert not proof.ok and proof.reason.startswith("no plan exists: ")
    assert proof.planner_result is not None and proof.planner_result.planner == "reachability"
    assert not proof.planner_limited and proof.effort_level == 0
    result = PortfolioPlanner().solve_pddl(task.domain_pddl, task.problem_pddl, 20)
    assert result.status is PlanStatus.UNSOLVABLE and result.effort_level == 0, result.reason


def test_a_numeric_dead_end_fails_at_level_0_with_a_proof():
    """rv2 has no energy left: Kairos proves it (not even without durations); the repair
    fails at level 0, "no plan exists", not planner-limited."""
    task = task_of("p_energy_lost.pddl")
    failed = PlannerRepairer("portfolio", 20).solve(task, task.domain_pddl, task.problem_pddl)
    assert not failed.ok and failed.reason.startswith("no plan exists: "), failed.reason
    assert failed.effort_level == 0 and not failed.planner_limited


def test_cache_key_covers_the_level(repair19):
    """One cache entry per level; the level 0 key is the key of before the ladder (the
    portfolio's settings without it), so today's cached repairs stay valid."""
    repairer = PlannerRepairer("portfolio", 30)
    d, p = repair19.domain_pddl, repair19.problem_pddl
    keys = [repairer.cache_key(repair19, d, p, None, level) for level in range(LEVELS)]
    assert len(set(keys)) == LEVELS
    before = PlannerRepairer(PortfolioPlanner(levels=1), 30)
    assert before.cache_key(repair19, d, p, None) == keys[0]
    assert repairer.cache_key(repair19, d, p, 7, 1) != keys[1]  # max_steps still in it
    assert PortfolioPlanner().level_settings(0) == PortfolioPlanner(levels=1).settings()
    assert PortfolioPlanner().settings()["levels"] == LEVELS


def test_ladder_scales_the_effort_bounds():
    kairos = bounded_kairos()
    assert kairos.escalated(0) is kairos
    assert kairos.escalated(2).settings()["search"] == [["goals", 20000 * 16]]
    assert kairos.escalated(2).goals_max_factor == 16 and kairos.escalated(1).goals_max_limits == 4
    assert KairosPlanner().escalated(1).search[0] == ("lama-novelty", 4000)
    lpg = bounded_lpg()
    assert lpg.escalated(1).restarts == 4 and lpg.escalated(2).restarts == 8
    assert lpg.escalated(2).best_first is False and lpg.escalated(2).seed == lpg.seed
    # a portfolio of members that cannot escalate has one level
    assert PortfolioPlanner(members=[object()]).levels == 1  # type: ignore[list-item]


def _timeout(level: int, clock: bool = False) -> PlannerResult:
    return PlannerResult(PlanStatus.TIMEOUT, None, "fake", 0.5, reason=f"no plan at {level}",
                         clock_limited=clock)


def test_escalate_stops_on_a_proof_a_plan_or_the_clock():
    calls = []

    def bounded(level):
        calls.append(level)
        return _timeout(level)

    result = escalate(3, bounded)
    assert calls == [0, 1, 2] and result.effort_limited and result.effort_level == 2
    assert result.time == pytest.approx(1.5)
    assert result.reason == "effort bound reached at level 2: no plan at 2"
    assert PlannerRepairer.failure(result).reason.startswith(
        "planner effort bound reached at level 2: ")
    calls.clear()
    result = escalate(3, lambda level: calls.append(level) or _timeout(level, clock=True))
    assert calls == [0] and result.clock_limited and not result.effort_limited
    assert PlannerRepairer.failure(result).reason.startswith("planner timeout: ")
    calls.clear()
    proof = PlannerResult(PlanStatus.UNSOLVABLE, None, "fake", reason="proved",
                          clock_limited=False)
    result = escalate(3, lambda level: calls.append(level) or proof)
    assert calls == [0] and result.status is PlanStatus.UNSOLVABLE and not result.effort_limited


@pytest.mark.parametrize("seed, success, level", [(19, True, 2), (20, False, 0)])
def test_env_reports_the_effort_level(seed, success, level):
    """RO on the repro env: seed 19's repair (the false dead end) now succeeds at level 2;
    seed 20 runs rv2 out of energy, a real dead end proved at level 0. Both numbers are
    ints in info."""
    env = gym.make("planexec/Dispatch-v0", domain=str(DOMAIN), problem=str(DATA / "p1.pddl"),
                   stochastic=str(DATA / "stochastic.toml"))
    obs, info = env.reset(seed=seed)
    policy = baselines.make("ro", env)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        done = terminated or truncated
    assert info["success"] is success, env.unwrapped.failure_reason
    assert info["repair_effort_level"] == level and type(info["repair_effort_level"]) is int
    assert info["planner_limited"] == 0 and type(info["planner_limited"]) is int
    if not success:
        assert env.unwrapped.failure_reason.startswith("repair failed: no plan exists: ")
