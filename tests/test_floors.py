"""The floors (``random``, ``greedy``) and RP's two repairers (``rp``: paper 000's fresh
replanner, ``rp_reuse``: the env's reuse-first default)."""

from pathlib import Path

import numpy as np
import pytest

import baselines
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.sim import StochasticModel
from planexec_env.sim.model import ActionModel, DurationModel

STOCHASTIC = str(Path(DOMAIN_FILE).parent / "stochastic.toml")


def run(env, policy, seed=0, max_steps=500):
    """The episode's last info and its actions, each checked against the mask it was
    chosen in."""
    obs, info = env.reset(seed=seed)
    policy.reset()
    actions = []
    for _ in range(max_steps):
        action = policy.act(obs, info)
        assert env.action_masks()[action], (action, np.flatnonzero(env.action_masks()))
        actions.append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        assert not info["invalid_action"]
        if terminated or truncated:
            break
    return info, actions


@pytest.fixture(scope="module")
def noisy_env():
    return make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=STOCHASTIC)


@pytest.fixture(scope="module")
def quiet_env():
    return make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=None)


@pytest.mark.parametrize("name", ["random", "greedy"])
def test_floors_are_registered_and_say_they_are_floors(name):
    spec = baselines.spec(name)
    assert "floor" in spec.description and "not in any paper" in spec.description
    assert "floor" in spec.policy.__doc__ and "not in any paper" in spec.policy.__doc__
    assert spec.repairer is None


@pytest.mark.parametrize("name", ["random", "greedy"])
@pytest.mark.parametrize("repair_when", ["always", "needed"])
def test_floors_never_choose_a_masked_out_action(name, repair_when, noisy_env):
    noisy_env.repair_when = repair_when
    try:
        for seed in range(3):
            info, _ = run(noisy_env, baselines.make(name, noisy_env), seed=seed)
            assert info["success"] or noisy_env.failure_reason
    finally:
        noisy_env.repair_when = "always"


def test_random_is_deterministic_per_seed_and_differs_across_seeds(noisy_env):
    policy = baselines.make("random", noisy_env)
    first = [run(noisy_env, policy, seed=s)[1] for s in range(4)]
    again = [run(noisy_env, baselines.make("random", noisy_env), seed=s)[1] for s in range(4)]
    assert first == again                   # a new policy object: the same episodes
    assert len({tuple(a) for a in first}) > 1
    # its own seed varies it for one env seed
    other = [run(noisy_env, baselines.make("random", noisy_env, seed=7), seed=s)[1]
             for s in range(4)]
    assert other != first


def test_random_does_not_draw_from_the_envs_generator(quiet_env):
    """The world's draws are the env's ``np_random``'s: the floor leaves it untouched."""
    policy = baselines.make("random", quiet_env)
    obs, info = quiet_env.reset(seed=3)
    state = quiet_env.np_random.bit_generator.state
    policy.act(obs, info)
    assert quiet_env.np_random.bit_generator.state == state


def test_greedy_takes_the_lowest_dispatchable_node(quiet_env):
    policy = baselines.make("greedy", quiet_env)
    obs, info = quiet_env.reset(seed=0)
    g = quiet_env.executor.graph
    # both robots' first moves to m0 (nodes 1 and 3) may start; greedy takes node 1
    assert [quiet_env.task.actions[int(g.actions[n])].name for n in (1, 3)] == [
        "(goto_waypoint r0 wp1 m0)", "(goto_waypoint r1 wp0 m0)"]
    assert np.flatnonzero(quiet_env.action_masks()[:quiet_env.WAIT]).tolist() == [1, 3]
    assert policy.act(obs, info) == 1
    obs, _, _, _, info = quiet_env.step(3)   # r1 moves first: node 1 is still the lowest
    assert np.flatnonzero(quiet_env.action_masks()[:quiet_env.WAIT]).tolist() == [1]
    assert policy.act(obs, info) == 1
    obs, _, _, _, info = quiet_env.step(1)   # nothing to dispatch: WAIT
    assert not quiet_env.action_masks()[:quiet_env.WAIT].any()
    assert policy.act(obs, info) == quiet_env.WAIT


@pytest.mark.parametrize("name", ["random", "greedy"])
def test_floors_reach_the_goal_in_a_deterministic_world(name, quiet_env):
    for seed in (0, 1):
        info, _ = run(quiet_env, baselines.make(name, quiet_env), seed=seed)
        assert info["success"] and info["replans"] == 0


def test_floors_repair_on_a_trigger():
    """Moves fail half of the time: each floor REPAIRs when a trigger is raised."""
    model = StochasticModel(actions={"goto_waypoint": ActionModel(0.5, DurationModel())},
                            source="test")
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model)
    for name in ("random", "greedy"):
        replans = 0
        for seed in range(3):
            info, actions = run(env, baselines.make(name, env), seed=seed)
            replans += info["replans"]
            assert info["success"]
        assert replans > 0


# --- rp (paper 000: the planner on every REPAIR) and rp_reuse (ours) ----------------------

def repairs_after_failures(name):
    """The repair results of ``name``'s episodes where moves fail half of the time."""
    model = StochasticModel(actions={"goto_waypoint": ActionModel(0.5, DurationModel())},
                            source="test")
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model)
    policy = baselines.make(name, env)
    results = []
    repair = env.repairer.repair

    def recording(request):
        results.append(repair(request))
        return results[-1]

    env.repairer.repair = recording
    for seed in range(3):
        info, _ = run(env, policy, seed=seed)
        assert info["success"]
        assert info["replan_causes_action_failed"] == info["replans"]
    assert results
    return env.repairer, results


def test_rp_calls_the_planner_on_every_repair_and_rp_reuse_reuses():
    fresh, fresh_results = repairs_after_failures("rp")
    reuse, reuse_results = repairs_after_failures("rp_reuse")
    assert fresh.name == "replan_fresh" and reuse.name == "replan"
    assert not fresh.reuse and not fresh.patch and fresh.prove
    assert reuse.reuse and reuse.patch and reuse.prove
    assert all(r.ok and r.planner_result.planner not in ("reuse", "patch")
               for r in fresh_results)
    # a failed move leaves the world as it was: the rest of the plan, re-timed, still works
    assert all(r.ok and r.planner_result.planner == "reuse" for r in reuse_results)


def test_rp_and_rp_reuse_have_distinct_repairers(quiet_env):
    rp, rp_reuse = baselines.spec("rp"), baselines.spec("rp_reuse")
    assert rp.policy is rp_reuse.policy is baselines.PlanOrderPolicy
    assert rp.repairer.__qualname__ != rp_reuse.repairer.__qualname__  # evaluate.py's env key
    assert "not in the paper" in rp_reuse.description
    baselines.make("rp", quiet_env)
    assert quiet_env.repairer.name == "replan_fresh"
    baselines.make("rp_reuse", quiet_env)
    assert quiet_env.repairer.name == "replan" and quiet_env.repairer.reuse
    default = quiet_env.repairer
    baselines.make("rp_reuse", quiet_env)   # the env's own default is kept
    assert quiet_env.repairer is default
