"""The envs' API for RL libraries, for every env and both observation modes: Gymnasium's and
SB3's ``check_env``, PettingZoo's API and seed tests, and the info and observation contract
(numbers only in ``info``, with the same keys and types from ``reset`` on; the action mask in
the observation and in ``info``; the flat observation is ``gymnasium.spaces.flatten`` of the
Dict one; scripted baselines play the same episodes with ``symbolic_info`` on and off)."""

from numbers import Number

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test
from pettingzoo.utils.conversions import parallel_to_aec

import baselines
import planexec_env  # noqa: F401  (registers the ids)
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.envs.parallel import DispatchParallelEnv, parallel_env
from planexec_env.envs.rllib import RLlibObservations
from planexec_env.sim import StochasticModel
from planexec_env.sim.model import ActionModel, DurationModel

MODES = ("dict", "flat")
RUNNING = [("running_example", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))]

#: the default info's keys and the type of each value (written out here, not read from the env)
INFO_TYPES = {"action_mask": np.ndarray, "triggers": int, "invalid_action": bool,
              "replans": int, "actions_executed": int, "failures": int, "success": bool,
              "gat": float, "replan_causes_action_failed": int,
              "replan_causes_temporal_violation": int, "replan_causes_precondition_false": int,
              "replan_causes_no_trigger": int, "clock_limited": int,
              "repair_effort_level": int, "planner_limited": int, "clock": float}
CAUSE_KEYS = ["replan_causes_action_failed", "replan_causes_temporal_violation",
              "replan_causes_precondition_false", "replan_causes_no_trigger"]
SYMBOLIC = {"symbolic", "task", "failure_reason", "trigger_names"}


def single_envs(mode):
    """Every registered single-agent id, in ``mode``."""
    return {
        "dispatch": lambda: gym.make("planexec/Dispatch-v0", domain=str(DOMAIN_FILE),
                                     problem=str(RUNNING_EXAMPLE), render_mode="ansi",
                                     observation_mode=mode),
        # the planners' answers are bounded by search effort; the limit is only the safety
        # net for a repair whose search plateaus (random actions reach odd states)
        "delivery": lambda: gym.make("planexec/Delivery-v0", plan_time_limit=15.0,
                                     observation_mode=mode),
    }


def parallel_envs(mode):
    factories = {
        "running_example": lambda: DispatchParallelEnv(RUNNING, observation_mode=mode),
        "delivery_task": lambda: parallel_env(task="delivery_deadline_00",
                                              observation_mode=mode),
    }
    if mode == "dict":  # RLlib's layout wraps the Dict observation
        factories["rllib_layout"] = lambda: RLlibObservations(DispatchParallelEnv(RUNNING))
    return factories


SINGLE = [(name, mode) for mode in MODES for name in sorted(single_envs(mode))]
PARALLEL = [(name, mode) for mode in MODES for name in sorted(parallel_envs(mode))]


# --- the libraries' own checkers -----------------------------------------------------------

@pytest.mark.parametrize("name,mode", SINGLE)
def test_gymnasium_and_sb3_check_env(name, mode):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = single_envs(mode)[name]()
    try:
        check_env(env.unwrapped, skip_render_check=name == "delivery")
        sb3_check(env.unwrapped, warn=False)
    finally:
        env.close()


@pytest.mark.parametrize("name,mode", PARALLEL)
def test_parallel_api(name, mode):
    parallel_api_test(parallel_envs(mode)[name](), num_cycles=200)


@pytest.mark.parametrize("name,mode", PARALLEL)
def test_parallel_seed(name, mode):
    parallel_seed_test(parallel_envs(mode)[name], num_cycles=100)


@pytest.mark.parametrize("name,mode", PARALLEL)
def test_aec_api(name, mode):
    api_test(parallel_to_aec(parallel_envs(mode)[name]()), num_cycles=100)


# --- spaces --------------------------------------------------------------------------------

