"""The RLlib adapter: the observation layout RLlib's masking modules read, and (where Ray
RLlib is installed: ``pip install 'planexec[rllib]'``) a tiny local PPO run on it."""

import numpy as np
import pytest
from gymnasium import spaces

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs.parallel import DispatchParallelEnv
from planexec_env.envs.rllib import RLlibObservations

RUNNING = [("running_example", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))]


def test_observations_are_the_flattened_dict_and_the_mask():
    inner = DispatchParallelEnv(RUNNING)
    outer = RLlibObservations(DispatchParallelEnv(RUNNING))
    a, _ = inner.reset(seed=3)
    b, _ = outer.reset(seed=3)
    for agent in inner.agents:
        space = outer.observation_space(agent)
        assert space is outer.observation_space(agent)
        assert set(space.spaces) == {"observations", "action_mask"}
        assert b[agent] in space
        flat = spaces.flatten(inner.observation_space(agent)["observation"],
                              a[agent]["observation"])
        np.testing.assert_array_equal(b[agent]["observations"], flat.astype(np.float32))
        np.testing.assert_array_equal(b[agent]["action_mask"], a[agent]["action_mask"])
        # round trip: the flat vector unflattens to the agent's Dict observation
        back = spaces.unflatten(inner.observation_space(agent)["observation"],
                                b[agent]["observations"].astype(np.float64))
        for key, value in a[agent]["observation"].items():
            np.testing.assert_allclose(back[key], value, rtol=1e-6)


def test_the_rllib_name_is_the_env_id():
    import gymnasium as gym
    import pettingzoo

    import planexec_env  # noqa: F401  (registers the ids)
    from planexec_env.envs import pettingzoo_name
    from planexec_env.envs.rllib import ENV_NAME

    assert ENV_NAME == "planexec/Delivery-v0"
    assert ENV_NAME in gym.registry and ENV_NAME in pettingzoo.parallel_registry
    outer = RLlibObservations(DispatchParallelEnv(RUNNING))
    assert outer.metadata["name"] == DispatchParallelEnv.metadata["name"] == \
        pettingzoo_name("planexec/Dispatch-v0")


def test_tiny_local_ppo_run_with_action_masking():
    pytest.importorskip("ray.rllib")
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.examples.rl_modules.classes.action_masking_rlm import (
        ActionMaskingTorchRLModule)

    from planexec_env.envs.rllib import register

    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        name = register()
        assert name == "planexec/Delivery-v0"
        config = (
            PPOConfig()
            .environment(name, env_config={"tasks": RUNNING, "max_steps": 60})
            .multi_agent(policies={"shared"},
                         policy_mapping_fn=lambda agent_id, *args, **kwargs: "shared")
            .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
                "shared": RLModuleSpec(module_class=ActionMaskingTorchRLModule,
                                       model_config={"head_fcnet_hiddens": [32],
                                                     "fcnet_hiddens": [32]})}))
            .env_runners(num_env_runners=0)
            .training(train_batch_size_per_learner=120, minibatch_size=60, num_epochs=1)
        )
        algo = config.build_algo()
        result = algo.train()
        learner = result["learners"]["shared"]
        assert np.isfinite(learner["total_loss"])
        assert result["env_runners"]["num_env_steps_sampled"] >= 120
        algo.stop()
    finally:
        ray.shutdown()
