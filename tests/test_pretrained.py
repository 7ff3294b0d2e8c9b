"""The shipped pretrained dispatchers (policies/pretrained/graph, the shared multi-agent policy
``learned``, and graph_single, its single-agent version ``learned_single``): small, load on a
fresh clone, act inside ``planexec eval`` without ever choosing a masked action, and run on
plans larger than their training layout."""

import numpy as np
import pytest

import policies
from policies.learned import model_file
from training.evaluate import EvalConfig, play_episode, run_sweep
from training.results import ResultsStore
from training.tables import label

SHIPPED = sorted(policies.SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_model_is_small_and_records_how_it_was_trained(name):
    model = model_file(policies.SHIPPED[name])
    assert model.exists(), f"{model}: the pretrained model is missing"
    assert model.stat().st_size < 5 * 2**20
    learned = policies.load(policies.SHIPPED[name])
    assert isinstance(learned.model.policy, policies.PlanGraphPolicy)
    assert learned.config["train"]["policy"] == "graph"
    assert learned.config["train"]["bc_episodes"] > 0
    assert learned.env_kwargs["max_edges"] > 0
    assert learned.multi_agent == (name == "learned")
    assert label(name).endswith("(ours)")


def test_the_shipped_models_together_stay_small():
    total = sum(model_file(p).stat().st_size for p in policies.SHIPPED.values())
    assert total < 5 * 2**20


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_model_acts_inside_planexec_eval(tmp_path, name):
    config = EvalConfig(tasks=("delivery_00", "delivery_deadline_00"), runs=1,
                        policies=(name,))
    summary = run_sweep(config, tmp_path / "results.sqlite", progress=False)
    assert (summary.total, summary.ran, summary.errors) == (2, 2, [])
    with ResultsStore(tmp_path / "results.sqlite") as store:
        rows = store.rows()
    assert {r["policy"] for r in rows} == {name}
    for r in rows:
        assert r["success"] or r["failure_reason"]
        assert r["actions_executed"] > 0


@pytest.mark.parametrize("name", SHIPPED)
def test_make_env_builds_the_kind_and_layout_the_model_was_trained_on(name):
    from planexec_env.envs import DispatchEnv
    from planexec_env.envs.parallel import DispatchParallelEnv

    learned = policies.load(policies.SHIPPED[name])
    env = learned.make_env(suite="paper", task="delivery_01", symbolic_info=False)
    assert isinstance(env, DispatchParallelEnv if learned.multi_agent else DispatchEnv)
    learned.bind(env)  # the spaces are the model's: no resize needed
    inner = getattr(env, "dispatch_env", env)  # the parallel env's DispatchEnv
    assert learned.env is env and inner.repair_when == learned.env_kwargs["repair_when"]
    sized = learned.make_env(inner.tasks, layout=False, max_nodes=90, symbolic_info=False)
    assert type(sized) is (DispatchParallelEnv if learned.multi_agent else DispatchEnv)
    with pytest.raises(ValueError, match="observation space differs"):
        learned.bind(sized)
    learned.fit(sized)
    assert learned.env is sized


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("max_nodes", [74, 160])
def test_the_shipped_model_runs_on_two_plan_sizes(name, max_nodes):
    learned = policies.load(policies.SHIPPED[name])
    env = learned.make_env(suite="paper", task="delivery_01", symbolic_info=False,
                           max_nodes=max_nodes, max_edges=2 * learned.env_kwargs["max_edges"])
    learned.fit(env)
    episode = play_episode(learned, env, "delivery_01", seed=0)
    assert episode.invalid == 0
    assert episode.steps > 0 and episode.info["actions_executed"] > 0
    assert np.isfinite(episode.info["clock"])


@pytest.mark.parametrize("name", SHIPPED)
def test_a_model_of_one_kind_refuses_the_other_kind_of_env(name):
    from planexec_env.envs import make_delivery_env
    from planexec_env.envs.parallel import parallel_env

    learned = policies.load(policies.SHIPPED[name])
    other = make_delivery_env if learned.multi_agent else parallel_env
    env = other(suite="paper", task="delivery_01", symbolic_info=False, **learned.env_kwargs)
    with pytest.raises(ValueError, match="runs in a Dispatch"):
        learned.bind(env)


def test_the_shipped_single_agent_model_reads_the_observation_it_was_trained_on():
    """The shipped models were saved before the observation had an ``action_mask`` key: the
    single-agent one binds to the env all the same and sees the other keys only (the
    multi-agent one's per-agent ``observation`` has no mask key)."""
    learned = policies.load(policies.SHIPPED["learned_single"])
    env = learned.make_env(suite="paper", task="delivery_01")
    assert "action_mask" in env.observation_space.spaces
    assert set(learned.model.observation_space.spaces) == \
        set(env.observation_space.spaces) - {"action_mask"}
    learned.bind(env)
    obs, info = env.reset(seed=0)
    for _ in range(8):
        action = learned.act(obs, info)
        without = {k: v for k, v in obs.items() if k != "action_mask"}
        expected, _ = learned.model.predict(without, action_masks=env.action_masks() > 0,
                                            deterministic=True)
        assert action == int(expected)
        obs, _, terminated, truncated, info = env.step(action)
        assert not info["invalid_action"]
        if terminated or truncated:
            break
    multi = policies.load(policies.SHIPPED["learned"])
    penv = multi.make_env(suite="paper", task="delivery_01")
    agent = penv.possible_agents[0]
    assert penv.observation_space(agent)["observation"] == multi.model.observation_space
