"""Episodes end when the goal is provably lost (DispatchEnv's Episode End): a deadline passed
and relaxed reachability from the true state shows the goal out of reach, whether or not the
policy ever asks for a REPAIR; episodes that can still succeed are never cut."""

from pathlib import Path

import numpy as np
import pytest

import baselines
from baselines.floors import GreedyPolicy
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.domains.delivery.suite import load_suite
from planexec_env.envs import make_dispatch_env
from planexec_env.envs.parallel import DispatchParallelEnv

SUITE = Path(DOMAIN_FILE).parent / "suite"
STOCHASTIC = str(Path(DOMAIN_FILE).parent / "stochastic.toml")
START_AT = 60.0   # the late dispatcher starts here: the plan takes 74, the deadline is at 111


def suite_deadline(name: str) -> float:
    """The deadline of a paper-suite task, as its manifest records it."""
    return next(e.deadline for e in load_suite("paper") if e.name == name)


@pytest.fixture(scope="module")
def tight(tmp_path_factory):
    """delivery_deadline_05 with its three deadlines moved from the suite's (114.008, 1.5x
    the best known makespan of 76.005) to 111."""
    path = tmp_path_factory.mktemp("goal_lost") / "delivery_deadline_05_tight.pddl"
    text = (SUITE / "delivery_deadline_05.pddl").read_text()
    due = f"(at {suite_deadline('delivery_deadline_05'):g} "
    assert text.count(due) == 3 and 111 < suite_deadline("delivery_deadline_05")
    path.write_text(text.replace(due, "(at 111 "))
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


def assert_goal_lost(info, reason,
                     reason_has=("(order_delivered wp1)", "the deadline at 111 passed")):
    assert not info["success"]
    assert 111 <= info["clock"] <= 114, info["clock"]
    assert reason.startswith("goal lost: ")
    for part in reason_has:
        assert part in reason, reason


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
        assert_goal_lost(info, env.failure_reason)
        assert reward <= -env.reward_config.dead_end
        assert env.executor.metrics.failure_reason == env.failure_reason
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
    assert_goal_lost(infos["r0"], env.failure_reason)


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

#: RO's GAT per (task, world, seed) on the running example, recorded on the code before the
#: goal-lost end: a TIL at 20 takes away a destination no goal needs, so that from then on
#: the proof runs after every action end, and the goal's own deadline (200) is loose. The
#: suite tasks' GATs are measured in the test itself, by the same episodes with the check
#: switched off (their files and deadlines change when the suite is regenerated).
BEFORE = {
    ("running_example", None): [63.005, 63.005],
    ("running_example", "default"): [83.82196506132689, 70.07978491216433],
}
SEEDS = (0, 1)
#: a TIL at 5 takes away a destination no goal needs in each of these suite tasks (their own
#: deadlines moved to 3x the best known makespan, as loose as the suite's 148-200 once were)
EARLY = {"delivery_deadline_00": "wp3", "delivery_deadline_03": "wp2",
         "delivery_deadline_06": "wp1"}


def early_copy(tmp_path, name):
    if name == "running_example":
        text = RUNNING_EXAMPLE.read_text().replace(
            "(delivery_destination wp1)", "(delivery_destination wp1) (delivery_destination wp0)"
            " (at 20 (not (delivery_destination wp0))) (at 200 (not (delivery_destination wp1)))")
    else:
        wp = EARLY[name]
        entry = next(e for e in load_suite("paper") if e.name == name)
        due, loose = f"(at {entry.deadline:g} ", f"(at {3 * entry.best_makespan:g} "
        text = (SUITE / f"{name}.pddl").read_text()
        assert text.count(due) == entry.orders
        # the task's own deadlines loose again (1.5x the best known makespan is tight enough
        # to fail RO in the stochastic world for other reasons), at 3x
        text = text.replace(due, loose).replace(
            f"(delivery_destination {wp})",
            f"(delivery_destination {wp}) (at 5 (not (delivery_destination {wp})))", 1)
    path = tmp_path / f"{name}_early.pddl"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("name", sorted(EARLY) + ["running_example"])
def test_ro_still_succeeds_with_the_same_gat_when_a_deadline_passes(name, tmp_path):
    """Each episode twice, with the goal-lost check and with it switched off: the same
    success and the same GAT (a check that ended an episode that can still succeed would
    change both); on the running example the GATs are also the recorded ones."""
    path = early_copy(tmp_path, name)
    checks = []
    for world in (None, "default"):
        env = make_dispatch_env(str(DOMAIN_FILE), path,
                                stochastic=STOCHASTIC if world else None)
        lost = env.goal_lost
        policy = baselines.make("ro", env)

        def counting(strong=True):
            checks.append(strong)
            return lost(strong)

        def run(seed, check):
            env.goal_lost = counting if check else (lambda strong=True: None)
            obs, info = env.reset(seed=seed)
            policy.reset()
            while True:
                obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
                if terminated or truncated:
                    return info, terminated

        for seed in SEEDS:
            off, _ = run(seed, check=False)
            assert off["success"], env.failure_reason   # the scenario can succeed
            info, terminated = run(seed, check=True)
            assert info["success"] and terminated, env.failure_reason
            assert info["gat"] == pytest.approx(off["gat"])
            if (name, world) in BEFORE:
                assert info["gat"] == pytest.approx(BEFORE[name, world][seed])
    assert len(checks) >= 8 and any(checks)   # the check did run, strong as the TIL passed
