"""The plan-graph observation (``edges``, ``edge_attr``, ``owner``, ``rank``, ``alarms``), the
deadline reward and
PlanGraphPolicy: permutation equivariance, two layouts with the same weights (resize),
save and load, and a short MaskablePPO run that never picks a masked action."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import DispatchEnv, RewardConfig, make_dispatch_env
from planexec_env.envs.observation import EDGE_FEATURES, EDGE_LABELS, kept_edges
from planexec_env.plans.graph import CAUSAL
from planexec_env.sim import StochasticModel
from planexec_env.sim.model import ActionModel, DurationModel

sb3_contrib = pytest.importorskip("sb3_contrib")
from sb3_contrib import MaskablePPO  # noqa: E402

from policies.graph_policy import PlanGraphPolicy, resize  # noqa: E402

OLD_KEYS = {"nodes", "beliefs", "fluents", "clock", "deadlines"}
GRAPH_KEYS = {"edges", "edge_attr", "owner", "rank", "alarms"}
MASK_KEY = {"action_mask"}  # in every Dict observation, beside the layout's keys


def running_env(**kwargs) -> DispatchEnv:
    return make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), **kwargs)


@pytest.fixture(scope="module")
def env():
    return running_env(symbolic_info=False, repair_when="needed")


def policy_for(env, seed: int = 0, **kwargs) -> PlanGraphPolicy:
    torch.manual_seed(seed)
    return PlanGraphPolicy(env.observation_space, env.action_space, lambda _: 3e-4,
                           num_schemas=len(env.layout.schemas), **kwargs)


def first_valid(env) -> int:
    nodes = np.flatnonzero(env.action_masks()[:env.WAIT])
    return int(nodes[0]) if len(nodes) else env.WAIT


def batch(observations) -> dict:
    return {k: torch.as_tensor(np.stack([o[k] for o in observations]))
            for k in observations[0]}


def outputs(policy, obs: dict):
    """(logits, value) of a batch, without masking."""
    with torch.no_grad():
        features = policy.extract_features(obs)
        logits, latent_vf = policy.mlp_extractor(features)
        return logits, policy.value_net(latent_vf).squeeze(-1)


def some_observations(env, steps=(0, 3, 7)):
    out = []
    obs, _ = env.reset(seed=0)
    for i in range(max(steps) + 1):
        if i in steps:
            out.append({k: v.copy() for k, v in obs.items()})
        obs, _, terminated, truncated, _ = env.step(first_valid(env))
        assert not (terminated or truncated)
    return out


# --- the observation -------------------------------------------------------------------------

def test_edge_rows_are_the_plan_graph_edges(env):
    obs, _ = env.reset(seed=0)
    assert env.layout.max_edges == 128 and env.layout_kwargs()["max_edges"] == 128
    assert set(obs) == OLD_KEYS | GRAPH_KEYS | MASK_KEY
    assert env.observation_space.contains(obs)
    edges = env.executor.graph.edges
    k = len(edges)
    assert obs["edges"].shape == (128, 2) and obs["edge_attr"].shape == (128, EDGE_FEATURES)
    np.testing.assert_array_equal(obs["edges"][:k], [(e.source, e.target) for e in edges])
    attr = obs["edge_attr"]
    np.testing.assert_array_equal(attr[:k, 0], 1.0)
    np.testing.assert_array_equal(attr[:k, 1:4].argmax(1),
                                  [EDGE_LABELS.index(e.label) for e in edges])
    np.testing.assert_array_equal(attr[:k, 1:4].sum(1), 1.0)
    lb = np.array([e.lb for e in edges])
    ub = np.array([e.ub for e in edges])
    np.testing.assert_allclose(attr[:k, 4], np.tanh(lb / 100.0), rtol=1e-6)
    np.testing.assert_allclose(attr[:k, 5], np.tanh(ub / 100.0), rtol=1e-6)
    np.testing.assert_array_equal(attr[:k, 6], np.isfinite(ub))
    assert {e.label for e in edges} == set(EDGE_LABELS)
    assert not obs["edges"][k:].any() and not attr[k:].any()   # padding is zero
    n = env.executor.graph.num_nodes
    # the owner: the robot that is the action's first argument, by its index in the task
    robots = env.task.objects_of_type("robot")
    g = env.executor.graph
    first_args = [env.task.actions[int(g.actions[i])].args[0] for i in range(1, n)]
    owners = [-1] + [robots.index(a) if a in robots else -1 for a in first_args]
    np.testing.assert_array_equal(obs["owner"][:n], owners)
    np.testing.assert_array_equal(obs["owner"][n:], -1.0)
    # they change only with the plan: the same rows a few steps later
    for _ in range(3):
        later, *_ = env.step(first_valid(env))
    assert env.executor.graph.edges is edges
    for key in ("edges", "edge_attr", "owner"):
        np.testing.assert_array_equal(later[key], obs[key])


def test_rank_orders_the_nodes_not_done_by_expected_time():
    from baselines import make

    env = running_env(stochastic=None)
    ro = make("ro", env)
    obs, info = env.reset(seed=0)
    for _ in range(40):
        ex, n = env.executor, env.executor.graph.num_nodes
        rank = obs["rank"]
        alive = ex.status[:n] != 2
        # 1, 1/2, 1/3, ... over the nodes not done, 0 elsewhere (padding included)
        np.testing.assert_allclose(np.sort(rank[:n][alive])[::-1],
                                   1.0 / (1.0 + np.arange(alive.sum())), rtol=1e-6)
        assert not rank[:n][~alive].any() and not rank[n:].any()
        # by expected time: a node ranked above another is not expected later
        expected = np.maximum(-ex.stn.d[:n, 0], ex.relative_now())
        order = np.argsort(-rank[:n])[:alive.sum()]
        assert (np.diff(expected[order]) >= -1e-9).all()
        # without noise, RO follows the plan: what it dispatches is the first start by rank
        action = ro.act(obs, info)
        if action < env.WAIT:
            starts = [i for i in order if env.action_masks()[i]]
            assert action == starts[0]
        np.testing.assert_array_equal(obs["alarms"], [0, 0, 0])   # nothing went wrong
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert info["success"]


def test_alarms_show_the_triggers():
    from planexec_env.envs.observation import ALARMS

    env = running_env(stochastic=StochasticModel(defaults=ActionModel(failure_probability=0.5)))
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        for _ in range(60):
            ex = env.executor
            want = [not ex.stn.consistent, bool(ex.triggers), ex.has_recent_triggers]
            np.testing.assert_array_equal(obs["alarms"], np.array(want, dtype=np.float32))
            if obs["alarms"][ALARMS.index("triggered_recently")]:
                return
            obs, _, terminated, truncated, _ = env.step(first_valid(env))
            if terminated or truncated:
                break
    pytest.fail("no trigger in 20 episodes of actions that fail half the time")


def test_a_repaired_plan_gets_its_own_edge_rows():
    env = running_env(repair_when="always", symbolic_info=False)
    env.reset(seed=0)
    env.step(first_valid(env))
    before = env.executor.graph
    obs, *_ = env.step(env.REPAIR)
    g = env.executor.graph
    assert g is not before
    np.testing.assert_array_equal(obs["edges"][:len(g.edges)],
                                  [(e.source, e.target) for e in g.edges])
    assert not obs["edge_attr"][len(g.edges):].any()


def test_max_edges_zero_is_the_old_observation(env):
    old = running_env(max_edges=0, symbolic_info=False, repair_when="needed")
    assert set(old.observation_space.spaces) == OLD_KEYS | MASK_KEY
    assert old.layout_kwargs()["max_edges"] == 0
    a, _ = old.reset(seed=0)
    b, _ = env.reset(seed=0)
    assert set(a) == OLD_KEYS | MASK_KEY
    for key in OLD_KEYS | MASK_KEY:
        np.testing.assert_array_equal(a[key], b[key])
    with pytest.raises(ValueError, match="max_edges"):
        running_env(max_edges=-1)


def test_too_many_edges_keep_duration_and_interference_first():
    small = running_env(max_edges=20, symbolic_info=False)
    obs, _ = small.reset(seed=0)
    edges = small.executor.graph.edges
    assert len(edges) > 20
    kept = kept_edges(edges, 20)
    non_causal = [e for e in edges if e.label != CAUSAL]
    assert kept[:len(non_causal)] == non_causal[:20]
    np.testing.assert_array_equal(obs["edges"], [(e.source, e.target) for e in kept])
    assert obs["edge_attr"][:, 0].all()
    assert kept_edges(edges, len(edges)) == list(edges)


def test_checkers_pass_with_the_edge_keys(env):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    checked = running_env(render_mode="ansi")
    assert "edges" in checked.observation_space.spaces
    check_env(checked)
    sb3_check(checked)


def test_the_parallel_env_adds_owned_and_agent_to_the_edge_keys():
    from planexec_env.envs.parallel import DispatchParallelEnv

    penv = DispatchParallelEnv([("running", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))],
                               symbolic_info=False)
    observations, _ = penv.reset(seed=0)
    agent = penv.agents[0]
    o = observations[agent]["observation"]
    assert {"edges", "edge_attr", "owner", "owned", "agent"} <= set(o)
    assert penv.observation_space(agent).contains(observations[agent])
    np.testing.assert_array_equal(o["owned"] > 0, o["owner"] == 0)


# --- the deadline reward ---------------------------------------------------------------------

def test_deadline_reward_charges_a_deadline_passing_before_the_goal(deadline_example):
    slow = StochasticModel(defaults=ActionModel(0.0, DurationModel("uniform", 2.0, 2.0)),
                           source="test")
    problem = deadline_example(100)  # twice the durations: the goal comes after 100
    envs = [make_dispatch_env(str(DOMAIN_FILE), problem, stochastic=slow,
                              reward=RewardConfig(deadline=d), symbolic_info=False)
            for d in (0.0, 3.0)]
    assert RewardConfig().deadline == 0.0
    for e in envs:
        e.reset(seed=0)
    charged = []
    for _ in range(25):
        action = first_valid(envs[0])
        before = envs[0].executor.now
        (_, r0, *_), (_, r3, *_) = [e.step(action) for e in envs]
        now = envs[0].executor.now
        expected = -3.0 if before < 100.0 <= now and not envs[0].executor.world.goal_reached() \
            else 0.0
        assert r3 - r0 == pytest.approx(expected)
        charged.append(expected)
    assert charged.count(-3.0) == 1   # once, when the clock passes 100


# --- the policy ------------------------------------------------------------------------------

def test_the_policy_needs_the_edge_keys():
    old = running_env(max_edges=0)
    with pytest.raises(ValueError, match="max_edges > 0"):
        policy_for(old)


def test_permutation_equivariance(env):
    policy = policy_for(env, ortho_init=False)   # PyTorch's init: logits far apart
    observations = some_observations(env)
    rng = np.random.default_rng(0)
    n, m = env.layout.max_nodes, env.layout.max_edges
    permuted = []
    perms = []
    for o in observations:
        perm = rng.permutation(n)            # new row i holds old node perm[i]
        inverse = np.argsort(perm)
        rows = rng.permutation(m)            # the edge rows shuffled too
        p = {k: v.copy() for k, v in o.items()}
        p["nodes"] = o["nodes"][perm]
        p["owner"] = o["owner"][perm]
        p["rank"] = o["rank"][perm]
        p["edges"] = inverse[o["edges"].astype(int)].astype(np.float32)[rows]
        p["edge_attr"] = o["edge_attr"][rows]
        permuted.append(p)
        perms.append(perm)
    logits, value = outputs(policy, batch(observations))
    logits_p, value_p = outputs(policy, batch(permuted))
    present = torch.as_tensor(np.stack([o["nodes"][:, 0] for o in observations]) > 0.5)
    assert logits[:, :n][present].std() > 0.01   # the test could tell nodes apart
    for i, perm in enumerate(perms):
        torch.testing.assert_close(logits_p[i, :n], logits[i, :n][perm], atol=1e-5, rtol=0)
    torch.testing.assert_close(logits_p[:, n:], logits[:, n:], atol=1e-5, rtol=0)
    torch.testing.assert_close(value_p, value, atol=1e-5, rtol=0)
    # and the mask, permuted the same way, allows the same actions
    mask = torch.as_tensor(np.stack([o["nodes"][:, -1] for o in observations]) > 0.5)
    mask_p = torch.as_tensor(np.stack([p["nodes"][:, -1] for p in permuted]) > 0.5)
    for i, perm in enumerate(perms):
        assert torch.equal(mask_p[i], mask[i][perm])


def test_no_weight_depends_on_the_layout(env):
    """The same plan in a bigger layout (nodes, edges, robots, propositions, deadlines): the
    same logits for its nodes, WAIT and REPAIR and the same value, with the same weights."""
    kwargs = env.layout_kwargs()
    big = running_env(symbolic_info=False, repair_when="needed",
                      **{**kwargs, "max_nodes": 96, "max_edges": 300, "robots": 4,
                         "max_props": kwargs["max_props"] + 5, "max_deadlines": 3})
    small_policy = policy_for(env, ortho_init=False)
    big_policy = resize(small_policy, big.observation_space, big.action_space)
    assert big_policy.observation_space == big.observation_space
    a = some_observations(env)
    b = some_observations(big)
    logits_a, value_a = outputs(small_policy, batch(a))
    logits_b, value_b = outputs(big_policy, batch(b))
    n = env.layout.max_nodes
    torch.testing.assert_close(logits_b[:, :n], logits_a[:, :n], atol=1e-5, rtol=0)
    assert (logits_b[:, n:96] < -1e7).all()                    # padding nodes
    torch.testing.assert_close(logits_b[:, 96:], logits_a[:, n:], atol=1e-5, rtol=0)
    torch.testing.assert_close(value_b, value_a, atol=1e-5, rtol=0)


def test_a_model_runs_on_two_plan_sizes_with_resize(env, tmp_path):
    model = MaskablePPO(PlanGraphPolicy, env, n_steps=32, batch_size=16, n_epochs=1, seed=0,
                        policy_kwargs=dict(num_schemas=len(env.layout.schemas), hidden_dim=16))
    big = running_env(symbolic_info=False, repair_when="needed",
                      **{**env.layout_kwargs(), "max_nodes": 100, "max_edges": 256})
    with pytest.raises(ValueError):
        MaskablePPO.load(_saved(model, tmp_path), env=big)   # the spaces differ
    moved = resize(model, big.observation_space, big.action_space, env=big)
    for name, tensor in model.policy.state_dict().items():
        assert torch.equal(moved.policy.state_dict()[name], tensor)
    for e, m in ((env, model), (big, moved)):
        obs, _ = e.reset(seed=0)
        for _ in range(10):
            mask = e.action_masks()
            action, _ = m.predict(obs, action_masks=mask, deterministic=True)
            assert mask[int(action)]
            obs, _, terminated, truncated, _ = e.step(int(action))
            if terminated or truncated:
                break
    moved.learn(32)   # it trains on the new layout too


def _saved(model, tmp_path) -> str:
    path = str(tmp_path / "model.zip")
    model.save(path)
    return path


def test_save_and_load_give_the_same_actions(env, tmp_path):
    model = MaskablePPO(PlanGraphPolicy, env, n_steps=32, batch_size=16, n_epochs=1, seed=0,
                        policy_kwargs=dict(num_schemas=len(env.layout.schemas), hidden_dim=16,
                                           rounds=3))
    model.learn(32)
    loaded = MaskablePPO.load(_saved(model, tmp_path), env=env)
    assert isinstance(loaded.policy, PlanGraphPolicy)
    policy_file = str(tmp_path / "policy.pt")
    model.policy.save(policy_file)
    policy = PlanGraphPolicy.load(policy_file)
    obs, _ = env.reset(seed=3)
    for _ in range(15):
        mask = env.action_masks()
        actions = [int(m.predict(obs, action_masks=mask, deterministic=True)[0])
                   for m in (model, loaded, policy)]
        assert actions[0] == actions[1] == actions[2]
        obs, _, terminated, truncated, _ = env.step(actions[0])
        if terminated or truncated:
            obs, _ = env.reset(seed=4)


def test_one_network_serves_the_agents_of_the_parallel_env():
    from planexec_env.envs.parallel import DispatchParallelEnv

    penv = DispatchParallelEnv([("running", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))],
                               symbolic_info=False)
    agent = penv.possible_agents[0]
    space = penv.observation_space(agent)["observation"]
    torch.manual_seed(0)
    policy = PlanGraphPolicy(space, penv.action_space(agent), lambda _: 3e-4,
                             num_schemas=len(penv.dispatch_env.layout.schemas))
    assert policy.features_extractor.owned   # detected from the space
    observations, _ = penv.reset(seed=0)
    for _ in range(5):
        actions = {}
        for a in penv.agents:
            o = observations[a]
            mask = o["action_mask"].astype(bool)
            actions[a] = int(policy.predict(o["observation"], action_masks=mask,
                                            deterministic=True)[0])
            assert mask[actions[a]]
        observations, *_ = penv.step(actions)
    # the agents' own nodes are a feature: the agents see different logits
    obs = batch([observations[a]["observation"] for a in penv.agents])
    logits, _ = outputs(policy, obs)
    assert not torch.allclose(logits[0], logits[1])


def test_maskable_ppo_learns_without_picking_a_masked_action(deadline_example):
    from stable_baselines3.common.callbacks import BaseCallback

    class Check(BaseCallback):
        def __init__(self):
            super().__init__()
            self.steps = self.trainings = 0

        def _on_step(self) -> bool:
            actions, masks = self.locals["actions"], self.locals["action_masks"]
            for action, mask in zip(np.ravel(actions), np.reshape(masks, (len(actions), -1))):
                assert mask[int(action)], "a masked action was chosen"
            assert not any(info["invalid_action"] for info in self.locals["infos"])
            self.steps += 1
            return True

        def _on_rollout_start(self) -> None:   # after each training but the last
            values = self.model.logger.name_to_value
            if "train/loss" in values:
                self.trainings += 1
                for key in ("train/loss", "train/value_loss", "train/policy_gradient_loss",
                            "train/entropy_loss"):
                    assert np.isfinite(values[key]), key

    from planexec_env.domains.delivery import resolve_stochastic

    tasks = [("running", str(DOMAIN_FILE), str(RUNNING_EXAMPLE)),
             ("deadline", str(DOMAIN_FILE), deadline_example(100))]
    train_env = DispatchEnv(tasks, stochastic=resolve_stochastic("default"),
                            repair_when="needed", symbolic_info=False, plan_time_limit=15.0)
    model = MaskablePPO(PlanGraphPolicy, train_env, n_steps=64, batch_size=32, n_epochs=2,
                        seed=0, policy_kwargs=dict(num_schemas=len(train_env.layout.schemas),
                                                   hidden_dim=32))
    check = Check()
    model.learn(256, callback=check)
    assert check.steps == 256 and check.trainings >= 3
    assert np.isfinite(model.logger.name_to_value["train/loss"])   # the last training
    for p in model.policy.parameters():
        assert torch.isfinite(p).all()
