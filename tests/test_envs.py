"""DispatchEnv: the running example end to end, the replanning triggers, a planner timeout
during REPAIR, determinism and observation sanity (the API checkers on every registered id
and observation mode are in test_api.py)."""

import importlib
import pickle
import time

import gymnasium as gym
import numpy as np
import pytest

from gymnasium.utils.env_checker import data_equivalence

import planexec_env  # noqa: F401  (registers the ids)
from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
from planexec_env.envs import make_dispatch_env
from planexec_env.sim import StochasticModel
from planexec_env.sim.model import ActionModel, DurationModel, EventModel, parse_literal


@pytest.fixture(scope="module")
def delivery_env():
    # the planners' answers are bounded by search effort; the limit is only the safety net
    # for a repair whose search plateaus (random actions reach odd states), which then fails
    # the same way in both rollouts
    env = gym.make("planexec/Delivery-v0", plan_time_limit=15.0)
    yield env
    env.close()


def running_env(model=None, **kwargs):
    return make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model,
                             **kwargs)


def first_valid_policy(env):
    m = env.action_masks()
    nodes = np.flatnonzero(m[:env.WAIT])
    return int(nodes[0]) if len(nodes) else env.WAIT


def test_running_example_without_noise_follows_the_plan():
    env = running_env()
    obs, info = env.reset(seed=0)
    plan = env.executor.plan
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(first_valid_policy(env))
        done = terminated or truncated
    assert info["success"] and terminated and not truncated
    assert info["replans"] == 0 and info["failures"] == 0
    assert info["actions_executed"] == len(plan)
    # nominal durations; dispatching as soon as the adaptable POP allows saves only the
    # epsilons the plan put between causally linked happenings
    assert plan.makespan - 0.001 * len(plan) <= info["gat"] <= plan.makespan + 1e-9


def machine_turns_on_model():
    event = EventModel("on", parse_literal("(machine_on ?m)"), rate=50.0)
    return StochasticModel(events=[event], source="test")


def test_machine_switched_on_by_an_event_allows_load_before_switch_on():
    env = running_env(machine_turns_on_model())
    env.reset(seed=0)
    ex = env.executor
    switch = [n for n in range(1, ex.graph.num_nodes)
              if ex.graph.node_name(n).startswith("(switch_machine_on")][0]
    load = [n for n in range(1, ex.graph.num_nodes)
            if ex.graph.node_name(n).startswith("(wait_load_at_machine")][0]
    seen = False
    for _ in range(200):
        m = env.action_masks()
        if m[load] and ex.status[switch] == 0:
            seen = True
            assert not m[switch]  # its condition (not (machine_on m0)) is believed false
            assert "precondition_false" in env.trigger_names
            break
        nodes = [n for n in np.flatnonzero(m[:env.WAIT]) if n != load]
        env.step(int(nodes[0]) if nodes else env.WAIT)
    assert seen
    obs, reward, terminated, truncated, info = env.step(load)
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(first_valid_policy(env))
    assert info["success"] and info["replans"] == 0
    assert ex.status[switch] == 0  # skipped: the goal was reached without it


def test_action_failure_trigger():
    model = StochasticModel(actions={"goto_waypoint": ActionModel(1.0, DurationModel())},
                            source="test")
    env = running_env(model)
    env.reset(seed=0)
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(first_valid_policy(env))
        if "action_failed" in env.trigger_names:
            break
    assert "action_failed" in env.trigger_names and info["failures"] >= 1
    assert reward < 0
    # a failed move leaves the robot where it was
    world = env.executor.world
    assert world.props >> env.task.prop_index["(robot_at r1 wp0)"] & 1


def test_a_failed_action_returns_to_pending_and_may_be_retried():
    model = StochasticModel(actions={"goto_waypoint": ActionModel(1.0, DurationModel())},
                            source="test")
    env = running_env(model)
    env.reset(seed=0)
    ex = env.executor
    node = int(np.flatnonzero(env.action_masks()[:env.WAIT])[0])
    assert env.task.actions[int(ex.graph.actions[node])].schema == "goto_waypoint"
    obs, reward, terminated, truncated, info = env.step(node)
    while "action_failed" not in env.trigger_names:
        obs, reward, terminated, truncated, info = env.step(env.WAIT)
    end = int(ex.graph.partner[node])
    assert ex.status[node] == ex.status[end] == 0 and node not in ex.executed
    assert ex.failed_attempts[node] == 1
    assert env.action_masks()[node] == 1  # its conditions hold again: it may be retried
    assert obs["nodes"][node, 7] == 1.0  # the "failed before" feature
    env.step(node)
    assert ex.metrics.actions_executed == 2 and ex.status[node] == 1


