"""No episode ends because a repaired plan is too long for the env's layout: the repairer is
told the longest plan the layout holds; Kairos then tries its next preset, and a plan that
still does not fit is a failed repair saying so."""

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.planning import PlanCache, plan_task
from planexec_env.sim import ReplanRepairer
from planexec_env.task.writer import problem_text


def _replan(task, max_steps):
    repairer = ReplanRepairer("kairos", 30.0, cache=PlanCache())
    text = problem_text(task, task.init_bits(), task.init_values.copy(), name="bound")
    return repairer.solve(task, task.domain_pddl, text, max_steps)


def test_a_plan_longer_than_the_bound_is_a_failed_repair_naming_it(example_task):
    result = _replan(example_task, 1)
    assert not result.ok
    assert "more than" in result.reason and "1" in result.reason


def test_the_bound_lets_a_fitting_plan_through(example_task):
    steps = len(plan_task(example_task, "kairos", 30.0, cache=PlanCache()).plan.steps)
    assert _replan(example_task, steps).ok
    shorter = _replan(example_task, steps - 1)  # another preset, or a failure saying why
    assert (shorter.ok and len(shorter.plan.steps) <= steps - 1) or "more than" in shorter.reason


def test_the_env_bounds_its_repairs_by_its_layout():
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=None)
    env.reset(seed=0)
    assert env.executor.max_nodes == env.max_nodes
    _, _, terminated, _, info = env.step(env.REPAIR)
    assert not terminated and env.executor.graph.num_nodes <= env.max_nodes
