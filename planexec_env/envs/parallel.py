"""DispatchParallelEnv: one PettingZoo agent per robot over the shared adaptable plan."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple, Union, cast

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import DELIVERY_ID, DISPATCH_ID, pettingzoo_name
from .delivery import delivery_kwargs
from .dispatch import OBSERVATION_MODES, DispatchEnv, EnvSnapshot, checked_action, \
    flat_observation


@dataclass(frozen=True)
class ParallelSnapshot:
    """A :class:`DispatchParallelEnv`'s state (:meth:`DispatchParallelEnv.snapshot`): the
    DispatchEnv's snapshot, the live agents, the nodes' owners and the mask the agents were
    shown. Opaque and never changed; in memory only."""

    env: EnvSnapshot
    agents: Tuple[str, ...]
    owners: np.ndarray
    mask_at_start: Optional[np.ndarray]


class DispatchParallelEnv(ParallelEnv):
    """Multi-robot dispatch: each robot dispatches the plan nodes it owns.

    ## Description
    The same task, plan, world and executor as :class:`DispatchEnv` (all of its arguments
    are accepted), with one agent per robot of the task. A node is owned by the robot that is
    the first parameter of its action (``goto_waypoint ?r ...``, ``wait_load_at_machine ?r
    ?helper ?m``: the loading robot). Nodes whose action has no robot first parameter belong to
    nobody and cannot be dispatched here.

    ## Action Space (per agent)
    ``Discrete(max_nodes + 2)``: dispatch node ``i`` (valid if the agent owns it and the
    single-agent mask allows it), WAIT, REPAIR. Invalid or unmasked actions are no-ops with a
    penalty on that agent's reward, never exceptions.

    Joint actions are carried out in one step in a fixed order: dispatches first, by agent in
    ``possible_agents`` order; a dispatch that an earlier dispatch of the same step made
    invalid (two agents dispatching interfering nodes, or the same node) is dropped without
    penalty and counted in the agent's ``info["conflict"]``. Then, if any agent asked REPAIR,
    one repair.
    Then, if nobody dispatched or repaired and some agent asked WAIT, the world advances to its
    next event.

    ## Observation Space (per agent)
    ``{"observation": Dict, "action_mask": Box(0, 1, (max_nodes + 2,), int8)}``; the
    observation is the single-agent Dict but its ``action_mask`` (nodes, beliefs, fluents,
    clock, deadlines, and with ``max_edges > 0`` the plan graph's edges, edge_attr, owner,
    rank and alarms: the agent's own mask is beside it, not a second one nested inside) plus
    ``owned`` (max_nodes,) marking the agent's own nodes and ``agent`` (one-hot over
    ``possible_agents``). The same space object is returned on every call.

    ``observation_mode="flat"``: each agent's observation is one ``Box(float32)``,
    ``gymnasium.spaces.flatten(env.dict_observation_space, dict_obs)`` (the agent's mask as
    0.0/1.0 first, ``action_mask`` sorting before ``observation``, then the observation's
    keys in alphabetical order, each flattened in C order), so that SuperSuit's observation
    wrappers and ``pettingzoo_env_to_vec_env_v1`` apply; the mask is then in
    ``info[agent]["action_mask"]`` (SuperSuit's vector envs pass infos on, and
    :class:`~planexec_env.envs.sb3.VecActionMasks` reads it there) and :meth:`action_mask`.

    ## Info (per agent)
    :class:`DispatchEnv`'s Info (numbers only, flat, the same keys from ``reset`` on: the
    replanning causes are the four ``replan_causes_<cause>`` ints), with the agent's own
    ``invalid_action`` and ``conflict`` (int: 1 when the agent's dispatch was dropped because
    an earlier dispatch of the step made it invalid, else 0). The agent's mask is in one place
    only: in "dict" mode in the observation's ``action_mask`` and not in the info (torchrl's
    ``PettingZooWrapper(..., use_mask=True)`` takes the mask out of the observation and
    breaks on a second one in the info); in "flat" mode in ``info["action_mask"]`` (np.int8).
    :meth:`action_mask` and :meth:`action_masks` give it in both modes. With
    ``symbolic_info=True``, DispatchEnv's symbolic entries and ``conflict_action`` (the
    dropped dispatch's ground action, str, or None).

    ## Rewards
    The team reward of :class:`DispatchEnv`'s reward for the joint step, to every agent, plus
    the agent's own invalid-action penalty.

    ## Episode End
    As :class:`DispatchEnv`, for all agents at once; agents are removed from ``agents`` when the
    episode ends. ``state()`` is the flattened shared observation, for centralised critics.
    :meth:`snapshot` and :meth:`restore` keep and restore the whole state (that of
    :meth:`DispatchEnv.snapshot`, the live agents and the nodes' owners): the same joint
    actions then give the same trajectory.

    ## Arguments
    Those of :class:`DispatchEnv`; its ``owner_type`` (``"robot"`` by default) is the PDDL
    type whose objects are the agents; ``observation_mode`` ("dict" or "flat") is the
    agents' (the shared DispatchEnv observes Dicts). :attr:`dispatch_env` is the DispatchEnv
    it drives.

    ``metadata["name"]`` is ``planexec_Dispatch-v0``: the multi-agent view of
    ``planexec/Dispatch-v0``, with an underscore for the slash since PettingZoo uses the
    name as a file name (see :func:`planexec_env.envs.pettingzoo_name`).
    """

    metadata = {"render_modes": ["ansi", "rgb_array", "human"],
                "render_fps": 4, "name": pettingzoo_name(DISPATCH_ID),
                "is_parallelizable": True}

    _mask_at_start: Optional[np.ndarray] = None  # the shared mask the step's actions saw

    def __init__(self, *args, observation_mode: str = "dict", **kwargs):
        if observation_mode not in OBSERVATION_MODES:
            raise ValueError(f"observation_mode must be 'dict' or 'flat', got "
                             f"{observation_mode!r}")
        self.observation_mode = observation_mode
        # the shared env observes Dicts; the agents' observations are built from them
        self._env = DispatchEnv(*args, **kwargs)
        self.render_mode = self._env.render_mode
        names = [t.owners for t in self._env.task_summaries()]  # the tasks' owner_type objects
        if len(set(names)) == 1 and names[0]:
            self.possible_agents = list(names[0])
        else:  # tasks with other robot names: generic agent names by object order
            self.possible_agents = [f"robot_{i}" for i in range(self._env.layout.robots)]
        self.agents: List[str] = []
        n = self._env.max_nodes
        shared = self._env.layout.space().spaces  # the single-agent Dict but its mask
        inner = dict(shared)
        inner["owned"] = spaces.Box(0.0, 1.0, (n,), np.float32)
        inner["agent"] = spaces.Box(0.0, 1.0, (len(self.possible_agents),), np.float32)
        #: an agent's Dict observation (``observation_mode="dict"``'s space; in "flat" mode
        #: ``gymnasium.spaces.unflatten(env.dict_observation_space, obs)`` gives it back)
        inner_space = spaces.Dict(inner)
        self.dict_observation_space = spaces.Dict({
            "observation": inner_space, "action_mask": spaces.Box(0, 1, (n + 2,), np.int8)})
        self._obs_space: spaces.Space = self.dict_observation_space
        if observation_mode == "flat":
            self._obs_space = spaces.flatten_space(self.dict_observation_space)
        self._flat_keys = tuple(inner_space.spaces)
        self._obs_spaces = {a: self._obs_space for a in self.possible_agents}
        self._act_spaces = {a: spaces.Discrete(n + 2) for a in self.possible_agents}
        size = spaces.flatdim(spaces.Dict(shared))
        self.state_space = spaces.Box(-10.0, 10.0, (size,), np.float32)
        self.WAIT, self.REPAIR = self._env.WAIT, self._env.REPAIR

    # PettingZoo asks these to return the same object on every call
    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    @property
    def dispatch_env(self) -> DispatchEnv:
        """The single-agent :class:`DispatchEnv` whose task, plan, world and executor the
        agents share."""
        return self._env

    @property
    def executor(self):
        """The shared executor (``dispatch_env.executor``)."""
        return self._env.executor

    def timings(self) -> Dict[str, float]:
        """Wall-clock seconds of the episode so far (see :meth:`DispatchEnv.timings`)."""
        return self._env.timings()

    @property
    def failure_reason(self) -> Optional[str]:
        """Why the episode failed or was cut, None while it has not
        (:attr:`DispatchEnv.failure_reason`)."""
        return self._env.failure_reason

    @property
    def task_name(self) -> str:
        """The current episode's task (:attr:`DispatchEnv.task_name`)."""
        return self._env.task_name

    def symbolic(self):
        """The shared symbolic state (:meth:`DispatchEnv.symbolic`)."""
        return self._env.symbolic()

    def snapshot(self) -> ParallelSnapshot:
        """The episode's state (see :meth:`DispatchEnv.snapshot`): :meth:`restore` puts the
        env back in it, and the same joint actions then give the same observations, rewards,
        terminations, truncations and infos."""
        return ParallelSnapshot(self._env.snapshot(), tuple(self.agents), self._owners,
                                self._mask_at_start)

    def restore(self, snapshot: ParallelSnapshot) -> None:
        """Puts the env back in the state of ``snapshot``; the snapshot is not changed."""
        self._env.restore(snapshot.env)
        self.agents = list(snapshot.agents)
        if snapshot.owners is not self._owners:
            self._set_owners(snapshot.owners)
        self._mask_at_start = snapshot.mask_at_start

    # --- API ----------------------------------------------------------------------------

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        _, info = self._env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        self._set_owners(self._owner_vector())
        return self._observations(), {a: self._agent_info(info, a, False, None)
                                      for a in self.agents}

    def step(self, actions: Dict[str, int]):
        env = self._env
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        before = env.begin_step()
        penalties = {a: 0.0 for a in self.agents}
        conflicts: Dict[str, Optional[int]] = {a: None for a in self.agents}
        invalid = {a: False for a in self.agents}
        team = 0.0
        acted = False
        space = cast(spaces.Discrete, env.action_space)
        dispatches = [(a, checked_action(actions.get(a, self.WAIT), space))
                      for a in self.agents]
        for agent, action in dispatches:
            if action in (self.WAIT, self.REPAIR):
                continue
            if not self._owns(agent, action) or action < 0 or action >= self.WAIT:
                invalid[agent] = True
                penalties[agent] -= env.reward_config.invalid
                continue
            if not env.current_mask()[action]:
                if self._was_valid_at_start(action):
                    conflicts[agent] = action
                else:
                    invalid[agent] = True
                    penalties[agent] -= env.reward_config.invalid
                continue
            team += env.apply(action)
            acted = True
        if any(action == self.REPAIR for _, action in dispatches) and not env.terminated:
            team += env.apply(self.REPAIR)
            acted = True
            self._set_owners(self._owner_vector())
        if not acted and any(action == self.WAIT for _, action in dispatches):
            team += env.apply(self.WAIT)
        team, terminated, truncated = env.end_step(before, team)
        self._mask_at_start = None
        info = env.step_info()
        obs = self._observations()
        rewards = {a: team + penalties[a] for a in self.agents}
        terminations = {a: terminated for a in self.agents}
        truncations = {a: truncated for a in self.agents}
        infos = {a: self._agent_info(info, a, invalid[a], conflicts[a]) for a in self.agents}
        if terminated or truncated:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        obs = cast(dict, self._env.observe())  # the observation's order, not the space's
        return np.concatenate([np.asarray(v, dtype=np.float32).ravel()
                               for k, v in obs.items() if k != "action_mask"])

    def action_mask(self, agent: str) -> np.ndarray:
        """The agent's action mask in the current state (np.int8, 1 = allowed; a copy): the
        observation's ``action_mask`` in "dict" mode, ``info["action_mask"]`` in "flat"."""
        return self._agent_mask(agent, self._env.current_mask())

    def action_masks(self) -> Dict[str, np.ndarray]:
        """:meth:`action_mask` of every live agent."""
        mask = self._env.current_mask()
        return {a: self._agent_mask(a, mask) for a in self.agents}

    def render(self):
        return self._env.render()

    def close(self):
        self._env.close()

    # --- helpers ------------------------------------------------------------------------

    def _owner_vector(self) -> np.ndarray:
        task = self._env.task
        robots = task.objects_of_type(self._env.owner_type)
        owners = np.full(self._env.max_nodes, -1, dtype=np.int64)
        ex = self._env.executor
        assert ex is not None, "reset() builds the executor"
        g = ex.graph
        for n in range(1, min(g.num_nodes, self._env.max_nodes)):
            args = task.actions[int(g.actions[n])].args
            if args and args[0] in robots:
                owners[n] = robots.index(args[0])
        return owners

    def _set_owners(self, owners: np.ndarray) -> None:
        """The owner of each node, and per agent its ownership as the observation's float
        column and as an int8 mask (they change only with the plan)."""
        self._owners = owners
        self._owned = [(owners == i).astype(np.float32) for i in range(len(self.possible_agents))]
        self._owned_mask = [(owners == i).astype(np.int8)
                            for i in range(len(self.possible_agents))]

    def _agent_index(self, agent: str) -> int:
        return self.possible_agents.index(agent)

    def _owns(self, agent: str, node: int) -> bool:
        return 0 <= node < len(self._owners) and self._owners[node] == self._agent_index(agent)

    def _was_valid_at_start(self, node: int) -> bool:
        return bool(self._mask_at_start is not None and self._mask_at_start[node])

    def _agent_mask(self, agent: str, mask: np.ndarray) -> np.ndarray:
        out = mask.copy()
        out[:self.WAIT] &= self._owned_mask[self._agent_index(agent)]
        return out

    def _observations(self) -> dict:
        env = self._env
        shared = cast(dict, env.observe())  # the shared env observes Dicts
        del shared["action_mask"]  # each agent has its own, beside its observation
        mask = env.current_mask()  # cached per state and read-only: safe to keep
        self._mask_at_start = mask
        flat = self.observation_mode == "flat"
        out: Dict[str, Union[dict, np.ndarray]] = {}
        for agent in self.agents:
            i = self._agent_index(agent)
            inner = dict(shared)
            inner["owned"] = self._owned[i].copy()
            one_hot = np.zeros(len(self.possible_agents), dtype=np.float32)
            one_hot[i] = 1.0
            inner["agent"] = one_hot
            agent_mask = self._agent_mask(agent, mask)
            if flat:  # spaces.flatten of the Dict: the mask first ("action_mask" sorts first)
                out[agent] = np.concatenate([agent_mask.astype(np.float32),
                                             flat_observation(self._flat_keys, inner)])
            else:
                out[agent] = {"observation": inner, "action_mask": agent_mask}
        return out

    def _agent_info(self, info: dict, agent: str, invalid: bool,
                    conflict: Optional[int]) -> dict:
        """The agent's info: the shared one with its own ``invalid_action`` and
        ``conflict``; its mask once, beside the observation ("dict") or here ("flat")."""
        out = dict(info)
        if self.observation_mode == "flat":
            out["action_mask"] = self._agent_mask(agent, self._env.current_mask())
        else:  # torchrl's PettingZooWrapper breaks on a mask in both obs and info
            del out["action_mask"]
        out["invalid_action"] = invalid
        out["conflict"] = int(conflict is not None)
        if self._env.symbolic_info:
            graph = self._env.symbolic().graph
            out["conflict_action"] = None if conflict is None else \
                self._env.task.actions[int(graph.actions[conflict])].name
        return out


class DeliveryParallelEnv(DispatchParallelEnv):
    """``planexec/Delivery-v0`` in PettingZoo: :class:`DispatchParallelEnv` over the Robot
    Delivery domain, with :class:`~planexec_env.envs.delivery.DeliveryEnv`'s arguments
    (``suite``, ``task``, ``generator``, ``stochastic``, then DispatchEnv's).

    ``metadata["name"]`` is ``planexec_Delivery-v0``: the env's id with an underscore for
    the slash, since PettingZoo uses the name as a file name (see
    :func:`planexec_env.envs.pettingzoo_name`).
    """

    metadata = dict(DispatchParallelEnv.metadata, name=pettingzoo_name(DELIVERY_ID))

    def __init__(self, suite: Optional[str] = "paper",
                 task: Union[None, str, Sequence[str]] = None,
                 generator: Optional[dict] = None, stochastic="default", **kwargs):
        super().__init__(**delivery_kwargs(suite, task, generator, stochastic, **kwargs))


def parallel_env(**kwargs) -> DeliveryParallelEnv:
    """The parallel env; the Delivery suite by default (``make_delivery_env``'s arguments)."""
    return DeliveryParallelEnv(**kwargs)


def env(**kwargs):
    """The AEC version of ``planexec/Delivery-v0``, through PettingZoo's conversion."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(**kwargs))