def slow_model(factor):
    return StochasticModel(defaults=ActionModel(0.0, DurationModel("uniform", factor,
                                                                   factor)), source="test")


def test_temporal_violation_trigger(deadline_example):
    env = make_dispatch_env(str(DOMAIN_FILE), deadline_example(100),
                            stochastic=slow_model(2.0))
    env.reset(seed=0)
    triggered = False
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(first_valid_policy(env))
        if "temporal_violation" in env.trigger_names:
            triggered = True
            break
        if terminated or truncated:
            break
    assert triggered  # at double duration the unload cannot end before the deadline


def test_repair_timeout_ends_the_episode_with_a_reason(deadline_example):
    from planexec_env.sim import ReplanRepairer

    env = make_dispatch_env(str(DOMAIN_FILE), deadline_example(100),
                            stochastic=slow_model(2.0),
                            repairer=ReplanRepairer("kairos", time_limit=1.0))
    env.reset(seed=0)
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(first_valid_policy(env))
        if "temporal_violation" in env.trigger_names:
            break
    began = time.perf_counter()
    obs, reward, terminated, truncated, info = env.step(env.REPAIR)
    assert time.perf_counter() - began < 1.0 + 2.0 + 60  # limit + grace + finishing actions
    assert terminated and not info["success"]
    assert env.failure_reason.startswith("repair failed")
    assert env.action_masks()[:env.WAIT].sum() == 0


def test_invalid_action_is_a_penalised_no_op():
    env = running_env()
    env.reset(seed=0)
    m = env.action_masks()
    invalid = int(np.flatnonzero(m == 0)[0])
    before = env.executor.status.copy()
    obs, reward, terminated, truncated, info = env.step(invalid)
    assert info["invalid_action"] and reward < 0
    assert (env.executor.status == before).all()


def rollout(env, seed, steps=60):
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    trace = [info["clock"]]
    for _ in range(steps):
        m = env.action_masks()
        # WAIT is offered exactly when there is something to wait for
        assert m.any() and m[env.WAIT] == (env.executor.next_decision_time() < float("inf"))
        for key, value in obs.items():
            assert np.isfinite(value).all()
            assert value.dtype == (np.int8 if key == "action_mask" else np.float32)
        valid = np.flatnonzero(m[:env.REPAIR])  # WAIT is masked when nothing is ahead
        a = int(rng.choice(valid)) if len(valid) else env.REPAIR
        if info["triggers"]:
            a = env.REPAIR
        obs, reward, terminated, truncated, info = env.step(a)
        trace.append((a, round(reward, 9), info["clock"], info["replans"]))
        if terminated or truncated:
            break
    return trace


def test_same_seed_same_episode(delivery_env):
    env = delivery_env.unwrapped
    for seed in range(12):
        assert rollout(env, seed) == rollout(env, seed)


def test_render_modes():
    env = running_env(render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert "running_example" in text and "(goto_waypoint" in text
    env = running_env(render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
    assert image.std() > 0


def task_drawn(env, seed):
    """The task a reset with ``seed`` draws."""
    env.reset(seed=seed)
    return env.task_name


def test_generator_mode_draws_new_problems_from_np_random():
    env = gym.make("planexec/Delivery-v0", generator={"machines": 3, "locations": 4,
                                                      "orders": 2}, max_nodes=128).unwrapped
    names = {task_drawn(env, seed) for seed in (3, 4)}
    assert len(names) == 2
    assert task_drawn(env, 3) == task_drawn(env, 3)


def test_suite_task_by_name():
    env = gym.make("planexec/Delivery-v0", task="delivery_05", symbolic_info=True).unwrapped
    assert env.reset(seed=0)[1]["task"] == env.task_name == "delivery_05"
    with pytest.raises(ValueError, match="unknown task"):
        env.reset(options={"task": "nope"})


def test_repaired_plan_larger_than_max_nodes_ends_the_episode():
    from planexec_env.planning import PlanStep, TimeTriggeredPlan
    from planexec_env.sim import RepairResult

    class Padding:
        """Returns the current plan with extra localise steps: more nodes than max_nodes."""
        name, needs_idle = "padding", True

        def repair(self, request):
            extra = tuple(PlanStep(200.0 + 6 * i, "localise", ("r0", "wp1"), 5.0)
                          for i in range(10))
            return RepairResult(TimeTriggeredPlan(request.plan.steps + extra))

    nodes_before = 1 + 2 * 9  # the running example's plan: 9 durative steps
    env = running_env(repairer=Padding(), max_nodes=nodes_before + 5)
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.REPAIR)
    assert terminated and "max_nodes" in env.failure_reason
    assert env.observation_space.contains(obs)


def test_repair_when_needed_masks_repair_until_a_trigger():
    model = StochasticModel(actions={"goto_waypoint": ActionModel(1.0, DurationModel())},
                            source="test")
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model,
                            repair_when="needed", symbolic_info=False)
    obs, info = env.reset(seed=0)
    assert "symbolic" not in info
    mask = env.action_masks()
    # at t=0 nothing runs and nothing is ahead: WAIT would only end the episode, so it is out
    assert mask[env.REPAIR] == 0 and mask[env.WAIT] == 0 and mask[:env.WAIT].any()
    obs, reward, _, _, info = env.step(env.REPAIR)  # not allowed: a penalised no-op
    assert info["invalid_action"] and info["replans"] == 0 and reward < 0
    node = int(np.flatnonzero(env.action_masks()[:env.WAIT])[0])
    obs, _, _, _, info = env.step(node)
    while "action_failed" not in env.trigger_names:
        obs, _, _, _, info = env.step(env.WAIT)
    assert env.action_masks()[env.REPAIR] == 1  # a trigger since the last dispatch
    env.step(node)  # dispatching again: the trigger is no longer recent
    assert env.action_masks()[env.REPAIR] == 0
    with pytest.raises(ValueError, match="repair_when"):
        make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), repair_when="sometimes")