@pytest.mark.parametrize("mode", MODES)
def test_observation_spaces_are_cached_and_flat_is_a_float32_box(mode):
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), observation_mode=mode)
    assert env.observation_space is env.observation_space
    n = env.max_nodes + 2
    mask_space = env.dict_observation_space["action_mask"]
    assert (mask_space.shape, mask_space.dtype) == ((n,), np.int8)
    assert (mask_space.low.min(), mask_space.high.max()) == (0, 1)
    if mode == "flat":
        space = env.observation_space
        assert isinstance(space, spaces.Box) and space.dtype == np.float32
        assert space.shape == (spaces.flatdim(env.dict_observation_space),)
    else:
        assert env.observation_space is env.dict_observation_space
    par = DispatchParallelEnv(RUNNING, observation_mode=mode)
    for agent in par.possible_agents:
        assert par.observation_space(agent) is par.observation_space(agent)
        inner = par.dict_observation_space["observation"]
        assert "action_mask" not in inner.spaces  # the agent's mask is beside it, once
        if mode == "flat":
            assert isinstance(par.observation_space(agent), spaces.Box)
            assert par.observation_space(agent).dtype == np.float32


def test_the_dict_observation_lists_every_key():
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE))
    assert set(env.observation_space.spaces) == {
        "nodes", "beliefs", "fluents", "clock", "deadlines", "edges", "edge_attr", "owner",
        "rank", "alarms", "action_mask"}
    old = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), max_edges=0)
    assert set(old.observation_space.spaces) == {"nodes", "beliefs", "fluents", "clock",
                                                 "deadlines", "action_mask"}


def test_an_unknown_observation_mode_is_refused():
    with pytest.raises(ValueError, match="observation_mode"):
        make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), observation_mode="flattened")
    with pytest.raises(ValueError, match="observation_mode"):
        DispatchParallelEnv(RUNNING, observation_mode="box")
    with pytest.raises(ValueError, match="observation_mode='dict'"):  # it flattens itself
        RLlibObservations(DispatchParallelEnv(RUNNING, observation_mode="flat"))


# --- info ----------------------------------------------------------------------------------

def failing_moves():
    """The running example where every move fails half of the time: failures, and RP's
    REPAIRs after them."""
    return StochasticModel(actions={"goto_waypoint": ActionModel(0.5, DurationModel())},
                           source="test")


def is_numeric(value) -> bool:
    """bool, int, float, a numpy number or numeric array, or a dict of those."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and is_numeric(v) for k, v in value.items())
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "biuf"
    return isinstance(value, (bool, Number, np.bool_)) and not isinstance(value, complex)


def check_info(info, env, symbolic, mask=None, has_mask=True):
    """``info`` holds the contract's keys and types; ``mask``: the mask it must show;
    ``has_mask=False``: the info has no ``action_mask`` (a parallel agent's in "dict" mode)."""
    types = {k: v for k, v in INFO_TYPES.items() if has_mask or k != "action_mask"}
    wanted = set(types) | (SYMBOLIC if symbolic else set())
    assert set(info) == wanted
    for key, kind in types.items():
        assert type(info[key]) is kind, (key, type(info[key]))
        assert is_numeric(info[key]), key
    assert not any(isinstance(v, dict) for v in info.values())  # flat: torchrl, Minari
    assert sum(info[k] for k in CAUSE_KEYS) == info["replans"]
    for key in CAUSE_KEYS:
        assert info[key] == env.executor.metrics.replan_causes.get(
            key.removeprefix("replan_causes_"), 0)
    if has_mask:
        assert info["action_mask"].dtype == np.int8
        np.testing.assert_array_equal(info["action_mask"],
                                      env.action_masks() if mask is None else mask)
    assert info["success"] == (info["gat"] < np.inf)   # inf until the goal is reached
    if symbolic:
        assert info["task"] == env.task_name and isinstance(info["task"], str)
        assert info["failure_reason"] == env.failure_reason
        assert info["trigger_names"] == env.trigger_names
        assert len(info["trigger_names"]) == info["triggers"]
        assert info["symbolic"] == env.symbolic()


@pytest.mark.parametrize("symbolic", [False, True])
def test_info_has_the_same_numeric_keys_at_reset_and_every_step(symbolic):
    """A whole episode of RP with action failures and REPAIRs after them, with
    ``symbolic_info`` off and on."""
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=failing_moves(),
                            symbolic_info=symbolic)
    assert env.symbolic_info is symbolic
    policy = baselines.make("rp", env)
    seen = set()
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        check_info(info, env, symbolic)
        assert info["gat"] == np.inf and not info["success"] and info["triggers"] == 0
        done = False
        while not done:
            np.testing.assert_array_equal(obs["action_mask"], env.action_masks())
            action = policy.act(obs, info)
            seen.add("repair" if action == env.REPAIR else "other")
            obs, _, terminated, truncated, info = env.step(action)
            check_info(info, env, symbolic)
            done = terminated or truncated
        assert info["success"] and info["gat"] == env.executor.metrics.goal_time
        seen.add("failure" if info["failures"] else "no failure")
    assert {"repair", "failure"} <= seen   # the episodes did fail and repair


