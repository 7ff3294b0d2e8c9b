"""The RL libraries beside SB3, as a new user runs them (issue #32's table): each row with
default arguments, each checking that the action mask reaches the library and is honoured
(the env's own ``info["invalid_action"]`` says no masked action was taken) and something
the library computed (steps, rewards, stored episodes).

The libraries come with the test extra (``pip install -e ".[test]"``); a test is skipped
only where its library is not installed. docs/libraries.md says which versions install under
requirements/lock.txt and which library cannot (RLlib: its gymnasium pin).
"""

from __future__ import annotations

import functools
import math
import os
import re
import shlex
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import planexec_env  # noqa: F401  (registers planexec/Delivery-v0)
from planexec_env.envs import DELIVERY_ID
from planexec_env.envs.dispatch import DispatchEnv

TASK = "delivery_00"
N_ACTIONS = 66  # delivery_00's Discrete(max_nodes + 2)


def _masked_random(rng: np.random.Generator, mask) -> int:
    return int(rng.choice(np.flatnonzero(np.asarray(mask))))


CAUSE_KEYS = {"replan_causes_action_failed", "replan_causes_temporal_violation",
              "replan_causes_precondition_false", "replan_causes_no_trigger"}


def _numeric(value) -> bool:
    """An info entry a vector env or a replay buffer can stack: a number or an array of
    numbers (not a dict: torchrl cannot make a tensor of one)."""
    return not isinstance(value, dict) and np.asarray(value).dtype.kind in "biuf"


# --- torchrl ---------------------------------------------------------------------------------

def test_torchrl_gym_env_with_the_action_mask_transform():
    pytest.importorskip("torchrl")
    import torch
    from torchrl.envs import GymEnv, TransformedEnv
    from torchrl.envs.transforms import ActionMask

    torch.manual_seed(0)
    env = TransformedEnv(GymEnv(DELIVERY_ID, task=TASK, categorical_action_encoding=True),
                         ActionMask())
    env.set_seed(0)
    td = env.rollout(50)  # random actions drawn from the masked action spec
    steps = td.batch_size[0]
    assert 1 <= steps <= 50
    if steps < 50:  # rollout stops at the end of the episode
        assert bool(td["next", "done"][-1])
    mask = td["action_mask"].bool()
    assert mask.shape == (steps, N_ACTIONS)
    assert not mask.all(), "the mask masks something (padding nodes at least)"
    assert mask.gather(-1, td["action"].unsqueeze(-1)).all(), "a masked action was taken"
    assert torch.isfinite(td["next", "reward"]).all()


def test_torchrl_pettingzoo_wrapper_with_the_mask():
    pytest.importorskip("torchrl")
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    from planexec_env.envs.parallel import parallel_env

    torch.manual_seed(0)
    env = PettingZooWrapper(parallel_env(task=TASK), use_mask=True)
    td = env.rollout(50)  # random actions drawn from each agent's masked action spec
    steps = td.batch_size[0]
    assert 1 <= steps <= 50
    if steps < 50:  # rollout stops at the end of the episode
        assert bool(td["next", "done"][-1])
    for group in env.group_map:
        mask = td[group, "action_mask"].bool()
        assert mask.shape[-1] == N_ACTIONS
        assert not mask.all(), "the mask masks something (other robots' nodes at least)"
        assert mask.gather(-1, td[group, "action"].unsqueeze(-1)).all()
        assert torch.isfinite(td["next", group, "reward"]).all()
        # the info reached torchrl as tensors, one number per key: the env saw no masked
        # action, and the mask is not a second time in the info
        info = td["next", group, "info"]
        assert CAUSE_KEYS <= set(info.keys()) and "action_mask" not in info.keys()
        assert not info["invalid_action"].any()
        causes = sum(info[key] for key in CAUSE_KEYS)
        torch.testing.assert_close(causes, info["replans"])


# --- tianshou --------------------------------------------------------------------------------

def test_tianshou_collector_on_a_dummy_vector_env():
    pytest.importorskip("tianshou")
    from tianshou.data import Batch, Collector, VectorReplayBuffer
    from tianshou.env import DummyVectorEnv
    from tianshou.policy import BasePolicy

    class FirstAllowed(BasePolicy):
        """The first action the observation's mask allows (a dispatch, else WAIT/REPAIR)."""

        def forward(self, batch, state=None, **kwargs):
            return Batch(act=np.argmax(batch.obs.action_mask, axis=1))

        def learn(self, batch, **kwargs):
            return {}

    envs = DummyVectorEnv([lambda: gym.make(DELIVERY_ID, task=TASK) for _ in range(2)])
    envs.seed([0, 1])
    buffer = VectorReplayBuffer(4000, 2)
    result = Collector(FirstAllowed(), envs, buffer).collect(n_step=2000)
    assert result["n/st"] == 2000
    assert result["n/ep"] >= 2 and np.isfinite(result["rews"]).all()
    assert len(buffer) == 2000
    stored, _ = buffer.sample(0)  # every transition
    masks = stored.obs.action_mask
    assert masks.shape == (2000, N_ACTIONS)
    assert masks[np.arange(2000), stored.act].all()
    assert not stored.info.invalid_action.any()
    assert stored.info.triggers.shape == (2000,)  # one number per step, not a list
    # the info's mask is the mask of the next observation, stored beside it
    np.testing.assert_array_equal(stored.info.action_mask, stored.obs_next.action_mask)
    envs.close()