def test_repair_when_needed_is_not_offered_again_in_the_state_a_repair_left():
    """The repairer is deterministic: a second REPAIR in the state the first one left would
    install the same plan (a learner that picks it loops until the step limit). With
    ``repair_when="needed"`` it is masked there, unless nothing else is valid."""
    model = StochasticModel(defaults=ActionModel(0.5, DurationModel()), source="test")
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=model,
                            repair_when="needed", symbolic_info=False)
    repairs = 0
    for seed in range(10):
        env.reset(seed=seed)
        for _ in range(200):
            mask = env.action_masks()
            action = env.REPAIR if mask[env.REPAIR] else (
                int(np.flatnonzero(mask)[0]))
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
            if action == env.REPAIR:
                repairs += 1
                after = env.action_masks()
                others = np.count_nonzero(after[:env.REPAIR])
                assert after[env.REPAIR] == (0 if others else 1)
    assert repairs >= 5   # the check ran


@pytest.mark.parametrize("repair_when", ["needed", "always"])
def test_repair_when_needed_offers_only_repair_once_the_plan_broke_and_nothing_runs(repair_when):
    """A broken temporal network (an executed time violated a constraint) starts no node again;
    once nothing runs either, WAIT could only let exogenous events pass until the time limit,
    so ``repair_when="needed"`` offers REPAIR alone. The break is made by hand: an impossible
    constraint (lb > ub) at t=0 of a Delivery task, where the machines' exogenous events make
    WAIT valid. ``"always"`` keeps WAIT (the scripted baselines' env is unchanged)."""
    from planexec_env.envs import make_delivery_env

    env = make_delivery_env("paper", task="delivery_00", repair_when=repair_when,
                            symbolic_info=False)
    env.reset(seed=0)
    ex = env.executor
    assert not ex.world.running and env.action_masks()[env.WAIT] == 1
    assert not ex.stn.add_constraint(0, 1, 10.0, 5.0)
    ex._version += 1  # what the executor does after any change (the envs' caches)
    mask = env.action_masks()
    assert not mask[:env.WAIT].any() and mask[env.REPAIR] == 1
    assert mask[env.WAIT] == (0 if repair_when == "needed" else 1)
    _, _, _, _, info = env.step(env.REPAIR)
    assert not info["invalid_action"] and info["replans"] == 1
    assert env.executor.stn.consistent


def test_wait_is_masked_when_it_could_only_end_the_episode():
    """At t=0 with nothing executing and no event or start time ahead, WAIT is not offered
    (it would end a solvable episode as a dead end); once an action runs, it is."""
    env = make_dispatch_env(str(DOMAIN_FILE), str(RUNNING_EXAMPLE), stochastic=None)
    env.reset(seed=0)
    mask = env.action_masks()
    assert mask[env.WAIT] == 0 and mask[:env.WAIT].any()
    assert env.executor.next_decision_time() == float("inf")
    _, _, terminated, _, info = env.step(env.WAIT)  # masked: a penalised no-op, not the end
    assert info["invalid_action"] and not terminated
    env.step(int(np.flatnonzero(env.action_masks()[:env.WAIT])[0]))
    assert env.executor.world.running and env.action_masks()[env.WAIT] == 1


