"""Env snapshots: restore, then the same actions give the same trajectory (observations,
rewards, episode ends, infos, random draws), single- and multi-agent, across REPAIRs and
resets; restoring leaves a snapshot as it was; advance() is step() without the observation;
reseed() gives common random numbers and does not show the agent anything new."""

import numpy as np
from gymnasium.utils.env_checker import data_equivalence
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planexec_env.envs import make_delivery_env
from planexec_env.envs.dispatch import EPISODE_FIELDS
from planexec_env.envs.parallel import DispatchParallelEnv
from planexec_env.plans.graph import START
from planexec_env.sim.executor import SNAPSHOT_COPIED, SNAPSHOT_SHARED, SNAPSHOT_VIEWS

#: a six-robot plan of the hard tier (65 nodes), and a paper task with deadlines
TASKS = [("hard", "test", "hard_test_000"), ("paper", None, "delivery_deadline_05")]


@pytest.fixture(scope="module", params=TASKS, ids=[t[2] for t in TASKS])
def env(request):
    suite, split, task = request.param
    env = make_delivery_env(suite, task=task, split=split).unwrapped
    env.reset(seed=0)
    return env


@pytest.fixture(scope="module")
def parallel_env():
    from planexec_env.envs.delivery import delivery_kwargs

    return DispatchParallelEnv(**delivery_kwargs("hard", "hard_test_000", split="test"))


def pick(mask: np.ndarray, draw: int, repair: bool, repair_action: int) -> int:
    """An action the mask allows: REPAIR when ``repair`` (and allowed), else the ``draw``-th
    valid action other than REPAIR (REPAIR only when it is the only one)."""
    valid = np.flatnonzero(mask)
    if repair and mask[repair_action]:
        return repair_action
    others = valid[valid != repair_action]
    return int(others[draw % len(others)]) if len(others) else repair_action


def play(env, draws, repair_at=-1, actions=None):
    """Steps ``env`` with actions drawn from its masks (or the given ``actions``); everything
    a step returns, with the generator's state after it."""
    out = []
    for i, draw in enumerate(draws):
        mask = env.action_masks()
        action = actions[i] if actions is not None else pick(mask, draw, i == repair_at,
                                                             env.REPAIR)
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((action, mask, {k: v.copy() for k, v in obs.items()}, reward, terminated,
                    truncated, info, env.np_random.bit_generator.state))
        if terminated or truncated:
            break
    return out


def assert_same(first, second):
    assert len(first) == len(second)
    for a, b in zip(first, second):
        assert a[0] == b[0]
        np.testing.assert_array_equal(a[1], b[1])
        assert a[2].keys() == b[2].keys()
        for key in a[2]:
            np.testing.assert_array_equal(a[2][key], b[2][key], err_msg=key)
        assert data_equivalence(a[3:], b[3:])  # infos hold the action mask (an array)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2 ** 16), before=st.lists(st.integers(0, 10 ** 6), max_size=30),
       after=st.lists(st.integers(0, 10 ** 6), min_size=1, max_size=30),
       repair_at=st.integers(-1, 29))
def test_restore_then_the_same_actions_give_the_same_trajectory(env, seed, before, after,
                                                                repair_at):
    env.reset(seed=seed)
    play(env, before)
    if env.terminated:
        return
    snap = env.snapshot()
    first = play(env, after, repair_at)
    env.restore(snap)
    second = play(env, after, actions=[s[0] for s in first])
    assert_same(first, second)
    env.restore(snap)  # restoring did not change the snapshot: a third branch is the same
    assert_same(first, play(env, after, actions=[s[0] for s in first]))


def test_a_repair_between_snapshot_and_restore(env):
    """Across a REPAIR (a new plan graph, networks and tables): the branch that repairs
    again after the restore repeats the first exactly, and one that does not is undone."""
    env.reset(seed=3)
    play(env, [0] * 5)
    snap = env.snapshot()
    plan, nodes = env.executor.plan, env.executor.graph.num_nodes
    first = play(env, [1, 2, 3, 4, 5, 6], repair_at=0)
    assert first[0][0] == env.REPAIR and env.executor.metrics.replans == 1
    env.restore(snap)
    assert env.executor.plan is plan and env.executor.graph.num_nodes == nodes
    assert env.executor.metrics.replans == 0
    assert_same(first, play(env, [0] * len(first), actions=[s[0] for s in first]))