@pytest.mark.parametrize("symbolic", [False, True])
def test_info_keeps_its_keys_when_the_episode_fails(symbolic):
    """A REPAIR that fails ends the episode with a reason: the env's ``failure_reason``, in
    ``info`` only with ``symbolic_info``."""
    from planexec_env.sim import RepairResult

    class Failing:
        name, needs_idle = "failing", True

        def repair(self, request):
            return RepairResult(None, reason="nothing to try")

    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), repairer=Failing(),
                            symbolic_info=symbolic)
    _, info = env.reset(seed=0)
    assert env.failure_reason is None
    check_info(info, env, symbolic)
    _, _, terminated, _, info = env.step(env.REPAIR)
    assert terminated and env.failure_reason == "repair failed: nothing to try"
    check_info(info, env, symbolic)
    if symbolic:
        assert info["failure_reason"] == "repair failed: nothing to try"
    assert [info[k] for k in CAUSE_KEYS] == [0, 0, 0, 1]  # a REPAIR without a trigger


def test_triggers_count_what_trigger_names_name():
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=failing_moves(),
                            symbolic_info=True)
    obs, info = env.reset(seed=0)
    while not info["failures"]:
        nodes = np.flatnonzero(env.action_masks()[:env.WAIT])
        obs, _, _, _, info = env.step(int(nodes[0]) if len(nodes) else env.WAIT)
    assert info["triggers"] == len(info["trigger_names"]) >= 1
    assert "action_failed" in info["trigger_names"] == env.trigger_names


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("symbolic", [False, True])
def test_parallel_infos_follow_the_contract_per_agent(symbolic, mode):
    """Per agent the single-agent info; the agent's mask once: in the observation in "dict"
    mode (not in the info, for torchrl), in the info in "flat" mode (the observation is a
    Box)."""
    env = DispatchParallelEnv(RUNNING, stochastic=failing_moves(), symbolic_info=symbolic,
                              observation_mode=mode)
    in_info = mode == "flat"
    agent_keys = {"conflict"} | ({"conflict_action"} if symbolic else set())
    rng = np.random.default_rng(0)
    conflicts = 0
    for seed in range(2):
        obs, infos = env.reset(seed=seed)
        while True:
            for agent in env.agents:
                info = infos[agent]
                assert ("action_mask" in info) is in_info
                assert agent_keys <= set(info) and type(info["conflict"]) is int
                mask = env.action_mask(agent)
                check_info({k: v for k, v in info.items() if k not in agent_keys},
                           env.dispatch_env, symbolic, mask=mask, has_mask=in_info)
                if mode == "dict":
                    np.testing.assert_array_equal(obs[agent]["action_mask"], mask)
                else:  # the Box starts with the mask (as 0.0/1.0)
                    np.testing.assert_array_equal(obs[agent][:env.REPAIR + 1], mask)
                np.testing.assert_array_equal(env.action_masks()[agent], mask)
                conflicts += info["conflict"]
                if symbolic:
                    assert (info["conflict_action"] is None) == (not info["conflict"])
            if not env.agents:
                break
            actions = {}
            for agent in env.agents:
                allowed = np.flatnonzero(env.action_mask(agent)[:env.REPAIR])
                actions[agent] = int(rng.choice(allowed)) if len(allowed) else env.REPAIR
            obs, _, _, _, infos = env.step(actions)
            if not env.agents:
                break


# --- observations --------------------------------------------------------------------------