def test_rendering_degrades_gracefully_on_a_domain_without_waypoints():
    """The doors domain (planexec_env/domains/doors) has rooms and doors, no waypoints or
    machines: both render modes still draw (the map panel without a layout)."""
    from planexec_env.domains import doors
    from planexec_env.envs.dispatch import DispatchEnv

    data = doors.HERE
    for mode in ("ansi", "rgb_array"):
        env = DispatchEnv([("doors", str(data / "domain.pddl"), str(data / "problem.pddl"))],
                          stochastic=None, render_mode=mode)
        env.reset(seed=0)
        frame = env.render()
        if mode == "ansi":
            assert "hold-door" in frame
        else:
            assert frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0


def test_gym_make_keeps_the_passive_env_checker():
    from gymnasium.wrappers import PassiveEnvChecker

    env = gym.make("planexec/Dispatch-v0", domain=str(DOMAIN_FILE), problem=str(RUNNING_EXAMPLE),
                   stochastic=None)
    wrappers = []
    while hasattr(env, "env"):
        wrappers.append(type(env))
        env = env.env
    assert PassiveEnvChecker in wrappers


def _wrapper_types(env):
    wrappers = []
    while hasattr(env, "env"):
        wrappers.append(type(env))
        env = env.env
    return wrappers


def test_ids_register_classes_and_keep_the_passive_env_checker():
    from gymnasium.wrappers import PassiveEnvChecker

    from planexec_env.envs import DeliveryEnv, PDDLDispatchEnv

    env = gym.make("planexec/Delivery-v0", task="delivery_00")
    assert isinstance(env.spec.entry_point, str)
    module, _, name = env.spec.entry_point.partition(":")
    cls = getattr(importlib.import_module(module), name)
    assert isinstance(cls, type) and cls is DeliveryEnv and type(env.unwrapped) is DeliveryEnv
    assert env.spec.id == "planexec/Delivery-v0" and env.spec.kwargs == {"task": "delivery_00"}
    assert PassiveEnvChecker in _wrapper_types(env)
    obs, info = env.reset(seed=0)  # the passive checker checks the first reset and step
    assert env.unwrapped.task_name == "delivery_00" and "task" not in info
    env.step(first_valid_policy(env.unwrapped))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.spec == env.spec and type(clone.unwrapped) is DeliveryEnv
    assert gym.spec("planexec/Dispatch-v0").entry_point == \
        "planexec_env.envs.dispatch:PDDLDispatchEnv"
    assert type(running_env()) is PDDLDispatchEnv  # the functional API builds the classes


def test_step_is_composed_of_the_public_step_api():
    """step() = begin_step, apply, end_step, observe, step_info: the same transition."""
    a, b = running_env(), running_env()
    a.reset(seed=4)
    b.reset(seed=4)
    assert [t.name for t in a.loaded_tasks()] == ["running_example"]
    while True:
        action = first_valid_policy(a)
        obs, reward, terminated, truncated, info = a.step(action)
        before = b.begin_step()
        assert not b.current_mask().flags.writeable
        r2, t2, tr2 = b.end_step(before, b.apply(action))
        assert (reward, terminated, truncated) == (r2, t2, tr2) and b.terminated == t2
        assert data_equivalence(info, b.step_info(), exact=True)
        for key, value in obs.items():
            np.testing.assert_array_equal(value, b.observe()[key])
        if terminated or truncated:
            break
    assert info["success"]


@pytest.mark.parametrize("action", [10 ** 6, -1, 2.5, "3", None, True])
def test_an_action_outside_the_action_space_is_a_clear_error(action):
    """As Gymnasium's own envs do; a masked action inside the space stays a penalised no-op."""
    env = running_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in the action space Discrete"):
        env.step(action)
    valid = np.flatnonzero(env.action_masks())[0]  # an np.int64: numpy integers are actions
    obs, reward, terminated, truncated, info = env.step(valid)
    assert not info["invalid_action"]


@pytest.mark.parametrize("action", [10 ** 6, -1, 2.5, None])
def test_the_parallel_env_refuses_an_action_outside_the_space(action):
    from planexec_env.envs.parallel import DispatchParallelEnv

    env = DispatchParallelEnv([("running", str(DOMAIN_FILE), str(RUNNING_EXAMPLE))],
                              stochastic=None)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in the action space"):
        env.step({agent: action for agent in env.agents})
