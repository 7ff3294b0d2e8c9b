"""The planner portfolio (effort-bounded LPG-td, then bounded Kairos), the initial-plan
planner, and greedy action elimination checked against brute force."""

import itertools
from pathlib import Path

import pytest

from planexec_env.planning.reference import shipped_plan

from planexec_env.domains import doors
from planexec_env.domains.delivery import DOMAIN_FILE
from planexec_env.domains.delivery.suite import load_suite
from planexec_env.planning import (BestPlanner, LPGPlanner, PlanCache, PlanStatus,
                                   PortfolioPlanner, TimeTriggeredPlan, plan_task)
from planexec_env.planning.eliminate import earliest_schedule, eliminate_actions, without
from planexec_env.planning.lpg_planner import bounded_lpg
from planexec_env.plans.time_triggered import PlanStep
from planexec_env.planning.validate import check_texts, validate, validate_texts
from planexec_env.task import load_task

DOORS = doors.HERE


# --- action elimination: pure, against brute force ------------------------------------------

def _plan(n):
    return TimeTriggeredPlan(tuple(PlanStep(float(k), f"a{k}", (), 1.0) for k in range(n)))


def _names(plan):
    return frozenset(s.action for s in plan.steps)


@pytest.mark.parametrize("seed", range(25))
def test_elimination_is_locally_minimal_against_brute_force(seed):
    """Validity: a random predicate over step subsets (a plan is valid iff it contains one of
    a few random 'cores' and keeps both or neither of a pair that must stay together).
    The result must be valid, a subset, and no single step or pair of it removable; brute
    force over all subsets checks each claim."""
    import random

    rng = random.Random(seed)
    n = rng.randint(2, 7)
    names = [f"a{k}" for k in range(n)]
    cores = [frozenset(rng.sample(names, rng.randint(0, n - 1))) for _ in range(3)]
    # a pair that must stay together: removing one of them alone is invalid
    pair = frozenset(rng.sample(names, 2))

    def valid(plan):
        have = _names(plan)
        return any(c <= have for c in cores) and (pair <= have or not (pair & have))

    full = _plan(n)
    cores.append(frozenset(names))  # the full plan is valid
    result = eliminate_actions(full, valid)
    assert valid(result) and _names(result) <= frozenset(names)
    kept = list(range(len(result.steps)))
    for removed in itertools.chain(itertools.combinations(kept, 1),
                                   itertools.combinations(kept, 2)):
        assert not valid(without(result, removed)), removed
    # brute force: the smallest valid subset is never larger than what greedy keeps, and
    # greedy keeps a valid subset (so the two agree when the optimum is unique and minimal)
    best = min(len(s) for k in range(n + 1) for s in itertools.combinations(names, k)
               if valid(TimeTriggeredPlan(tuple(x for x in full.steps if x.action in s))))
    assert best <= len(result.steps)


def test_elimination_removes_a_useless_round_trip_under_up(example_task):
    base = plan_task(example_task, "kairos", 20, cache=PlanCache(), use_cache=False).plan
    task = example_task
    robot, at = base.steps[0].args[0], base.steps[0].args[1]
    # a drive away from the robot's start and back, both ground actions of the task
    away = next(a for a in task.actions if a.schema == "goto_waypoint" and a.args[0] == robot
                and a.args[1] == at and any(b.schema == "goto_waypoint" and
                                            b.args == (robot, a.args[2], at)
                                            for b in task.actions))
    d_out = away.duration_bounds(task.init_values)[0]
    first = PlanStep(0.0, "goto_waypoint", away.args, d_out)
    back = PlanStep(round(d_out + 0.001, 3), "goto_waypoint", (robot, away.args[2], at),
                    task.action("goto_waypoint", (robot, away.args[2], at)).duration_bounds(
                        task.init_values)[0])
    shifted = TimeTriggeredPlan((first, back) + tuple(
        PlanStep(round(s.start + 200.0, 3), s.action, s.args, s.duration) for s in base.steps))
    assert validate(task, shifted).valid

    def valid(plan):
        return bool(check_texts(task.domain_pddl, task.problem_pddl, plan))

    reduced = eliminate_actions(shifted, valid)
    assert len(reduced.steps) <= len(base.steps)
    assert validate(task, reduced).valid                         # unified-planning agrees
    for k in range(len(reduced.steps)):                          # no single step removable
        assert not validate(task, without(reduced, (k,))).valid
    early = earliest_schedule(task, reduced)
    assert validate(task, early).valid and early.makespan <= reduced.makespan - 199.0


# --- the planners ---------------------------------------------------------------------------

def test_bounded_lpg_is_deterministic_and_valid(example_task):
    runs = [bounded_lpg().solve_pddl(example_task.domain_pddl, example_task.problem_pddl, 20)
            for _ in range(2)]
    assert all(r.solved for r in runs) and runs[0].plan == runs[1].plan
    assert not runs[0].clock_limited
    assert check_texts(example_task.domain_pddl, example_task.problem_pddl, runs[0].plan)


