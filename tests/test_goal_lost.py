"""Episodes end when the goal is provably lost (DispatchEnv's Episode End): a deadline passed
and relaxed reachability from the true state shows the goal out of reach, whether or not the
policy ever asks for a REPAIR; episodes that can still succeed are never cut."""

from pathlib import Path

import numpy as np
import pytest

import baselines
from baselines.floors import GreedyPolicy
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.envs.parallel import DispatchParallelEnv

SUITE = Path(DOMAIN_FILE).parent / "suite"
STOCHASTIC = str(Path(DOMAIN_FILE).parent / "stochastic.toml")
START_AT = 60.0   # the late dispatcher starts here: the plan takes 74, the deadline is at 111


@pytest.fixture(scope="module")
def tight(tmp_path_factory):
    """delivery_deadline_05 with its three deadlines moved from 189.011 to 111."""
    path = tmp_path_factory.mktemp("goal_lost") / "delivery_deadline_05_tight.pddl"
    text = (SUITE / "delivery_deadline_05.pddl").read_text()
    assert text.count("(at 189.011 ") == 3
    path.write_text(text.replace("(at 189.011 ", "(at 111 "))
    return str(path)


class LateNeverRepairing(GreedyPolicy):
    """WAITs until ``START_AT``, then the greedy dispatch; REPAIRs only when it is the sole
    valid action (without the goal-lost end it runs to the time limit in a world with
    exogenous events, ``time limit``, 5000 time units after the goal was lost)."""

    def __init__(self, env):
        super().__init__(env, repair_on_trigger=False)

    def act(self, obs, info):
        env = self.env
        if env.executor.now < START_AT and env.action_masks()[env.WAIT]:
            return env.WAIT
        return super().act(obs, info)


def assert_goal_lost(info, reason_has=("(order_delivered wp1)", "the deadline at 111 passed")):
    assert not info["success"]
    assert 111 <= info["clock"] <= 114, info["clock"]
    assert info["failure_reason"].startswith("goal lost: ")
    for part in reason_has:
        assert part in info["failure_reason"], info["failure_reason"]


@pytest.mark.parametrize("stochastic", [None, STOCHASTIC])
def test_a_policy_that_never_repairs_ends_when_the_deadline_passes(tight, stochastic):
    env = make_dispatch_env(str(DOMAIN_FILE), tight, stochastic=stochastic)
    policy = LateNeverRepairing(env)
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        while True:
            action = policy.act(obs, info)
            assert action != env.REPAIR
            obs, reward, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        assert terminated and not truncated
        assert_goal_lost(info)
        assert reward <= -env.reward_config.dead_end
        assert env.executor.metrics.failure_reason == info["failure_reason"]
        assert env.action_masks()[env.REPAIR] and env.terminated   # as any dead end


def test_the_parallel_env_ends_as_well(tight):
    env = DispatchParallelEnv([("tight", str(DOMAIN_FILE), tight)], stochastic=STOCHASTIC)
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {}
        late = env.executor.now < START_AT
        for agent in env.agents:
            mask = obs[agent]["action_mask"]
            mine = np.flatnonzero(mask[:env.WAIT])
            if late and mask[env.WAIT]:
                actions[agent] = env.WAIT
            elif len(mine):
                actions[agent] = int(mine[0])
            else:
                actions[agent] = env.WAIT if mask[env.WAIT] else env.REPAIR
        assert env.REPAIR not in actions.values()
        obs, rewards, terms, truncs, infos = env.step(actions)
    assert all(terms.values()) and not any(truncs.values())
    assert_goal_lost(infos["r0"])


def test_the_proof_counts_what_executing_actions_will_add(tight):
    """After the deadlines, the goal facts whose unload is running are not claimed lost: the
    proof lets running actions' end effects hold now (as if they ended now)."""
    env = make_dispatch_env(str(DOMAIN_FILE), tight, stochastic=None)
    env.reset(seed=0)
    world, task = env.executor.world, env.task
    assert env.goal_lost() is None                   # at the start nothing is lost
    for wp in ("wp1", "wp7", "wp8"):                 # the deadlines passed
        world.props &= ~(1 << task.prop_index[f"(delivery_destination {wp})"])
    world.tils = []
    world.time = 112.0

    def lost_goals():
        why = env.goal_lost()
        assert why is not None and "the deadline at 111 passed" in why
        return why.split(" can no longer")[0]

    try:
        assert lost_goals() == ("goal lost: (order_delivered wp1) (order_delivered wp7) "
                                "(order_delivered wp8)")
        unload = next(a for a, act in enumerate(task.actions)
                      if act.name == "(wait_unload r0 wp1)")
        world.running[unload] = type("Running", (), {"redirect": None})()  # it runs now
        assert lost_goals() == "goal lost: (order_delivered wp7) (order_delivered wp8)"
    finally:
        env.reset(seed=0)


# --- never a false end -------------------------------------------------------------------

#: RO's GAT per (task, world, seed), recorded on the code before the goal-lost end: a TIL
#: at 5 takes away a destination no goal needs, so that from then on the proof runs after
#: every action end, and the tasks' own deadlines (148 to 200) are loose
BEFORE = {
    ("delivery_deadline_00", None): [87.005, 87.005],
    ("delivery_deadline_00", "default"): [110.11742727194554, 115.40332949089753],
    ("delivery_deadline_03", None): [85.006, 85.006],
    ("delivery_deadline_03", "default"): [118.38454338801608, 85.11792944990935],
    ("delivery_deadline_06", None): [71.006, 71.006],
    ("delivery_deadline_06", "default"): [79.43833163656315, 75.2114663313817],
    ("running_example", None): [63.005, 63.005],
    ("running_example", "default"): [83.82196506132689, 70.07978491216433],
}
EARLY = {"delivery_deadline_00": "wp3", "delivery_deadline_03": "wp2",
         "delivery_deadline_06": "wp1"}


def early_copy(tmp_path, name):
    if name == "running_example":
        text = RUNNING_EXAMPLE.read_text().replace(
            "(delivery_destination wp1)", "(delivery_destination wp1) (delivery_destination wp0)"
            " (at 20 (not (delivery_destination wp0))) (at 200 (not (delivery_destination wp1)))")
    else:
        wp = EARLY[name]
        text = (SUITE / f"{name}.pddl").read_text().replace(
            f"(delivery_destination {wp})",
            f"(delivery_destination {wp}) (at 5 (not (delivery_destination {wp})))", 1)
    path = tmp_path / f"{name}_early.pddl"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("name", sorted(EARLY) + ["running_example"])
def test_ro_still_succeeds_with_the_same_gat_when_a_deadline_passes(name, tmp_path):
    path = early_copy(tmp_path, name)
    checks = []
    for world in (None, "default"):
        env = make_dispatch_env(str(DOMAIN_FILE), path,
                                stochastic=STOCHASTIC if world else None)
        lost = env.goal_lost

        def counting(strong=True):
            checks.append(strong)
            return lost(strong)

        env.goal_lost = counting
        policy = baselines.make("ro", env)
        for seed, gat in enumerate(BEFORE[name, world]):
            obs, info = env.reset(seed=seed)
            policy.reset()
            while True:
                obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
                if terminated or truncated:
                    break
            assert info["success"] and terminated, info["failure_reason"]
            assert info["gat"] == pytest.approx(gat)
    assert len(checks) >= 8 and any(checks)   # the check did run, strong as the TIL passed
