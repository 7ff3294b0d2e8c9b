"""Imitation of RO (training/imitation.py): demonstrations in the learner's env, behaviour
cloning, DAgger, and a training run that clones before PPO (single- and multi-agent)."""

import csv
import json
import math

import numpy as np
import pytest
from test_training import CountInvalid

from training.imitation import (Demonstrations, behaviour_clone, clone_accuracy,
                                collect_demonstrations)
from training.train import TrainConfig, _env_kwargs, train

SMALL_PPO = {"n_steps": 128, "batch_size": 64, "n_epochs": 2}


@pytest.fixture(scope="module")
def setting():
    from training.tasks import suite_layout, training_pool

    layout = suite_layout()
    pool = training_pool(2, seed=0, layout=layout)
    return pool, _env_kwargs(TrainConfig(max_steps=200), layout)


@pytest.fixture(scope="module")
def demos(setting):
    pool, env_kwargs = setting
    return collect_demonstrations(pool, env_kwargs, seeds=(0, 1))


def _model(pool, env_kwargs, multi_agent=False, seed=0):
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.multiagent import SharedPolicyVecEnv
    from training.train import make_env

    venv = SharedPolicyVecEnv(pool, env_kwargs, seed=seed) if multi_agent else \
        DummyVecEnv([lambda: make_env(pool, env_kwargs, seed)])
    return MaskablePPO("MultiInputPolicy", venv, seed=seed, verbose=0, **SMALL_PPO)


def test_demonstrations_follow_the_learners_mask_and_space(setting, demos):
    from planexec_env.envs import DispatchEnv

    pool, env_kwargs = setting
    space = DispatchEnv(pool, **env_kwargs).observation_space
    n = len(demos)
    assert n == demos.stats["steps"] > 0 and demos.stats["episodes"] == 4
    assert set(demos.obs) == set(space.spaces)
    for key, box in space.spaces.items():
        assert demos.obs[key].shape == (n,) + box.shape and demos.obs[key].dtype == box.dtype
        assert all(box.contains(row) for row in demos.obs[key][::7])
    assert demos.masks.shape == (n, space["nodes"].shape[0] + 2)
    # every label is allowed by the mask recorded with it; the teacher's own choices that
    # the learner's mask forbids (REPAIR without a trigger) are counted and substituted
    assert demos.masks[np.arange(n), demos.actions].all() and demos.valid.all()
    forbidden = ~demos.masks[np.arange(n), demos.teacher_actions]
    assert forbidden.sum() == sum(demos.stats["mismatch"].values())
    assert (demos.teacher_actions != demos.actions).sum() == forbidden.sum()
    assert demos.stats["invalid_executed"] == 0 and demos.stats["success"] > 0
    # returns are the discounted rewards: finite, and RO reaches the goal (reward > 0)
    assert np.isfinite(demos.returns).all() and demos.returns[demos.episode == 0][0] > 0


def test_demonstrations_are_deterministic_and_round_trip(setting, demos, tmp_path):
    pool, env_kwargs = setting
    again = collect_demonstrations(pool[:1], env_kwargs, seeds=(0,))
    first = demos.episode == 0  # seed-major: the first episode is pool[0] with seed 0
    assert np.array_equal(again.actions, demos.actions[first])
    assert np.array_equal(again.obs["nodes"], demos.obs["nodes"][first])
    loaded = Demonstrations.load(demos.save(tmp_path / "demos.npz"))
    assert loaded.stats == demos.stats
    for key in demos.obs:
        assert np.array_equal(loaded.obs[key], demos.obs[key])
    for name in ("masks", "actions", "teacher_actions", "valid", "returns", "episode"):
        assert np.array_equal(getattr(loaded, name), getattr(demos, name))
    both = demos + again
    assert len(both) == len(demos) + len(again) and both.episode.max() == 4


def test_behaviour_cloning_fits_the_teacher(setting, demos):
    pool, env_kwargs = setting
    model = _model(pool, env_kwargs)
    before = clone_accuracy(model.policy, demos)
    history = behaviour_clone(model, demos, epochs=8, batch_size=64, lr=1e-3, seed=0)
    assert len(history) == 8
    assert all(math.isfinite(r["loss"]) for r in history)
    assert history[-1]["policy_loss"] < 0.5 * history[0]["policy_loss"]
    assert history[-1]["value_loss"] < history[0]["value_loss"]
    assert history[-1]["accuracy"] > 0.8 and history[-1]["accuracy"] > before
    assert history[-1]["choice_accuracy"] > 0.7
    # deterministic: the same model seed and cloning seed give the same epochs
    twin = _model(pool, env_kwargs)
    assert behaviour_clone(twin, demos, epochs=8, batch_size=64, lr=1e-3, seed=0) == history