def test_lost_deadline_is_proved_by_kairos_not_lpg(deadline_example):
    """LPG-td's "goals cannot be reached" is not a proof (it cannot plan required
    concurrency): a TIMEOUT; Kairos' TIL analysis proves the lost deadline."""
    task = load_task(DOMAIN_FILE, deadline_example(1))
    result = bounded_lpg().solve_pddl(task.domain_pddl, task.problem_pddl, 20)
    assert result.status is PlanStatus.TIMEOUT, result.reason
    assert not result.clock_limited
    portfolio = PortfolioPlanner().solve_pddl(task.domain_pddl, task.problem_pddl, 20)
    assert portfolio.status is PlanStatus.UNSOLVABLE and not portfolio.clock_limited, \
        portfolio.reason


def test_lpg_settings_keep_the_old_defaults():
    assert LPGPlanner().settings() == {"seed": 1, "extra_args": []}
    assert bounded_lpg().settings()["best_first"] is False
    with pytest.raises(ValueError, match="restarts"):
        LPGPlanner(restarts=0)


def test_portfolio_falls_back_to_kairos_for_required_concurrency():
    task = load_task(DOORS / "domain.pddl", DOORS / "problem.pddl")
    result = plan_task(task, "portfolio", 20, cache=PlanCache(), use_cache=False)
    assert result.solved and "kairos" in result.reason, result.reason
    assert validate(task, result.plan).valid and not result.clock_limited


def test_bounded_kairos_stops_at_its_first_per_goal_limit_the_same_way_twice():
    """A lost repair problem (tests/data/lost_deadline_repair.pddl) that relaxed reachability
    alone cannot prove (its pairs do, so the env never asks Kairos): Kairos' bounded ``goals``
    preset stops on its own expansion limits (not the clock), with the same answer each
    time."""
    from planexec_env.planning.portfolio import bounded_kairos
    from planexec_env.task.reachability import unreachable_goals

    problem = Path(__file__).parent / "data" / "lost_deadline_repair.pddl"
    task = load_task(DOMAIN_FILE, problem)
    tils = [(t.time, t.prop, t.value) for t in task.tils]
    props, values = task.init_bits(), task.init_values
    assert unreachable_goals(task, props, values, tils, strong=False) is None
    assert unreachable_goals(task, props, values, tils) is not None
    runs = [bounded_kairos().solve_pddl(task.domain_pddl, task.problem_pddl, 60)
            for _ in range(2)]
    for run in runs:
        assert run.status is PlanStatus.TIMEOUT and not run.clock_limited, run.reason
        assert "goals: over its bound" in run.reason
    assert runs[0].reason == runs[1].reason


def test_portfolio_respects_max_steps(example_task):
    d, p = example_task.domain_pddl, example_task.problem_pddl
    result = PortfolioPlanner().solve_pddl(d, p, 20, max_steps=2)
    assert not result.solved and "max_steps=2" in result.reason


DEADLINE_TASKS = [e for e in load_suite() if e.deadline]


@pytest.mark.parametrize("entry", DEADLINE_TASKS, ids=lambda e: e.name)
def test_initial_plans_are_the_best_known_and_meet_the_deadlines(entry):
    """Issue #30's target: the env's initial plan (the shipped reference plan) is within 1.1x
    of the best known makespan, and the deadline 1.4-1.6x of it."""
    task = entry.task()
    result = shipped_plan(task, entry.plan_file)
    assert result.plan.makespan <= 1.1 * entry.best_makespan
    assert 1.4 <= entry.deadline / entry.best_makespan <= 1.6
    assert check_texts(task.domain_pddl, task.problem_pddl, result.plan)


@pytest.mark.parametrize("name", ["delivery_05", "delivery_deadline_03"])
def test_initial_plans_keep_no_removable_action_under_up(name):
    entry = next(e for e in load_suite() if e.name == name)
    task = entry.task()
    plan = shipped_plan(task, entry.plan_file).plan
    assert validate_texts(task.domain_pddl, task.problem_pddl, plan)
    for k in range(len(plan.steps)):
        assert not validate_texts(task.domain_pddl, task.problem_pddl, without(plan, (k,))), k


def test_best_planner_picks_the_shortest_makespan(example_task):
    d, p = example_task.domain_pddl, example_task.problem_pddl
    best = BestPlanner(seeds=4).solve_pddl(d, p, 20)
    singles = [bounded_lpg(s).solve_pddl(d, p, 20) for s in range(1, 5)]
    assert best.solved
    assert best.plan.makespan == pytest.approx(min(r.plan.makespan for r in singles
                                                   if r.solved))


def test_portfolio_tries_the_next_member_when_one_cannot_run(example_task):
    class Missing:
        name = "missing"

        def settings(self):
            return {}

        def solve_pddl(self, *args, **kwargs):
            raise RuntimeError("the binary is missing")

    d, p = example_task.domain_pddl, example_task.problem_pddl
    result = PortfolioPlanner([Missing(), bounded_lpg()]).solve_pddl(d, p, 20)
    assert result.solved and result.reason == "found by lpg"
    alone = PortfolioPlanner([Missing()]).solve_pddl(d, p, 20)
    assert alone.status is PlanStatus.CRASH and "the binary is missing" in alone.reason