def test_the_flat_observation_is_the_flattened_dict_one():
    """Two envs, one per mode, the same seed and actions: the flat observation is
    ``spaces.flatten`` of the Dict one at every step, and unflattens back to it."""
    kwargs = dict(stochastic=failing_moves())
    dict_env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), **kwargs)
    flat_env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE),
                                 observation_mode="flat", **kwargs)
    assert flat_env.dict_observation_space == dict_env.observation_space
    space = dict_env.observation_space
    policy = baselines.make("rp", dict_env)
    obs, info = dict_env.reset(seed=1)
    flat, flat_info = flat_env.reset(seed=1)
    steps = 0
    while True:
        assert flat.dtype == np.float32 and flat_env.observation_space.contains(flat)
        np.testing.assert_array_equal(flat, spaces.flatten(space, obs))
        assert data_equivalence(spaces.unflatten(space, flat),
                                {k: v.astype(space[k].dtype) for k, v in obs.items()})
        assert data_equivalence(info, flat_info, exact=True)
        np.testing.assert_array_equal(flat_info["action_mask"], flat_env.action_masks())
        # the mask's slice of the flat vector (the first key in the Dict's order)
        np.testing.assert_array_equal(flat[:flat_env.max_nodes + 2], obs["action_mask"])
        action = policy.act(obs, info)
        obs, reward, terminated, truncated, info = dict_env.step(action)
        flat, flat_reward, *_, flat_info = flat_env.step(action)
        assert reward == flat_reward
        steps += 1
        if terminated or truncated:
            break
    assert steps > 5 and info["replans"] >= 1


def test_the_parallel_flat_observation_is_the_flattened_agent_dict():
    dict_env = DispatchParallelEnv(RUNNING, stochastic=failing_moves())
    flat_env = DispatchParallelEnv(RUNNING, stochastic=failing_moves(), observation_mode="flat")
    space = dict_env.observation_space(dict_env.possible_agents[0])
    assert flat_env.dict_observation_space == space
    obs, infos = dict_env.reset(seed=2)
    flat, flat_infos = flat_env.reset(seed=2)
    rng = np.random.default_rng(2)
    while dict_env.agents:
        for agent in dict_env.agents:
            np.testing.assert_array_equal(flat[agent], spaces.flatten(space, obs[agent]))
            np.testing.assert_array_equal(flat_infos[agent]["action_mask"],
                                          obs[agent]["action_mask"])
            np.testing.assert_array_equal(flat_env.action_mask(agent),
                                          obs[agent]["action_mask"])
        actions = {}
        for agent in dict_env.agents:
            allowed = np.flatnonzero(obs[agent]["action_mask"][:dict_env.REPAIR])
            actions[agent] = int(rng.choice(allowed)) if len(allowed) else dict_env.REPAIR
        obs, rewards, *_, infos = dict_env.step(actions)
        flat, flat_rewards, *_, flat_infos = flat_env.step(actions)
        assert rewards == flat_rewards


def test_the_parallel_state_is_the_shared_observation_without_a_mask():
    env = DispatchParallelEnv(RUNNING)
    env.reset(seed=0)
    shared = env.dispatch_env.observe()
    expected = np.concatenate([np.asarray(v, np.float32).ravel() for k, v in shared.items()
                               if k != "action_mask"])
    np.testing.assert_array_equal(env.state(), expected)
    assert env.state_space.shape == expected.shape


# --- scripted baselines need no symbolic info ------------------------------------------------

def trace(env, name, seed):
    """Every step's action, reward and numeric info of baseline ``name``'s episode."""
    policy = baselines.make(name, env)
    policy.reset()
    obs, info = env.reset(seed=seed)
    steps = []
    while True:
        action = policy.act(obs, info)
        obs, reward, terminated, truncated, info = env.step(action)
        steps.append((action, reward, {k: info[k] for k in INFO_TYPES}))
        if terminated or truncated:
            return steps, env.failure_reason


@pytest.mark.parametrize("name", ["ro", "rp", "greedy", "random"])
def test_baselines_play_the_same_episode_with_and_without_symbolic_info(name):
    envs = [make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=failing_moves(),
                              symbolic_info=symbolic) for symbolic in (False, True)]
    for seed in range(2):
        (off, reason_off), (on, reason_on) = (trace(env, name, seed) for env in envs)
        assert len(off) == len(on) and reason_off == reason_on
        for (a, r, i), (b, s, j) in zip(off, on):
            assert (a, r) == (b, s) and data_equivalence(i, j, exact=True)