def test_repair_weight_must_be_positive(setting, demos):
    pool, env_kwargs = setting
    with pytest.raises(ValueError, match="repair_weight"):
        behaviour_clone(_model(pool, env_kwargs), demos, epochs=1, repair_weight=0.0)
    with pytest.raises(ValueError, match="repair_rows"):
        behaviour_clone(_model(pool, env_kwargs), demos, epochs=1, repair_rows="all")


@pytest.mark.parametrize("repair_rows, expected", [("label", "repair"), ("offered", "node")])
def test_repair_weight_goes_to_the_rows_it_names(setting, demos, repair_rows, expected):
    """One state three times, REPAIR and a node allowed: labelled REPAIR once and the node
    twice. Weighted 8 on the REPAIR label, REPAIR wins (8 against 2); weighted 8 on every row
    that offers REPAIR, the node wins (8 against 16)."""
    import torch as th

    pool, env_kwargs = setting
    repair, node = demos.masks.shape[1] - 1, 0
    one = Demonstrations(
        obs={k: np.repeat(v[:1], 3, axis=0) for k, v in demos.obs.items()},
        masks=np.zeros((3, demos.masks.shape[1]), dtype=bool),
        actions=np.array([repair, node, node]), teacher_actions=np.array([repair, node, node]),
        valid=np.ones(3, dtype=bool), returns=np.zeros(3, dtype=np.float32),
        episode=np.zeros(3, dtype=np.int64), agent=np.zeros(3, dtype=np.int64))
    one.masks[:, [node, repair]] = True
    model = _model(pool, env_kwargs)
    behaviour_clone(model, one, epochs=60, batch_size=3, lr=1e-2, fit_value=False,
                    repair_weight=8.0, repair_rows=repair_rows, seed=0)
    obs = {k: th.as_tensor(v[:1]) for k, v in one.obs.items()}
    with th.no_grad():
        probs = model.policy.get_distribution(obs, action_masks=one.masks[:1]).distribution.probs
    chosen = int(probs.argmax())
    assert chosen == (repair if expected == "repair" else node)
    share = 8 / 10 if repair_rows == "label" else 8 / 24   # the weighted likelihood's optimum
    assert float(probs[0, repair]) == pytest.approx(share, abs=0.05)


def test_behaviour_cloning_serves_the_plan_graph_policy(setting, demos):
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.tasks import suite_layout
    from training.train import make_env, policy_spec

    policy, kwargs = policy_spec(TrainConfig(policy="graph"), suite_layout())
    pool, env_kwargs = setting
    model = MaskablePPO(policy, DummyVecEnv([lambda: make_env(pool, env_kwargs, 0)]), seed=0,
                        policy_kwargs=kwargs, **SMALL_PPO)
    history = behaviour_clone(model, demos, epochs=4, batch_size=64, lr=1e-3, seed=0)
    assert all(math.isfinite(r["loss"]) for r in history)
    assert history[-1]["policy_loss"] < history[0]["policy_loss"]
    assert history[-1]["accuracy"] > 0.8


def test_dagger_labels_the_learners_states(setting, demos):
    pool, env_kwargs = setting
    model = _model(pool, env_kwargs)
    behaviour_clone(model, demos, epochs=2, batch_size=64)
    more = collect_demonstrations(pool[:1], env_kwargs, seeds=(3,), learner=model, seed=1)
    assert more.stats["dagger"] and more.stats["invalid_executed"] == 0 and len(more) > 0
    assert more.valid.all()