def test_restore_after_a_reset_returns_to_the_old_episode(env):
    env.reset(seed=11)
    play(env, [7] * 6)
    snap = env.snapshot()
    first = play(env, [5] * 8)
    env.reset(seed=12)
    play(env, [2] * 4)
    env.restore(snap)
    assert env.np_random_seed == 11
    assert_same(first, play(env, [0] * len(first), actions=[s[0] for s in first]))


def test_snapshots_are_immutable_and_restore_twice(env):
    env.reset(seed=5)
    play(env, [1] * 3)
    early = env.snapshot()
    play(env, [2] * 6)
    late = env.snapshot()
    ex = env.executor  # what policies read between steps (RP and greedy: the due nodes)
    due, due_plan, q = ex.due_vector().copy(), ex.due_vector(plan=True).copy(), \
        ex.probabilities().copy()
    tail = play(env, [3] * 6)
    env.restore(early)   # an earlier snapshot, then the later one: each is as it was taken
    play(env, [4] * 9)
    env.restore(late)
    np.testing.assert_array_equal(ex.due_vector(), due)
    np.testing.assert_array_equal(ex.due_vector(plan=True), due_plan)
    np.testing.assert_array_equal(ex.probabilities(), q)
    assert_same(tail, play(env, [0] * len(tail), actions=[s[0] for s in tail]))
    with pytest.raises(AttributeError):
        late.fields = ()  # frozen


def test_every_attribute_is_copied_or_shared(env):
    """An attribute that is neither in SNAPSHOT_COPIED nor SNAPSHOT_SHARED (a new one) fails
    here, instead of being shared by a snapshot while an episode changes it in place; the
    same for the env's episode fields."""
    fresh = make_delivery_env("paper", task="delivery_deadline_05").unwrapped
    constructed = set(vars(fresh))
    env.reset(seed=2)
    play(env, [3] * 12, repair_at=4)
    ex = env.executor
    known = set(SNAPSHOT_COPIED) | SNAPSHOT_SHARED | set(SNAPSHOT_VIEWS)
    assert set(vars(ex)) <= known, set(vars(ex)) - known
    episode = set(vars(env)) - constructed - {"executor"}
    assert episode <= set(EPISODE_FIELDS), episode - set(EPISODE_FIELDS)


def test_advance_is_step_without_the_observation(env):
    twin = env  # the same env, replayed from a snapshot: once with step(), once advance()
    twin.reset(seed=21)
    snap = twin.snapshot()
    stepped = play(twin, list(range(0, 400, 7)))
    twin.restore(snap)
    for action, _, obs, reward, terminated, truncated, info, rng in stepped:
        assert twin.advance(action) == (reward, terminated, truncated)
        assert data_equivalence(twin.step_info(), info)
        for key, value in twin.observe().items():
            np.testing.assert_array_equal(value, obs[key], err_msg=key)
        assert twin.np_random.bit_generator.state == rng
    assert twin.step_count == len(stepped)
    with pytest.raises(ValueError):
        twin.advance(twin.REPAIR + 1)


def test_reseed_gives_common_random_numbers_and_hides_nothing_new(env):
    env.reset(seed=8)
    play(env, [1] * 10)
    snap = env.snapshot()
    obs = env.observe()
    rho = env.executor.belief.rho.copy()
    futures = []
    for seed in (1, 2, 1):
        env.restore(snap)
        env.reseed(seed)
        # what the agent sees is what it saw: only the hidden draws changed
        for key, value in env.observe().items():
            np.testing.assert_array_equal(value, obs[key], err_msg=key)
        np.testing.assert_array_equal(env.executor.belief.rho, rho)
        world = env.executor.world
        assert all(r.end_time >= world.time for r in world.running.values())
        futures.append(play(env, [0] * 25))
    assert_same(futures[0], futures[2])        # the same seed, the same future
    assert [f[7] for f in futures[0]] != [f[7] for f in futures[1]]  # another seed, others
    env.restore(snap)
    assert env.executor.world.props == snap.state.world.props


def test_redraw_keeps_what_the_agent_observes(env):
    """reseed(hidden=True) changes only the facts the agent does not observe now; the
    running actions keep their start and action, and end no earlier than now."""
    env.reset(seed=4)
    play(env, [2] * 8)
    ex = env.executor
    world = ex.world
    before_props, running = world.props, {a: r.start_time for a, r in world.running.items()}
    _, unobserved = ex.belief.draw_unobserved(np.random.default_rng(0), world.props)
    env.reseed(99)
    assert (world.props ^ before_props) & ~unobserved == 0
    assert {a: r.start_time for a, r in world.running.items()} == running


