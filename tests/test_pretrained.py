"""The shipped pretrained dispatcher (policies/pretrained/graph): small, loads on a fresh
clone, acts inside ``planexec eval`` as ``learned`` without ever choosing a masked action, and
runs on plans larger than its training layout."""

import numpy as np
import pytest

import policies
from policies.learned import model_file
from training.evaluate import EvalConfig, play_episode, run_sweep
from training.results import ResultsStore
from training.tables import label


def test_the_shipped_model_is_small_and_records_how_it_was_trained():
    model = model_file(policies.PRETRAINED)
    assert model.exists(), f"{model}: the pretrained model is missing"
    assert model.stat().st_size < 5 * 2**20
    learned = policies.load(policies.PRETRAINED)
    assert isinstance(learned.model.policy, policies.PlanGraphPolicy)
    assert learned.config["train"]["policy"] == "graph"
    assert learned.config["train"]["bc_episodes"] > 0
    assert learned.env_kwargs["max_edges"] > 0
    assert label("learned") == "learned (ours)"


def test_the_shipped_model_acts_inside_planexec_eval(tmp_path):
    config = EvalConfig(tasks=("delivery_00", "delivery_deadline_00"), runs=1,
                        policies=("learned",))
    summary = run_sweep(config, tmp_path / "results.sqlite", progress=False)
    assert (summary.total, summary.ran, summary.errors) == (2, 2, [])
    with ResultsStore(tmp_path / "results.sqlite") as store:
        rows = store.rows()
    assert {r["policy"] for r in rows} == {"learned"}
    for r in rows:
        assert r["success"] or r["failure_reason"]
        assert r["actions_executed"] > 0


@pytest.mark.parametrize("max_nodes", [74, 160])
def test_the_shipped_model_runs_on_two_plan_sizes(max_nodes):
    from planexec_env.envs import make_delivery_env
    from planexec_env.envs.parallel import parallel_env

    learned = policies.load(policies.PRETRAINED)
    kwargs = {**learned.env_kwargs, "max_nodes": max_nodes,
              "max_edges": 2 * learned.env_kwargs["max_edges"]}
    build = parallel_env if learned.multi_agent else make_delivery_env
    env = build(suite="paper", task="delivery_01", symbolic_info=False, **kwargs)
    learned.fit(env)
    episode = play_episode(learned, env, "delivery_01", seed=0)
    assert episode.invalid == 0
    assert episode.steps > 0 and episode.info["actions_executed"] > 0
    assert np.isfinite(episode.info["clock"])


def test_a_model_of_one_kind_refuses_the_other_kind_of_env():
    from planexec_env.envs import make_delivery_env
    from planexec_env.envs.parallel import parallel_env

    learned = policies.load(policies.PRETRAINED)
    other = make_delivery_env if learned.multi_agent else parallel_env
    env = other(suite="paper", task="delivery_01", symbolic_info=False, **learned.env_kwargs)
    with pytest.raises(ValueError, match="runs in a Dispatch"):
        learned.bind(env)