@pytest.mark.parametrize("joint_labels", ["sequential", "instant"])
def test_multi_agent_demonstrations_give_each_agent_its_nodes(setting, joint_labels):
    from planexec_env.envs.parallel import DispatchParallelEnv

    pool, env_kwargs = setting
    demos = collect_demonstrations(pool[:1], env_kwargs, seeds=(0,), multi_agent=True,
                                   joint_labels=joint_labels)
    penv = DispatchParallelEnv(pool[:1], **env_kwargs)
    agents = len(penv.possible_agents)
    space = penv.observation_space(penv.possible_agents[0])["observation"]
    assert set(demos.obs) == set(space.spaces)
    assert len(demos) == agents * demos.stats["steps"] and demos.stats["invalid_executed"] == 0
    wait, repair = penv.WAIT, penv.REPAIR
    labels = demos.actions.reshape(-1, agents)
    teacher = demos.teacher_actions.reshape(-1, agents)
    owned = demos.obs["owned"].reshape(-1, agents, space["owned"].shape[0])
    clock = demos.obs["clock"].reshape(-1, agents)[:, 0]
    for step, row in enumerate(labels):
        # the teacher's step: one dispatch, by its owner, the other agents WAIT
        nodes = [(j, a) for j, a in enumerate(teacher[step]) if a < wait]
        if nodes:
            assert len(nodes) == 1 and sum(a == wait for a in teacher[step]) == agents - 1
        else:
            assert len(set(row)) == 1 and row[0] in (wait, repair)
        for j, a in enumerate(row):  # every node label is the agent's own node
            if a < wait:
                assert owned[step, j, a] == 1
                if a != teacher[step, j]:  # "instant": the teacher dispatches it later at
                    later = teacher[step + 1:, j]  # this clock time
                    assert a in later and clock[step + 1 + list(later).index(a)] == clock[step]
    if joint_labels == "sequential":
        assert demos.stats["relabelled"] == 0 and np.array_equal(labels, teacher)
    else:
        assert demos.stats["relabelled"] == int((labels != teacher).sum())
    valid = demos.masks[np.arange(len(demos)), demos.actions]
    assert np.array_equal(valid, demos.valid)


@pytest.mark.parametrize("multi_agent", [False, True])
def test_training_clones_ro_then_fine_tunes(tmp_path, multi_agent):
    counter = CountInvalid()
    config = TrainConfig(out=str(tmp_path / "bc"), timesteps=256 if multi_agent else 384,
                         pool_size=2, validation_size=1, eval_freq=10**9,
                         checkpoint_freq=10**9, max_steps=120, ppo=dict(SMALL_PPO),
                         progress=False, multi_agent=multi_agent, bc_episodes=2, bc_epochs=3,
                         bc_batch_size=64)
    model = train(config, callbacks=[counter])
    assert counter.steps >= config.timesteps and counter.invalid == 0
    params = np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])
    assert np.isfinite(params).all()
    loss = model.logger.name_to_value.get("train/loss")
    assert loss is None or math.isfinite(loss)
    with open(tmp_path / "bc" / "eval.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["timesteps"]) for r in rows][0] == 0 and len(rows) == 2
    assert all(r["invalid"] == "0" for r in rows)
    with open(tmp_path / "bc" / "bc.csv") as f:
        epochs = list(csv.DictReader(f))
    assert len(epochs) == 3 and all(math.isfinite(float(r["loss"])) for r in epochs)
    saved = json.loads((tmp_path / "bc" / "config.json").read_text())
    bc = saved["bc"]
    assert bc["episodes"] == 2 and bc["rows"] > 0 and 0 <= bc["accuracy"] <= 1
    assert bc["validation"]["success"] == float(rows[0]["success"])
    assert saved["train"]["bc_episodes"] == 2


def test_graph_policy_is_a_clear_error_when_missing(monkeypatch, tmp_path):
    import sys

    from training.train import policy_spec

    layout = {"schemas": ["a", "b"]}
    assert policy_spec(TrainConfig(), layout) == ("MultiInputPolicy", {})
    monkeypatch.setitem(sys.modules, "policies.graph_policy", None)  # import fails
    with pytest.raises(ValueError, match="graph_policy"):
        policy_spec(TrainConfig(policy="graph"), layout)


@pytest.mark.parametrize("field, value", [("policy", "cnn"), ("bc_repair_rows", "offerd"),
                                          ("vec_env", "ray"), ("repair_when", "never")])
def test_a_misspelt_train_config_choice_fails_at_construction(field, value):
    # before the demonstrations are collected, not when cloning starts
    with pytest.raises(ValueError, match=rf"TrainConfig\.{field} must be one of .*'{value}'"):
        TrainConfig(**{field: value})
