"""DispatchParallelEnv: the running example with two agents, and equivalence with the
single-agent env (PettingZoo's API and seed tests for every env and observation mode are in
test_api.py)."""

import numpy as np
import pettingzoo
import pytest

import planexec_env  # noqa: F401  (registers the ids)
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.envs.parallel import DispatchParallelEnv

RUNNING = [("running_example", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))]


def running_parallel(**kwargs):
    return DispatchParallelEnv(RUNNING, **kwargs)


def test_registered_in_pettingzoo():
    from planexec_env.envs.parallel import DeliveryParallelEnv

    spec = pettingzoo.spec("parallel", "planexec/Delivery-v0")
    assert spec.entry_point == "planexec_env.envs.parallel:DeliveryParallelEnv"
    env = pettingzoo.make("parallel", "planexec/Delivery-v0", task="delivery_05")
    assert type(env) is DeliveryParallelEnv
    assert env.possible_agents == ["r0", "r1", "r2"]
    aec = pettingzoo.make("aec", "planexec/Delivery-v0", task="delivery_05")
    aec.reset(seed=0)
    assert aec.agent_selection == "r0"
    # the id with an underscore for the slash (PettingZoo uses the name as a file name)
    assert env.metadata["name"] == str(aec.unwrapped) == "planexec_Delivery-v0"
    assert DispatchParallelEnv.metadata["name"] == "planexec_Dispatch-v0"
    assert env.dispatch_env.owner_type == "robot"  # one owner_type, DispatchEnv's default


def test_spaces_are_cached_and_masks_int8():
    env = running_parallel()
    obs, _ = env.reset(seed=0)
    for agent in env.possible_agents:
        assert env.observation_space(agent) is env.observation_space(agent)
        assert env.action_space(agent) is env.action_space(agent)
        assert obs[agent]["action_mask"].dtype == np.int8
        assert env.observation_space(agent).contains(obs[agent])
    assert env.state().shape == env.state_space.shape


def test_two_robots_reach_the_goal_with_their_own_nodes():
    env = running_parallel()
    obs, infos = env.reset(seed=0)
    graph = env.executor.graph
    owners_seen = set()
    done = False
    while not done:
        actions = {}
        for agent in env.agents:
            mask = obs[agent]["action_mask"]
            mine = np.flatnonzero(mask[:env.WAIT])
            actions[agent] = int(mine[0]) if len(mine) else env.WAIT
            for node in mine:
                owner = env.dispatch_env.task.actions[int(graph.actions[node])].args[0]
                assert owner == agent  # each agent is offered only its own nodes
                owners_seen.add(agent)
        obs, rewards, terms, truncs, infos = env.step(actions)
        assert len(set(rewards.values())) == 1  # a shared team reward
        done = all(terms.values()) or all(truncs.values())
    assert infos["r0"]["success"] and not env.agents
    assert owners_seen == {"r0", "r1"}
    # the load needed both robots at m0
    assert infos["r0"]["actions_executed"] == len(env.executor.plan)


def test_unowned_dispatch_is_a_penalised_no_op():
    env = running_parallel()
    obs, _ = env.reset(seed=0)
    theirs = int(np.flatnonzero(obs["r1"]["action_mask"][:env.WAIT])[0])
    obs, rewards, terms, truncs, infos = env.step({"r0": theirs, "r1": env.WAIT})
    assert infos["r0"]["invalid_action"] and rewards["r0"] < rewards["r1"]
    assert not env.executor.running_nodes()  # nothing was dispatched, and no time passed


def test_joint_policy_equals_single_agent_episode():
    """Dispatching the single-agent env's choices through their owners gives the same
    episode (same seed): the same clock, replans and outcome at every step."""
    model = str(DOMAIN_FILE.parent / "stochastic.toml")
    single = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model)
    multi = DispatchParallelEnv(RUNNING, stochastic=model)
    for seed in range(5):
        _, info_s = single.reset(seed=seed)
        obs_m, infos_m = multi.reset(seed=seed)
        done = False
        while not done:
            mask = single.action_masks()
            nodes = np.flatnonzero(mask[:single.WAIT])
            if info_s["triggers"]:
                action = single.REPAIR
            else:
                action = int(nodes[0]) if len(nodes) else single.WAIT
            joint = {a: multi.WAIT for a in multi.agents}
            if action < single.WAIT:
                owner = single.task.actions[int(single.executor.graph.actions[action])].args[0]
                # the others ask WAIT, which is not carried out when somebody dispatches
                joint = {a: (action if a == owner else multi.WAIT) for a in multi.agents}
            elif action == single.REPAIR:
                joint = {a: multi.REPAIR for a in multi.agents}
            _, r_s, term_s, trunc_s, info_s = single.step(action)
            _, r_m, terms_m, truncs_m, infos_m = multi.step(joint)
            info_m = next(iter(infos_m.values()))
            assert info_m["clock"] == info_s["clock"]
            assert info_m["replans"] == info_s["replans"]
            assert r_m[next(iter(r_m))] == pytest.approx(r_s)
            done = term_s or trunc_s
            assert all(terms_m.values()) == term_s
        assert info_m["success"] == info_s["success"]