# --- Minari ----------------------------------------------------------------------------------

def test_minari_data_collector_records_masks_and_infos(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    pytest.importorskip("jax", reason="Minari's dataset creation needs minari[create]")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))

    env = minari.DataCollector(gym.make(DELIVERY_ID, task=TASK), record_infos=True)
    rng = np.random.default_rng(0)
    seen = []
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        actions, rewards = [], []
        while True:
            action = _masked_random(rng, obs["action_mask"])
            obs, reward, terminated, truncated, info = env.step(action)
            assert not info["invalid_action"]
            actions.append(action)
            rewards.append(reward)
            if terminated or truncated:
                break
        seen.append((seed, actions, rewards))
    env.create_dataset("planexec/delivery-00/random-v0", algorithm_name="masked random",
                       author="planexec tests", author_email="-", code_permalink="-",
                       description="tests/test_libraries.py")
    env.close()

    dataset = minari.load_dataset("planexec/delivery-00/random-v0")
    assert dataset.total_episodes == 3
    assert dataset.total_steps == sum(len(a) for _, a, _ in seen)
    seeds = [m["seed"] for m in dataset.storage.get_episode_metadata(range(3))]
    assert seeds == [seed for seed, _, _ in seen]
    for episode, (seed, actions, rewards) in zip(dataset.iterate_episodes(), seen):
        np.testing.assert_array_equal(episode.actions, actions)
        np.testing.assert_allclose(episode.rewards, rewards)
        mask = episode.observations["action_mask"]
        assert mask.shape == (len(actions) + 1, N_ACTIONS)
        assert mask[np.arange(len(actions)), episode.actions].all()
        np.testing.assert_array_equal(episode.infos["action_mask"], mask)
        assert CAUSE_KEYS <= set(episode.infos)
        for key in CAUSE_KEYS:  # one int per step, reset's included
            assert episode.infos[key].shape == (len(actions) + 1,)
        assert not episode.infos["invalid_action"].any()
    assert dataset.recover_environment().spec.id == DELIVERY_ID


# --- PettingZoo ------------------------------------------------------------------------------

@pytest.mark.xfail("human" not in DispatchEnv.metadata["render_modes"], strict=True,
                   reason="render_mode='human' comes with the docs/render helper's branch; "
                          "once merged this test runs unmarked")
def test_pettingzoo_render_test():
    from pettingzoo.test import render_test

    from planexec_env.envs.parallel import env as aec_env

    render_test(functools.partial(aec_env, task=TASK))


# --- SuperSuit -------------------------------------------------------------------------------

def test_supersuit_observation_wrappers_on_the_flat_parallel_env():
    ss = pytest.importorskip("supersuit")
    from pettingzoo.test import parallel_api_test

    from planexec_env.envs.parallel import parallel_env

    base = parallel_env(task=TASK, observation_mode="flat")
    size = base.observation_space("r0").shape[0]
    env = ss.clip_reward_v0(ss.frame_stack_v1(ss.normalize_obs_v0(
        ss.dtype_v0(ss.flatten_v0(base), np.float32)), 2), -1, 1)
    assert env.observation_space("r0").shape == (2 * size,)
    rng = np.random.default_rng(0)
    observations, infos = env.reset(seed=0)
    steps = 0
    while env.agents:
        actions = {a: _masked_random(rng, infos[a]["action_mask"]) for a in env.agents}
        observations, rewards, _, _, infos = env.step(actions)
        steps += 1
        assert all(-1 <= r <= 1 for r in rewards.values())
        assert not any(i["invalid_action"] for i in infos.values())
        for agent, obs in observations.items():
            assert obs.shape == (2 * size,) and 0 <= obs.min() and obs.max() <= 1
    assert steps > 1
    parallel_api_test(ss.flatten_v0(parallel_env(task=TASK, observation_mode="flat")),
                      num_cycles=20)


def test_supersuit_shared_policy_into_maskable_ppo():
    ss = pytest.importorskip("supersuit")
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.callbacks import BaseCallback

    from planexec_env.envs.parallel import parallel_env
    from planexec_env.envs.sb3 import VecActionMasks

    class Count(BaseCallback):
        def _init_callback(self):
            self.steps = self.invalid = 0

        def _on_step(self):
            infos = self.locals["infos"]
            self.steps += len(infos)
            self.invalid += sum(bool(i["invalid_action"]) for i in infos)
            return True

    env = parallel_env(task=TASK, observation_mode="flat")
    vec = VecActionMasks(ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 2,
                                               base_class="stable_baselines3"))
    assert vec.num_envs == 6  # two copies of three robots, one policy
    model = MaskablePPO("MlpPolicy", vec, n_steps=32, batch_size=96, n_epochs=1, seed=0,
                        policy_kwargs={"net_arch": [32]})
    count = Count()
    model.learn(192, callback=count)
    assert model.num_timesteps == 192 == count.steps
    assert count.invalid == 0
    buffer = model.rollout_buffer
    actions = buffer.actions.reshape(-1).astype(int)
    masks = buffer.action_masks.reshape(len(actions), -1)
    assert masks.shape == (192, N_ACTIONS) and not masks.all()
    assert masks[np.arange(192), actions].all()
    assert np.isfinite(buffer.rewards).all()
    vec.close()


