"""The rollout dispatcher: registered; its simulations leave the episode exactly as it was;
with K=1 in a deterministic world the simulated future of the base policy's own action is
the base policy's episode, and it leaves the base's action only for a strictly better one
(so it does at least as well); deterministic by seed; never a masked action."""

import math

import numpy as np
from gymnasium.utils.env_checker import data_equivalence
import pytest

import baselines
from baselines.rollout import Estimate, FirstLevel, RolloutPolicy, simulation_repairer
from planexec_env.envs import make_delivery_env
from planexec_env.plans.time_triggered import TIME_TOLERANCE


@pytest.fixture(scope="module")
def hard_env():
    return make_delivery_env("hard", task="hard_test_003", split="test").unwrapped


@pytest.fixture(scope="module")
def deterministic_env():
    return make_delivery_env("hard", task="hard_test_003", split="test",
                             stochastic=None).unwrapped


def base_episode(env, policy, seed, limit=10 ** 4):
    """(action, reward, terminated, truncated, info) per step of ``policy`` from ``seed``."""
    obs, info = env.reset(seed=seed)
    out = []
    for _ in range(limit):
        action = policy.act(obs, info)
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((action, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return out


def test_registered_and_checked(hard_env):
    assert "rollout" in baselines.BASELINES
    policy = baselines.make("rollout", hard_env, rollouts=3, horizon=None, base="ro")
    assert isinstance(policy, RolloutPolicy) and policy.rollouts == 3 and policy.horizon is None
    from training.evaluate import check_policy_name

    check_policy_name("rollout")
    for bad in ({"base": "random"}, {"repair": "sometimes"}, {"rollouts": 0},
                {"horizon": -1}, {"criterion": "speed"}):
        with pytest.raises(ValueError):
            RolloutPolicy(hard_env, **bad)


def test_horizon_zero_is_the_base_policy(hard_env):
    rollout = RolloutPolicy(hard_env, horizon=0, base="greedy_lazy")
    mine = base_episode(hard_env, rollout, seed=4)
    theirs = base_episode(hard_env, rollout._make_base(), seed=4)
    assert [s[0] for s in mine] == [s[0] for s in theirs]
    assert rollout.simulated_steps == 0


def test_simulating_leaves_the_episode_as_it_was():
    """The env is stepped with the base policy's actions while the rollout simulates, at
    every decision, every candidate (REPAIR included: planner calls, new plans) for K
    futures: the episode is step for step the base policy's own."""
    env = make_delivery_env("paper", task="delivery_deadline_05").unwrapped
    rollout = RolloutPolicy(env, rollouts=2, horizon=6, base="greedy_lazy", repair="always")
    base = rollout._make_base()
    theirs = base_episode(env, base, seed=9, limit=25)
    obs, info = env.reset(seed=9)
    repairs = 0
    for action, reward, terminated, truncated, their_info in theirs:
        rollout.act(obs, info)
        chosen_by_base, estimates = rollout.last
        assert chosen_by_base == action
        repairs += any(e.action == env.REPAIR for e in estimates)
        obs, r, te, tr, info = env.step(action)
        assert (r, te, tr) == (reward, terminated, truncated)
        assert data_equivalence(info, their_info)  # info holds the action mask
    assert repairs and rollout.simulated_steps > len(theirs)


def test_k1_in_a_deterministic_world(deterministic_env):
    """K=1, to the episode's end, no randomness: the simulated future of the base policy's
    action at the first decision is the base policy's episode; at every decision the rollout
    keeps the base's action unless another is strictly better; and it does at least as well
    as its base (Bertsekas' cost improvement of rollout over a sequentially consistent base)."""
    env = deterministic_env
    rollout = RolloutPolicy(env, rollouts=1, horizon=None, base="greedy_lazy")
    theirs = base_episode(env, rollout._make_base(), seed=1)
    base_success, base_gat = theirs[-1][4]["success"], theirs[-1][4]["gat"]
    obs, info = env.reset(seed=1)
    first = True
    while True:
        action = rollout.act(obs, info)
        base_action, estimates = rollout.last
        if estimates:
            assert estimates[0].action == base_action
            chosen = next(e for e in estimates if e.action == action)
            assert not any(e.beats(chosen) for e in estimates)
            if action != base_action:
                assert chosen.beats(estimates[0])
            if first:  # the base's own future, simulated, is its episode
                assert estimates[0].successes == int(base_success)
                if base_success:
                    assert math.isclose(estimates[0].gat, base_gat, abs_tol=TIME_TOLERANCE)
                first = False
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert info["success"] >= base_success
    if base_success:
        assert info["gat"] <= base_gat + TIME_TOLERANCE


def test_choices_are_deterministic_by_seed(hard_env):
    def choices(seed):
        rollout = RolloutPolicy(hard_env, rollouts=2, horizon=8, base="greedy_lazy", seed=seed)
        return [s[0] for s in base_episode(hard_env, rollout, seed=6, limit=30)], rollout

    first, policy = choices(0)
    assert choices(0)[0] == first
    seeds = [s.generate_state(2).tolist() for s in policy.future_seeds()]
    other = RolloutPolicy(hard_env, rollouts=2, seed=1).future_seeds()
    assert seeds != [s.generate_state(2).tolist() for s in other]


@pytest.mark.parametrize("repair_when", ["always", "needed"])
def test_never_a_masked_action(repair_when):
    env = make_delivery_env("hard", task="hard_test_004", split="test",
                            repair_when=repair_when).unwrapped
    rollout = RolloutPolicy(env, rollouts=2, horizon=10, base="ro", repair="always")
    obs, info = env.reset(seed=2)
    for _ in range(40):
        mask = env.action_masks()
        action = rollout.act(obs, info)
        assert mask[action], (action, np.flatnonzero(mask))
        assert all(mask[e.action] for e in rollout.last[1])
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break


def test_estimate_order():
    # (action, successes, mean GAT, goal facts, return, ended)
    slow, fast = Estimate(1, 2, 90.0, 5.0, 1.0, 2), Estimate(2, 2, 80.0, 5.0, 0.5, 2)
    assert fast.beats(slow) and not slow.beats(fast)
    assert slow.beats(fast, criterion="return")
    assert Estimate(3, 3, math.inf, 4.0, -5.0, 3).beats(fast)
    tie = Estimate(4, 2, 80.0 + TIME_TOLERANCE / 2, 5.0, 9.0, 2)
    assert not tie.beats(fast) and not fast.beats(tie)  # ties keep the incumbent
    # failed futures: more goal facts achieved wins; a higher return (failing sooner) does not
    progress, early = Estimate(5, 0, math.inf, 4.0, -9.0, 2), Estimate(6, 0, math.inf, 3.0, -7.0, 2)
    assert progress.beats(early) and not early.beats(progress)


def test_simulated_repairs_stay_on_the_first_effort_level():
    calls = []

    class Ladder:
        name, levels = "ladder", 3

        def solve_level(self, level, *args, **kwargs):
            calls.append(level)
            return level

        def settings(self):
            return {}

    class Repairer:
        def __init__(self):
            self.planner, self.cache = Ladder(), object()

    real = Repairer()
    quick = simulation_repairer(real)
    assert quick is not real and quick.cache is real.cache and real.planner.levels == 3
    assert isinstance(quick.planner, FirstLevel) and quick.planner.levels == 1
    assert quick.planner.solve_pddl("d", "p", 1.0) == 0 and calls == [0]
    assert quick.planner.name == "ladder"
    flat = Repairer()
    flat.planner.levels = 1
    assert simulation_repairer(flat) is flat