def pick_joint(env, draw, repair=False):
    """A joint action from the agents' masks (the first agent asks for a REPAIR when
    ``repair``); some agents' dispatches may conflict, which the env resolves."""
    actions = {}
    for k, agent in enumerate(env.agents):
        mask = env._agent_mask(agent, env.dispatch_env.current_mask())
        valid = np.flatnonzero(mask[:env.REPAIR])
        actions[agent] = int(valid[(draw + k) % len(valid)]) if len(valid) else env.REPAIR
        if repair and k == 0 and mask[env.REPAIR]:
            actions[agent] = env.REPAIR
    return actions


def play_joint(env, draws, actions=None, repair_at=-1):
    out = []
    for i in range(len(draws)):
        if not env.agents:
            break
        joint = actions[i] if actions is not None else pick_joint(env, draws[i], i == repair_at)
        obs, rewards, terms, truncs, infos = env.step(joint)
        out.append((joint, obs, rewards, terms, truncs, infos,
                    env.dispatch_env.np_random.bit_generator.state))
    return out


def assert_same_joint(first, second):
    assert len(first) == len(second)
    for a, b in zip(first, second):
        assert a[0] == b[0] and a[2:] == b[2:]
        assert a[1].keys() == b[1].keys()
        for agent in a[1]:
            np.testing.assert_array_equal(a[1][agent]["action_mask"], b[1][agent]["action_mask"])
            for key, value in a[1][agent]["observation"].items():
                np.testing.assert_array_equal(value, b[1][agent]["observation"][key])


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2 ** 16), before=st.integers(0, 20),
       draws=st.lists(st.integers(0, 10 ** 6), min_size=1, max_size=25),
       repair=st.booleans())
def test_parallel_restore_gives_the_same_joint_trajectory(parallel_env, seed, before, draws,
                                                         repair):
    env = parallel_env
    env.reset(seed=seed)
    play_joint(env, [seed + i for i in range(before)])
    if not env.agents:
        return
    snap = env.snapshot()
    # with ``repair``, the first joint step asks for a REPAIR: a new plan graph and owners
    first = play_joint(env, draws, repair_at=0 if repair else -1)
    env.restore(snap)
    assert_same_joint(first, play_joint(env, draws, actions=[s[0] for s in first]))
    env.restore(snap)
    assert_same_joint(first, play_joint(env, draws, actions=[s[0] for s in first]))


def test_keyed_draws_give_an_action_the_same_draws_whenever_it_starts(env):
    """reseed(keyed=True): under one seed, an action started now or after a WAIT lasts the
    same multiple of its nominal duration and fails alike; another seed draws anew."""
    env.reset(seed=13)
    play(env, [1] * 4)
    nodes = [int(n) for n in np.flatnonzero(env.action_masks()[:env.WAIT])
             if env.executor.graph.kinds[n] == START]
    snap = env.snapshot()

    def draws(node, seed, wait_first):
        env.restore(snap)
        env.reseed(seed, keyed=True)
        if wait_first:
            env.advance(env.WAIT)
            if not env.action_masks()[node]:
                return None
        began = env.executor.now
        env.advance(node)
        r = env.executor.world.running.get(int(env.executor.graph.actions[node]))
        return None if r is None else ((r.end_time - r.start_time) / r.nominal, r.will_fail,
                                       began)

    compared = 0
    for node in nodes:
        for seed in range(5, 15):  # futures in which the node can still start after a WAIT
            now, later = draws(node, seed, False), draws(node, seed, True)
            assert now is not None
            if later is not None:
                assert later[2] > now[2]  # it started later ...
                assert later[:2] == pytest.approx(now[:2])  # ... with the same draws
                compared += 1
            assert draws(node, seed + 100, False)[:2] != now[:2]
    assert compared


def test_keyed_exogenous_events_keep_their_rate(env):
    """Keyed exogenous events (a Poisson process per ground event, thinned while disabled)
    have the law of the competing clocks: the first one comes after 1 / (total rate) on
    average (400 keys; fixed seeds, so the test is deterministic)."""
    env.reset(seed=1)
    world = env.executor.world
    _, total = world.model.enabled_events(world.props)
    assert total > 0
    snap = env.snapshot()
    waits = []
    for seed in range(400):
        env.restore(snap)
        env.reseed(seed, hidden=False, keyed=True)
        waits.append(world._next_exogenous[0] - world.time)
    assert np.mean(waits) == pytest.approx(1.0 / total, rel=0.15)
    env.restore(snap)
    assert world._keyed is None  # the restored world draws from np_random again