def test_vec_action_masks_seeds_and_serves_the_infos_masks():
    ss = pytest.importorskip("supersuit")
    from planexec_env.envs.parallel import parallel_env
    from planexec_env.envs.sb3 import VecActionMasks

    vec = VecActionMasks(ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(
        parallel_env(task=TASK, observation_mode="flat")), 2, base_class="stable_baselines3"))
    with pytest.raises(RuntimeError):
        vec.action_masks()
    vec.seed(3)
    first = vec.reset()
    masks = vec.action_masks()
    np.testing.assert_array_equal(masks, [i["action_mask"] for i in vec.venv.reset_infos])
    assert masks.dtype == bool and masks.shape == (6, N_ACTIONS)
    assert [m.tolist() for m in vec.env_method("action_masks", indices=[4])] == \
        [masks[4].tolist()]
    assert vec.has_attr("action_masks")
    actions = np.argmax(masks, axis=1)
    _, _, _, infos = vec.step(actions)
    assert not any(i["invalid_action"] for i in infos)
    np.testing.assert_array_equal(vec.action_masks(), [i["action_mask"] for i in infos])
    vec.seed(3)
    np.testing.assert_array_equal(vec.reset(), first)  # the seed reached the envs
    vec.close()


# --- gymnasium -------------------------------------------------------------------------------

def _vector_run(mode: str):
    envs = gym.make_vec(DELIVERY_ID, num_envs=2, vectorization_mode=mode, task=TASK)
    rng = np.random.default_rng(0)
    obs, infos = envs.reset(seed=0)
    history = []
    for _ in range(100):
        actions = np.array([_masked_random(rng, m) for m in obs["action_mask"]])
        obs, rewards, terminated, truncated, infos = envs.step(actions)
        assert not infos["invalid_action"].any()
        assert np.isfinite(rewards).all()
        history.append((actions, rewards, infos["clock"], infos["replans"]))
    envs.close()
    return history, infos


def test_gymnasium_async_vector_env_returns_numeric_infos():
    history, infos = _vector_run("async")
    for key, value in infos.items():
        assert _numeric(value), key
    assert infos["action_mask"].shape == (2, N_ACTIONS)
    assert CAUSE_KEYS <= set(infos)
    for key in CAUSE_KEYS:
        assert infos[key].shape == (2,) and infos[key].dtype.kind == "i"
    assert not any(math.isnan(v) for v in infos["clock"])
    # the same episodes as the sync vector env's, seed for seed
    sync_history, _ = _vector_run("sync")
    for (a, r, c, n), (sa, sr, sc, sn) in zip(history, sync_history):
        np.testing.assert_array_equal(a, sa)
        np.testing.assert_array_equal(r, sr)
        np.testing.assert_array_equal(c, sc)
        np.testing.assert_array_equal(n, sn)


# --- docs/libraries.md: every snippet, in order, from a folder outside the repository --------

LIBRARIES_PAGE = Path(__file__).resolve().parent.parent / "docs" / "libraries.md"
_FENCE = re.compile(r"^```(python|sh)\n(.*?)^```", re.S | re.M)


def _snippets():
    """(language, code) of each fenced python or sh block of docs/libraries.md."""
    return [(m.group(1), m.group(2)) for m in _FENCE.finditer(LIBRARIES_PAGE.read_text())]


@pytest.fixture(scope="module")
def outside_cwd(tmp_path_factory):
    """One folder outside the repository for all the page's snippets (the Minari one reads
    the dataset the command before it writes); cwd and environment put back after."""
    folder = tmp_path_factory.mktemp("libraries-page")
    assert LIBRARIES_PAGE.parent.parent not in folder.parents
    before, environ = os.getcwd(), dict(os.environ)
    os.chdir(folder)
    yield folder
    os.chdir(before)
    os.environ.clear()
    os.environ.update(environ)


def test_the_page_has_the_snippets():
    languages = [language for language, _ in _snippets()]
    assert languages.count("python") >= 10 and languages.count("sh") == 1


@pytest.mark.parametrize("index", range(len(_snippets())))
def test_libraries_page_snippet(index, outside_cwd):
    from planexec_env.cli import main

    language, code = _snippets()[index]
    needs = re.match(r"# needs: (.+)\n", code)
    for module in needs.group(1).split(",") if needs else ():
        pytest.importorskip(module.strip())
    if language == "sh":
        for line in code.strip().splitlines():
            argv = shlex.split(line)
            assert argv[0] == "planexec", line
            assert main(argv[1:] + ["--no-progress"]) == 0, line
        return
    exec(compile(code, f"{LIBRARIES_PAGE}:snippet {index}", "exec"), {"__name__": "snippet"})
