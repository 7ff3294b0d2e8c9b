"""Learned dispatchers: MaskablePPO smoke runs (single- and multi-agent), masks respected,
save/load round trip, the shared-policy VecEnv, and a learned policy inside planexec eval."""

import math

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback

from training.evaluate import EvalConfig, run_sweep
from training.results import ResultsStore
from training.train import TrainConfig, train

SMALL_PPO = {"n_steps": 128, "batch_size": 64, "n_epochs": 2}


class CountInvalid(BaseCallback):
    """Counts the steps whose info says the chosen action was not allowed by the mask."""

    def __init__(self):
        super().__init__()
        self.invalid = self.steps = 0

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            self.steps += 1
            self.invalid += bool(info.get("invalid_action"))
        return True


def small(tmp_path, name, **kwargs):
    return TrainConfig(out=str(tmp_path / name), timesteps=kwargs.pop("timesteps", 512),
                       pool_size=2, validation_size=1, eval_freq=10**9, checkpoint_freq=10**9,
                       max_steps=120, ppo=dict(SMALL_PPO), progress=False, **kwargs)


@pytest.fixture(scope="module")
def single_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("train")
    counter = CountInvalid()
    config = small(tmp, "single")
    model = train(config, callbacks=[counter])
    return config, model, counter


def test_single_agent_smoke_run_respects_masks(single_run):
    config, model, counter = single_run
    assert counter.steps >= config.timesteps and counter.invalid == 0
    params = np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])
    assert np.isfinite(params).all()
    loss = model.logger.name_to_value.get("train/loss")
    assert loss is None or math.isfinite(loss)
    rows = open(f"{config.out}/eval.csv").read().splitlines()
    assert rows[0].startswith("timesteps,") and len(rows) == 2  # the final evaluation
    assert rows[1].split(",")[5] == "0"  # no invalid action in the evaluation either


def test_envs_in_one_process_step_together_and_respect_masks(tmp_path):
    """vec_env="dummy": both envs in this process (one batched forward pass per step)."""
    counter = CountInvalid()
    config = small(tmp_path, "dummy", timesteps=256, n_envs=2, vec_env="dummy")
    model = train(config, callbacks=[counter])
    assert model.n_envs == 2 and type(model.env.unwrapped).__name__ == "DummyVecEnv"
    assert counter.steps >= config.timesteps and counter.invalid == 0
    import torch
    assert torch.get_num_threads() == config.torch_threads == 1
    with pytest.raises(ValueError, match="vec_env"):
        train(small(tmp_path, "bad", vec_env="threads"))


def test_save_load_round_trip_gives_identical_actions(single_run):
    import policies
    from planexec_env.envs import DispatchEnv

    config, model, _ = single_run
    learned = policies.load(config.out)
    import json

    saved = json.loads(open(f"{config.out}/config.json").read())
    tasks = [(n, d, p) for n, d, p in _pool(saved["training_tasks"])]
    env = DispatchEnv(tasks, stochastic=saved["env"]["stochastic"], **learned.env_kwargs)
    learned.bind(env)
    obs, info = env.reset(seed=5)
    for _ in range(25):
        mask = env.action_masks().astype(bool)
        expected, _ = model.predict(obs, action_masks=mask, deterministic=True)
        action = learned.act(obs, info)
        assert action == int(expected) and mask[action]
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break


def _pool(names):
    from training.tasks import training_pool

    return [t for t in training_pool(2) if t[0] in set(names)]


def test_learned_policy_runs_inside_planexec_eval(single_run, tmp_path):
    config, _, _ = single_run
    name = f"learned:{config.out}"
    summary = run_sweep(EvalConfig(policies=(name, "rp"), runs=1, tasks=("delivery_00",)),
                        tmp_path / "results.sqlite", progress=False)
    assert (summary.ran, summary.errors) == (2, [])
    with ResultsStore(tmp_path / "results.sqlite") as store:
        rows = {r["policy"]: r for r in store.rows()}
    assert set(rows) == {name, "rp"}
    assert rows[name]["steps"] > 0 and rows[name]["actions_executed"] >= 0


def test_multi_agent_shared_policy_smoke_run(tmp_path, single_run):
    counter = CountInvalid()
    model = train(small(tmp_path, "multi", multi_agent=True, timesteps=384),
                  callbacks=[counter])
    assert counter.steps >= 384 and counter.invalid == 0
    assert model.get_env().num_envs == 3  # one slot per robot
    params = np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])
    assert np.isfinite(params).all()
    # planexec eval plays a multi-agent model in the parallel env, beside a single-agent
    # model with the same layout (each gets its own env)
    name = f"learned:{tmp_path / 'multi'}"
    single = f"learned:{single_run[0].out}"
    summary = run_sweep(EvalConfig(policies=(name, single), runs=1, tasks=("delivery_00",)),
                        tmp_path / "results.sqlite", progress=False)
    assert (summary.ran, summary.errors) == (2, [])
    with ResultsStore(tmp_path / "results.sqlite") as store:
        rows = {r["policy"]: r for r in store.rows()}
    assert set(rows) == {name, single} and rows[name]["steps"] > 0


def test_shared_policy_vec_env_slots_masks_and_episode_ends():
    from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
    from training.multiagent import SharedPolicyVecEnv

    venv = SharedPolicyVecEnv([("running_example", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))],
                              {"max_steps": 30}, n_envs=2, seed=0)
    assert venv.num_envs == 2 * len(venv.agents)
    obs = venv.reset()
    assert set(obs) == set(venv.observation_space.spaces)
    assert all(v.shape[0] == venv.num_envs for v in obs.values())
    ended = False
    for _ in range(40):
        masks = np.stack(venv.env_method("action_masks"))
        assert masks.shape == (venv.num_envs, venv.action_space.n) and masks.any(axis=1).all()
        actions = np.array([np.flatnonzero(m)[0] for m in masks])
        obs, rewards, dones, infos = venv.step(actions)
        if dones.any():
            ended = True
            k = int(np.flatnonzero(dones)[0])
            env = k // len(venv.agents)
            slots = range(env * len(venv.agents), (env + 1) * len(venv.agents))
            assert all(dones[s] for s in slots)  # the whole team ends together
            assert "terminal_observation" in infos[k]
    assert ended


def test_updates_on_threads_sets_threads_for_the_updates_only():
    import torch

    from training.train import updates_on_threads

    class Model:
        seen: list = []

        def train(self, *args):
            self.seen.append(torch.get_num_threads())
            if args:
                raise RuntimeError("an update that fails")

    before = torch.get_num_threads()
    model = Model()
    updates_on_threads(model, before + 1)
    model.train()
    with pytest.raises(RuntimeError):
        model.train("fail")
    assert Model.seen == [before + 1, before + 1]
    assert torch.get_num_threads() == before   # the rollouts' threads again, even after a failure
