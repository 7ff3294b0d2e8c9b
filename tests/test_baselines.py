"""RO and RP on the running example: both follow the plan without noise; with the machine
switched on by an event, RO skips switch_on without replanning while RP replans."""

import pytest

import baselines
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.sim import StochasticModel
from planexec_env.sim.model import EventModel, parse_literal


def run(env, policy, seed=0, max_steps=500):
    obs, info = env.reset(seed=seed)
    policy.reset()
    for _ in range(max_steps):
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated or truncated:
            break
    return info


def machine_on_env():
    model = StochasticModel(events=[EventModel("on", parse_literal("(machine_on ?m)"), 50.0)],
                            source="test")
    return make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model)


@pytest.mark.parametrize("name", ["ro", "rp"])
def test_without_noise_both_follow_the_plan(name):
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE))
    info = run(env, baselines.make(name, env))
    assert info["success"] and info["replans"] == 0
    assert info["actions_executed"] == len(env.executor.plan)


def test_ro_skips_switch_on_when_the_machine_is_already_on():
    env = machine_on_env()
    info = run(env, baselines.make("ro", env))
    assert info["success"] and info["replans"] == 0
    names = [env.task.actions[e.action].schema for e in env.executor.events
             if e.kind == "start"]
    assert "switch_machine_on" not in names
    assert info["actions_executed"] == len(env.executor.plan) - 1


def test_rp_replans_when_the_machine_is_already_on():
    env = machine_on_env()
    info = run(env, baselines.make("rp", env))
    assert info["success"] and info["replans"] >= 1
    # switch_on's (not (machine_on m0)) is false when it is due: trigger (2), nothing else
    assert (info["replan_causes_action_failed"], info["replan_causes_temporal_violation"],
            info["replan_causes_precondition_false"], info["replan_causes_no_trigger"]) == \
        (0, 0, info["replans"], 0)


def test_unknown_baseline():
    with pytest.raises(ValueError, match="unknown baseline"):
        baselines.make("xx", None)


def test_registry_specs_name_their_policy_and_env_needs():
    for name in ("ro", "rp"):
        spec = baselines.spec(name)
        assert spec.name == name and spec.description and spec.env_kwargs == {}
    assert baselines.spec("ro").repairer is None   # the env's default replanner
    # paper 000's RP replans from scratch (rp_reuse: the env's reuse-first default)
    assert baselines.spec("rp").repairer is baselines.replan_fresh
    assert baselines.spec("ro").policy is baselines.MaxProbabilityPolicy


def test_ro_retries_failed_actions_while_rp_replans_on_each_failure():
    """Moves fail half of the time and nothing else is noisy: a failed move leaves the world
    as it was, so an order that retries it is valid and RO never replans; RP replans on every
    failure (trigger 1)."""
    from planexec_env.sim.model import ActionModel, DurationModel

    model = StochasticModel(actions={"goto_waypoint": ActionModel(0.5, DurationModel())},
                            source="test")
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model)
    failures = {"ro": 0, "rp": 0}
    for seed in range(6):
        for name in ("ro", "rp"):
            info = run(env, baselines.make(name, env), seed=seed)
            assert info["success"]
            failures[name] += info["failures"]
            if name == "ro":
                assert info["replans"] == 0
                assert info["actions_executed"] == len(env.executor.plan) + info["failures"]
            else:
                # one replan per failure, but failures while a repair waits for running
                # actions to end share that repair
                if info["failures"]:
                    assert 1 <= info["replans"] <= info["failures"]
                else:
                    assert info["replans"] == 0
                assert info["replan_causes_action_failed"] == info["replans"]
    assert failures["ro"] > 0 and failures["rp"] > 0  # the scenario did exercise failures


@pytest.mark.parametrize("name, repairer", [("clma", "clma"), ("spma", "spma"),
                                            ("repair_tree", "repair_tree"),
                                            ("rp_situated", "situated")])
def test_make_installs_the_baselines_repairer(name, repairer):
    """``baselines.make`` never runs RP with the env's default replanner in a repairing
    baseline's place: it installs the baseline's repairer (once)."""
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=None)
    assert env.repairer.name == "replan"
    baselines.make(name, env)
    installed = env.repairer
    assert installed.name == repairer
    baselines.make(name, env)
    assert env.repairer is installed
    baselines.make("ro", env)  # RO keeps whatever repairer the env has
    assert env.repairer is installed


def test_the_policy_protocols_say_what_the_runner_calls():
    from policies import LoadedPolicy, ParallelPolicy, Policy
    from policies.learned import LearnedPolicy

    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=None)
    for name in ("ro", "rp", "clma"):
        assert isinstance(baselines.make(name, env), Policy)
    members = {Policy: ("name", "reset", "act"),  # what evaluate.py reaches
               ParallelPolicy: ("multi_agent", "reset", "act_parallel"),
               LoadedPolicy: ("env_kwargs", "multi_agent", "bind")}
    for protocol, names in members.items():
        assert all(hasattr(protocol, m) or m in protocol.__annotations__ for m in names)
        assert all(hasattr(LearnedPolicy, m) for m in names), protocol
