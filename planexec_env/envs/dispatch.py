"""DispatchEnv: execute a temporal plan in a stochastic world, one plan node at a time."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import (Any, Callable, Dict, Iterable, List, Optional, Sequence, Set, Tuple,
                    Union, cast)

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..planning import PlanCache, PlannerResult, cached_plan, plan_task
from ..planning.reference import shipped_plan
from ..plans.time_triggered import TimeTriggeredPlan
from ..sim import EXECUTING, Executor, GroundModel, ReplanRepairer, StochasticModel
from ..sim.executor import ExecutorSnapshot
from ..task import Task, load_task, sexpr
from ..task.model import bitset
from ..task.reachability import goal_loss
from .observation import ObservationLayout, build_observation
from .summary import TaskSummary

#: DispatchEnv's ``repair_when`` settings (see its Action Space)
REPAIR_WHEN = ("always", "needed")
#: DispatchEnv's ``observation_mode`` settings (see its Observation Space)
OBSERVATION_MODES = ("dict", "flat")
#: the replanning causes counted by ``ExecutorMetrics.replan_causes`` (see DispatchEnv's Info)
REPLAN_CAUSES = ("action_failed", "temporal_violation", "precondition_false", "no_trigger")
#: the info's int key of each replanning cause: ``info["replan_causes_" + cause]``, always all
REPLAN_CAUSE_KEYS = tuple(f"replan_causes_{cause}" for cause in REPLAN_CAUSES)
#: the goal achievement time ``info["gat"]`` shows until the goal is reached
GAT_UNREACHED = math.inf

@dataclass
class RewardConfig:
    """Reward terms (all configurable): ``goal`` per goal fact newly achieved, ``success``
    on reaching the goal, ``time`` per time unit elapsed, ``replan`` per REPAIR, ``failure``
    per action failure, ``invalid`` per invalid action, ``dead_end`` when the episode ends
    without the goal, ``deadline`` per deadline that passes while the goal does not hold.

    A deadline is a TIL of the task that deletes a fact (it closes a window, as
    ``(at 120 (not (delivery_destination wp1)))`` does); it passes in a step when its time is
    in the step's ``(clock before, clock after]``, and is charged if the goal does not hold
    at the end of that step. ``deadline`` is 0 by default (no charge)."""

    goal: float = 1.0
    success: float = 10.0
    time: float = 0.01
    replan: float = 1.0
    failure: float = 0.5
    invalid: float = 0.1
    dead_end: float = 10.0
    deadline: float = 0.0


TaskSource = Tuple[str, str, str]  # (name, domain file, problem file)


class SymbolicView:
    """The symbolic state for scripted policies: :meth:`DispatchEnv.symbolic`, and
    ``info["symbolic"]`` with ``symbolic_info=True``.

    Attributes: ``executor``, ``graph`` (the current PlanGraph), ``belief``, ``world``,
    ``clock``, ``executing`` (running nodes), ``task``. Two views are equal when the
    executions they show are (clock, node statuses, beliefs, true state), which keeps the
    env's ``info`` comparable in determinism checks.
    """

    __slots__ = ("executor", "graph", "belief", "world", "task", "clock", "_status", "_key")

    def __init__(self, executor: Executor):
        self.executor = executor
        self.graph = executor.graph
        self.belief = executor.belief
        self.world = executor.world
        self.task = executor.task
        self.clock = executor.now
        self._status = executor.status.tobytes()
        self._key = (self.clock, executor.offset, self._status, executor.belief.rho.tobytes(),
                     executor.world.props, executor.world.values.tobytes())

    @property
    def executing(self) -> List[int]:
        """The plan nodes executing when the view was taken."""
        return [i for i, s in enumerate(self._status) if s == EXECUTING and i]

    def __eq__(self, other) -> bool:
        return isinstance(other, SymbolicView) and self._key == other._key

    def __hash__(self) -> int:
        return hash(self._key)


class DispatchEnv(gym.Env):
    """Dispatch the nodes of an adaptable partially-ordered plan in a stochastic world.

    ## Description
    On reset a task is drawn (with ``self.np_random``) from ``tasks`` or made by
    ``generator``, planned with real PDDL2.1 planners (LPG-td and Kairos, effort-bounded;
    cached), and turned into a plan graph (paper 000). Each step the agent dispatches one plan
    node, waits for the world, or asks for a repair. The world (``planexec_env.sim``) has
    action failures, noisy durations, exogenous events and TIL deadlines, from the domain's
    stochastic model.

    ## Action Space
    ``Discrete(max_nodes + 2)``: ``i < max_nodes`` dispatches plan node ``i`` (the start of a
    durative action or an instantaneous action; ends happen in the world), ``max_nodes`` is
    WAIT (advance to the next world event or the next time a node may start), ``max_nodes + 1``
    is REPAIR (call the repairer from the current state: by default, let executing actions
    finish and replan). :meth:`action_masks` (np.int8) marks the nodes of the adaptable POP
    that may start now: pending, their interference and duration predecessors done,
    temporally consistent if started now, their conditions' joint belief above ``threshold``,
    and their action not already executing, and not mutex with a happening of this very
    instant (PDDL2.1 needs mutex happenings ``epsilon`` apart: such a node becomes startable
    ``epsilon`` later). WAIT is valid unless there is nothing to wait for: nothing
    executing and no event, deadline or start time ahead (WAIT would only end the episode);
    REPAIR is valid unless
    ``repair_when="needed"`` (for learning: the planner is called far less often), which
    allows it only when a replanning trigger was raised since the last dispatch, or when
    nothing can be dispatched and nothing is executing, and never in the very state a REPAIR
    left (the repairer is deterministic: it would give the same plan again) unless nothing
    else is valid; and, when nothing is executing and an executed time has broken the plan's
    temporal network (no node of a broken plan starts again), offers REPAIR and not WAIT,
    which could only let the clock run to the time limit. A masked action is a no-op with a
    penalty and ``info["invalid_action"] = True``; a value outside the action space (``-1``,
    ``max_nodes + 2``, ``2.5``, ``"3"``, ``None``) raises ValueError, as Gymnasium's envs do.

    ## Observation Space
    A Dict of fixed-size float32 Boxes, padded to ``max_nodes``/``max_props``/...:

    - ``nodes`` (max_nodes, F): per plan node: present; kind one-hot (start, end, instant);
      status one-hot (pending, executing, done); whether its action failed before (a failed
      action's nodes return to pending and may be retried); action schema one-hot; owner robot
      one-hot (the action's first parameter, by object order); joint belief of its conditions
      (pending starts only); earliest and latest start minus now, divided by ``time_scale``,
      squashed by tanh; nominal duration / ``time_scale``; the action mask.
    - ``beliefs`` (max_props,): rho(p) per proposition of the task (0 padding).
    - ``fluents`` (max_fluents,): numeric fluent values / ``value_scale``, clipped to [-10, 10].
    - ``clock`` (1,): time / ``time_scale``, clipped to 10.
    - ``deadlines`` (max_deadlines,): time to each TIL / ``time_scale``, clipped to
      [-1, 10] (-1 for padding and for TILs passed longer than ``time_scale`` ago).

    With ``max_edges > 0`` (the default), five more keys give the current plan graph
    (:class:`~planexec_env.plans.graph.PlanGraph`, causal edges included; the first three
    change only when a repair installs a new plan) and what a graph policy cannot read from
    it:

    - ``edges`` (max_edges, 2): source and target node index of each edge, in the graph's
      order; padding rows are (0, 0). A plan with more than ``max_edges`` edges keeps its
      duration and interference edges first, then causal edges, cut at ``max_edges``.
    - ``edge_attr`` (max_edges, 7): present; label one-hot (causal, interference,
      duration); tanh(lb / ``time_scale``); tanh(ub / ``time_scale``) (1 for an infinite
      bound); whether ub is finite. Padding rows are 0.
    - ``owner`` (max_nodes,): the owner index of each node (the ``robots`` order of the
      owner one-hot), -1 for none and padding.
    - ``rank`` (max_nodes,): ``1 / (1 + k)`` for the node k-th by expected time among the
      nodes not done (expected times from now, starts before ends at equal times, then the
      plan's schedule: the order RO breaks ties in), 0 for done nodes and padding.
    - ``alarms`` (3,): the plan's temporal network is inconsistent; a replanning trigger was
      raised since the plan began; one was raised since the last dispatch.

    With ``max_edges=0`` these keys are left out. Last, as PettingZoo's envs do:

    - ``action_mask`` (max_nodes + 2,): ``Box(0, 1, int8)``, the action mask
      (:meth:`action_masks`; also ``info["action_mask"]``, as Gymnasium's Taxi gives it).

    A policy that reads keys by name ignores the ones it does not know (the shipped learned
    models were trained before ``action_mask`` was added: they drop it).

    ``observation_mode="flat"`` makes the observation one ``Box(float32)`` instead:
    ``gymnasium.spaces.flatten(env.dict_observation_space, dict_obs)``, the Dict's entries
    each flattened in C order and concatenated in the Dict's key order, which is
    alphabetical (``action_mask``, ``alarms``, ``beliefs``, ``clock``, ``deadlines``,
    ``edge_attr``, ``edges``, ``fluents``, ``nodes``, ``owner``, ``rank``; the mask as 0.0/1.0);
    ``gymnasium.spaces.unflatten(env.dict_observation_space, obs)`` gives the Dict back. The
    mask stays in ``info["action_mask"]`` and :meth:`action_masks`. The observation space is
    one object, the same on every access.

    ## Rewards
    See :class:`RewardConfig`: + per goal fact achieved, + on success, - per time unit,
    - per replan, - per action failure, - per invalid action, - at a dead end, - per
    deadline (a TIL deleting a fact) passing while the goal does not hold (0 by default).

    ## Episode End
    ``terminated`` when the goal holds and no action is executing (success), or at a dead end:
    the repairer finds no plan (planner effort bound reached at the ladder's last level,
    planner timeout, unsolvable, crash: the reason is :attr:`failure_reason`, and
    ``info["planner_limited"]`` is 1 unless a proof or a crash ended it; when nothing can be
    dispatched and nothing is ahead, REPAIR is the only action offered), or the goal is lost:
    in a step in which a deadline (a TIL deleting a fact) passed, or an executing action ended
    or failed after one had passed, while the goal does not hold, :meth:`goal_lost` proves
    from the world's true state (temporal relaxed reachability, optimistic about executing
    actions and exogenous events, so sound) that no plan reaches the goal; :attr:`failure_reason`
    is then ``"goal lost: <goal facts> can no longer be reached: the deadline at <t> passed
    (<the proof>)"`` and the ``dead_end`` reward applies, whether or not the policy ever asks
    for a REPAIR. The check costs about 10 ms as a deadline passes (the proof's strong tests)
    and 1 ms after an action ends (the relaxed schedule alone) on the suite's three-robot
    tasks; it never runs on a task without deadlines or before the first one. ``truncated`` after
    ``max_steps`` steps or when the clock passes ``time_limit``.

    ## Info
    Numbers only, flat (no dicts), with the same keys and types at ``reset`` and at every
    step (vector envs, torchrl, tianshou and Minari stack infos and pickle them between
    processes):

    - ``action_mask`` (np.int8 array, max_nodes + 2): the action mask, :meth:`action_masks`;
    - ``triggers`` (int): how many distinct replanning triggers (``action_failed``,
      ``precondition_false``, ``temporal_violation``) were raised since the plan was
      installed (:attr:`trigger_names` names them);
    - ``invalid_action`` (bool): the step's action was masked (a penalised no-op);
    - ``replans``, ``actions_executed``, ``failures`` (int): REPAIRs, actions started,
      action failures of the episode;
    - ``success`` (bool): the goal holds and nothing executes;
    - ``gat`` (float): the goal achievement time, ``inf`` until the goal is reached (a
      number that equals itself, so that seed checks may compare whole infos);
    - ``replan_causes_action_failed``, ``replan_causes_temporal_violation``,
      ``replan_causes_precondition_false``, ``replan_causes_no_trigger`` (int, always all
      four, :data:`REPLAN_CAUSE_KEYS`; flat keys, not a dict, so that torchrl and Minari
      stack them): replans by the strongest trigger raised since the last dispatch
      (``no_trigger``: a dispatcher that found no way to go on); they sum to ``replans``;
    - ``clock_limited`` (int): calls that ended on a wall-clock safety net (planner calls,
      dispatcher decisions); while it is 0 the episode is a function of the code, task,
      model, seed and settings alone;
    - ``repair_effort_level`` (int): the highest level of the repair planner's effort ladder
      a REPAIR of the episode needed, 0 for the cheap first level or no planner call (a
      REPAIR whose bounded portfolio finds no plan and proves nothing is retried with bounds
      4 and 16 times larger before it fails, docs/planners.md);
    - ``planner_limited`` (int): 1 when the episode ended on a REPAIR whose planner stopped
      on a bound, its last effort level's or the clock's, rather than on a proof that no
      plan exists (:attr:`failure_reason` then says "planner effort bound reached at level
      K" or "planner timeout"); else 0;
    - ``clock`` (float): the world's time.

    With ``symbolic_info=True`` (for scripted code and debugging; vectorised envs pickle
    every info, and the view holds the whole executor) four entries are added:
    ``symbolic`` (:meth:`symbolic`: a :class:`SymbolicView`), ``task`` (str,
    :attr:`task_name`), ``failure_reason`` (str or None, :attr:`failure_reason`) and
    ``trigger_names`` (the sorted list of the triggers ``triggers`` counts,
    :attr:`trigger_names`). Scripted policies need none of them: they read the env
    (``env.unwrapped.executor``, :meth:`symbolic`, :attr:`failure_reason`,
    :attr:`task_name`).

    Every entry is deterministic, so seed tests may compare whole infos: wall-clock timings
    are not in ``info`` but in :meth:`timings`.

    ## Composing a step
    ``step(action)`` is ``before = begin_step()``, ``reward = apply(action)``,
    ``end_step(before, reward)``, then ``observe()`` and ``step_info()``. The multi-agent env
    (:class:`~planexec_env.envs.parallel.DispatchParallelEnv`) calls :meth:`apply` once per
    agent's action between one :meth:`begin_step` and one :meth:`end_step`, reading
    :meth:`current_mask` (cached, read-only) and :attr:`terminated` in between;
    :meth:`task_summaries` gives each task's ``owner_type`` objects (its agents) and
    :meth:`loaded_tasks` the tasks compiled so far.

    ## Snapshots and simulated futures
    :meth:`snapshot` returns the episode's state (executor, world, belief, plan, metrics,
    ``np_random``'s state, the env's episode fields) as an opaque immutable object, in memory
    only; :meth:`restore` puts the env back in it, after which the same actions give the same
    observations, rewards, infos and random draws (about 0.03 ms each on the hard tier's
    five-robot plans). :meth:`advance` is :meth:`step` without the observation and the info.
    :meth:`reseed` reseeds the world for a simulated future: the same seeds for every
    candidate action give them common random numbers (``keyed=True``: an action lasts as long
    and fails alike whenever it starts), and by default it redraws what the agent cannot know
    (the running actions' ends and failures, the facts it does not observe, the next
    exogenous event), so that a search does not read the true future. The ``rollout``
    baseline (:mod:`baselines.rollout`) is built on these.

    ## Arguments
    tasks: ``[(name, domain_file, problem_file)]`` to draw from; generator: ``seed -> (name,
    domain_file, problem_file)`` instead; stochastic: the TOML model (None: deterministic);
    planner: the repair planner ("portfolio": effort-bounded LPG-td, then Kairos);
    initial_planner: the planner of the plan an episode starts from ("best": the best of eight
    LPG-td seeds, then action elimination; computed once per task and cached); initial_plans:
    ``{problem file: plan file}``, plans to start from instead (the shipped suites' reference
    plans; each is checked once, when first used); task_summaries: ``{problem file:
    TaskSummary}``, what of a task and its initial plan sizes the spaces, recorded beforehand
    (the shipped suites' manifests hold theirs): such a task is compiled, its initial plan
    made or checked and its summary checked against them when a reset first draws it, not at
    make (the other tasks are compiled and planned at make, planning with a progress bar on
    stderr);
    plan_time_limit: the planners' wall-clock safety net in seconds (their answers are bounded
    by search effort; a call that reaches this limit is counted in ``info["clock_limited"]``);
    repairer: what REPAIR calls (default: replan with ``planner``); max_nodes, max_props,
    max_fluents, max_deadlines, robots,
    schemas: observation sizes and the schema one-hot's order (default: from the tasks; pass
    another env's ``layout_kwargs()`` so that one policy serves both); max_edges: the plan
    graph keys' rows (None: ``max(128, 2 * most edges of an initial plan)``; 0: no plan graph
    keys, the observation of earlier versions); threshold: the mask's belief
    threshold; reward: a RewardConfig; max_steps, time_limit: truncation; render_mode: "ansi",
    "rgb_array" or "human" (see :meth:`render`);
    repair_when: "always" (default) or "needed" (see Action Space); symbolic_info: add
    the SymbolicView, the task name, the failure reason and the trigger names to ``info``
    (default False: see Info); observation_mode: "dict" (default) or "flat" (one float32 Box, see
    Observation Space); dynamic: predicates to keep in the compiled task although no
    action changes them (faults injected during an episode, e.g. ``machine_broken`` in paper 001's
    experiments); owner_type: the PDDL type whose objects own actions (an action's owner is its
    first argument; the observation's owner one-hot and the multi-agent env's agents), ``robot``
    by default.
    """

    metadata = {"render_modes": ["ansi", "rgb_array", "human"], "render_fps": 4}

    _mask_key = None    # the state the cached action mask was computed in
    _window = None      # render_mode="human": its HumanWindow
    _repaired_key = None  # the executor state the last REPAIR left

    def __init__(self, tasks: Optional[Sequence[TaskSource]] = None, *,
                 generator: Optional[Callable[[int], TaskSource]] = None,
                 stochastic: Optional[Union[str, Path, StochasticModel]] = None,
                 planner: str = "portfolio", initial_planner: str = "best",
                 plan_time_limit: float = 30.0, repairer=None,
                 max_nodes: Optional[int] = None, max_props: Optional[int] = None,
                 max_fluents: Optional[int] = None, max_deadlines: Optional[int] = None,
                 robots: Optional[int] = None, schemas: Optional[Sequence[str]] = None,
                 max_edges: Optional[int] = None, threshold: float = 0.0,
                 reward: Optional[RewardConfig] = None, max_steps: int = 2000,
                 time_limit: float = 5000.0, render_mode: Optional[str] = None,
                 repair_when: str = "always", symbolic_info: bool = False,
                 dynamic: Sequence[str] = (), owner_type: str = "robot",
                 initial_plans: Optional[Dict[str, str]] = None,
                 observation_mode: str = "dict",
                 task_summaries: Optional[Dict[str, TaskSummary]] = None):
        if not tasks and generator is None:
            raise ValueError("give tasks=[(name, domain, problem), ...] or a generator")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.tasks = list(tasks or [])
        self.initial_plans = {str(k): str(v) for k, v in (initial_plans or {}).items()}
        self.dynamic = tuple(dynamic)
        self.generator = generator
        self.planner = planner
        self.initial_planner = initial_planner
        self.plan_time_limit = plan_time_limit
        self.plan_cache = PlanCache()
        self.repairer = repairer if repairer is not None else ReplanRepairer(
            planner, plan_time_limit, cache=self.plan_cache)
        if repair_when not in REPAIR_WHEN:
            raise ValueError(f"repair_when must be 'always' or 'needed', got {repair_when!r}")
        self.repair_when = repair_when
        if observation_mode not in OBSERVATION_MODES:
            raise ValueError(f"observation_mode must be 'dict' or 'flat', got "
                             f"{observation_mode!r}")
        self.observation_mode = observation_mode
        self.symbolic_info = bool(symbolic_info)
        self.threshold = threshold
        self.reward_config = reward or RewardConfig()
        self.max_steps = max_steps
        self.time_limit = time_limit
        self.render_mode = render_mode
        for name, value in (("max_nodes", max_nodes), ("max_props", max_props),
                            ("max_fluents", max_fluents), ("max_deadlines", max_deadlines),
                            ("robots", robots), ("max_steps", max_steps)):
            if value is not None and (not isinstance(value, (int, np.integer))
                                      or isinstance(value, bool) or value < 1):
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if max_edges is not None and (not isinstance(max_edges, (int, np.integer))
                                      or isinstance(max_edges, bool) or max_edges < 0):
            raise ValueError(f"max_edges must be an integer >= 0, got {max_edges!r}")
        if not (isinstance(plan_time_limit, (int, float)) and math.isfinite(plan_time_limit)
                and plan_time_limit > 0):
            raise ValueError(f"plan_time_limit must be a finite number > 0, got "
                             f"{plan_time_limit!r}")
        self._models: Dict[str, GroundModel] = {}
        self._task_cache: Dict[Tuple[str, str], Task] = {}
        self.owner_type = owner_type
        sources = [(d, p) for _, d, p in self.tasks]
        if generator is not None:
            _, domain, problem = generator(0)
            sources.append((domain, problem))
        # a task with a recorded summary is compiled (and its initial plan checked) when a
        # reset first draws it; the others now, summarised from their task and initial plan
        known = {str(k): v for k, v in (task_summaries or {}).items()}
        unique = list(dict.fromkeys(sources))
        self._unchecked: Dict[str, TaskSummary] = {str(p): known[str(p)] for _, p in unique
                                                  if str(p) in known}
        samples = {(d, p): self._load(d, p) for d, p in unique if str(p) not in known}
        every_schema = {a.schema for t in samples.values() for a in t.actions} | {
            s for t in self._unchecked.values() for s in t.schemas}
        self._schemas = list(schemas) if schemas is not None else sorted(every_schema)
        # read and checked once, here: a bad model fails at make, not at reset
        domains = [t.domain_pddl for t in samples.values()] + [
            _read_text(d) for d, p in unique if str(p) in known]
        self._stochastic_source = StochasticModel.resolve(
            stochastic, every_schema, declared_predicates(domains))
        plans = self._initial_results(samples)
        self._summaries = [self._unchecked[str(p)] if str(p) in known else
                           TaskSummary.of(samples[(d, p)], _plan_of(plans[(d, p)]), owner_type)
                           for d, p in unique]
        stats = self._summaries
        plan_nodes = 1 + 2 * max((t.plan_steps for t in stats), default=1)
        if max_edges is None:
            max_edges = max(128, 2 * max((t.plan_edges for t in stats), default=0))
        self.layout = ObservationLayout(
            max_nodes=max_nodes or max(64, 2 * plan_nodes),
            max_props=max_props or max(t.props for t in stats),
            max_fluents=max_fluents or max(1, max(t.fluents for t in stats)),
            max_deadlines=max_deadlines or max(1, max(t.tils for t in stats)),
            schemas=self._schemas,
            robots=robots or max(1, max((len(t.owners) for t in stats), default=0)),
            max_edges=int(max_edges))
        self.max_nodes = self.layout.max_nodes
        self.WAIT = self.max_nodes
        self.REPAIR = self.max_nodes + 1
        self.action_space = spaces.Discrete(self.max_nodes + 2)
        self._blank_mask = np.zeros(self.max_nodes + 2, dtype=np.int8)
        self._blank_mask[self.WAIT] = 1
        self._blank_mask[self.REPAIR] = repair_when == "always"
        #: the Dict observation (``observation_mode="dict"``'s space; in "flat" mode
        #: ``gymnasium.spaces.unflatten(env.dict_observation_space, obs)`` gives it back)
        self.dict_observation_space = spaces.Dict({
            **self.layout.space().spaces,
            "action_mask": spaces.Box(0, 1, (self.max_nodes + 2,), np.int8)})
        self.observation_space: spaces.Space = self.dict_observation_space \
            if observation_mode == "dict" else spaces.flatten_space(self.dict_observation_space)
        self._flat_keys = tuple(self.dict_observation_space.spaces)  # the flat order
        self.executor: Optional[Executor] = None
        self.task_name = ""

    def layout_kwargs(self) -> dict:
        """The constructor arguments that fix this env's observation and action spaces."""
        L = self.layout
        return {"max_nodes": L.max_nodes, "max_props": L.max_props, "max_fluents": L.max_fluents,
                "max_deadlines": L.max_deadlines, "robots": L.robots, "schemas": list(L.schemas),
                "max_edges": L.max_edges}

    def loaded_tasks(self) -> List[Task]:
        """The compiled tasks the env holds, in load order: those of ``tasks`` (but those
        with a recorded summary, which are compiled when a reset first draws them), the
        generator's seed-0 sample (which sized the layout), then any drawn since.

        Returns:
            list[Task]: a new list (the tasks themselves are shared, not copies).
        """
        return list(self._task_cache.values())

    def task_summaries(self) -> List[TaskSummary]:
        """What sized the layout, of each task of ``tasks`` and the generator's seed-0
        sample, in that order (recorded ones included; see ``task_summaries``).

        Returns:
            list[TaskSummary]: a new list.
        """
        return list(self._summaries)

    # --- tasks ----------------------------------------------------------------------------

    def _load(self, domain: str, problem: str) -> Task:
        key = (str(domain), str(problem))
        if key not in self._task_cache:
            self._task_cache[key] = load_task(domain, problem, dynamic=self.dynamic)
        return self._task_cache[key]

    def _model(self, task: Task) -> GroundModel:
        if task.content_hash not in self._models:
            self._models[task.content_hash] = GroundModel(task, self._stochastic_source)
        return self._models[task.content_hash]

    def _initial_results(self, tasks: Dict[Tuple[str, str], Task]
                       ) -> Dict[Tuple[str, str], PlannerResult]:
        """The initial plans of ``{(domain, problem): task}``, with a progress bar on stderr
        while some of them (no shipped plan, none cached) call the planner."""
        todo = [k for k, t in tasks.items() if str(k[1]) not in self.initial_plans
                and cached_plan(t, self.initial_planner) is None]
        bar = None
        if todo:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), unit="task", file=sys.stderr, dynamic_ncols=True,
                       desc=f"planexec: planning initial plans ({self.initial_planner}, "
                            f"cached for later)")
        plans = {}
        for key, task in tasks.items():
            plans[key] = self._initial_plan(task, key[1])
            if bar is not None and key in todo:
                bar.update()
        if bar is not None:
            bar.close()
        return plans

    def _initial_plan(self, task: Task, problem_file: Optional[str] = None) -> PlannerResult:
        """The shipped reference plan of ``problem_file`` (``initial_plans``), else the
        planner's solved result for ``task`` (through the on-disk plan cache)."""
        shipped = self.initial_plans.get(str(problem_file)) if problem_file else None
        if shipped is not None:
            return shipped_plan(task, shipped)
        result = plan_task(task, self.initial_planner, self.plan_time_limit)
        if not result.solved:
            raise RuntimeError(f"task {task.name}: the planner found no initial plan "
                               f"({result.status.value}: {result.reason})")
        return result

    # --- gymnasium API --------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        if "task" in options:
            wanted = options["task"]
            matches = [t for t in self.tasks if t[0] == wanted]
            if not matches:
                raise ValueError(f"unknown task {wanted!r}; known: "
                                 f"{', '.join(t[0] for t in self.tasks) or '(generator only)'}")
            source = matches[0]
        elif self.tasks and (self.generator is None or not options.get("generate")):
            source = self.tasks[int(self.np_random.integers(len(self.tasks)))]
        else:
            assert self.generator is not None  # the constructor wants tasks or a generator
            source = self.generator(int(self.np_random.integers(2 ** 31)))
        self.task_name = source[0]
        task = self._load(source[1], source[2])
        self.task = task
        recorded = self._unchecked.get(str(source[2]))
        if recorded is None:
            initial = self._initial_plan(task, source[2])
        else:  # first drawn: planned with a progress note (when it is), checked
            initial = self._initial_results({(source[1], source[2]): task})[
                (source[1], source[2])]
            actual = TaskSummary.of(task, _plan_of(initial), self.owner_type)
            if actual != recorded:
                raise ValueError(f"task {self.task_name}: its files give {actual}, but its "
                                 f"recorded summary is {recorded}: the summary is stale "
                                 f"(regenerate it from the files)")
            del self._unchecked[str(source[2])]
        self.executor = Executor(task, self._model(task), self.np_random, self.repairer,
                                 threshold=self.threshold)
        self.executor.max_nodes = self.max_nodes  # a repair returns no longer plan
        self.executor.reset(_plan_of(initial))
        self.executor.metrics.clock_limited += int(bool(initial.clock_limited))
        if self.executor.graph.num_nodes > self.max_nodes:
            raise ValueError(f"task {self.task_name}: its plan has "
                             f"{self.executor.graph.num_nodes} nodes, more than max_nodes="
                             f"{self.max_nodes}; construct the env with a larger max_nodes")
        self._owners_and_schemas()
        self._deadline_times = np.array(sorted(t.time for t in task.tils if not t.value))
        self._events_seen = len(self.executor.events)
        self._exogenous_adds = 0   # facts an exogenous event may make true (goal-lost proof)
        for event in self._model(task).events:
            if event.value and event.rate > 0:
                self._exogenous_adds |= 1 << event.prop
        self._steps = 0
        self._goal_count = self._goals_achieved()
        self._failures_seen = 0
        self._failure_reason = ""
        self._planner_limited = False
        self._terminated = False
        self._last_invalid = False
        self._mask_key = None
        self._repaired_key = None
        if self.render_mode == "human":
            self.render()
        return self.observe(), self.step_info()

    def step(self, action):
        if self.executor is None:
            raise RuntimeError("call reset() before step()")
        action = checked_action(action, self.action_space)
        if self._terminated:
            self._last_invalid = True
            return self.observe(), 0.0, True, False, self.step_info()
        before = self.begin_step()
        reward = self.apply(int(action))
        reward, terminated, truncated = self.end_step(before, reward)
        return self.observe(), reward, terminated, truncated, self.step_info()

    # --- composing a step -----------------------------------------------------------------
    # step() is begin_step(), apply(action), end_step(); the multi-agent env calls apply()
    # once per agent's action between one begin_step() and one end_step().

    def begin_step(self) -> float:
        """Start a step: clears the invalid-action flag of the last step.

        Returns:
            float: the clock before the step; pass it to :meth:`end_step`.
        """
        self._last_invalid = False
        return self._running.now

    def apply(self, action: int) -> float:
        """Carry out one action in the current state, without ending the step.

        An action outside the action space or unmasked (see :meth:`current_mask`) is a no-op
        that marks the step invalid (``info["invalid_action"]``). REPAIR may end the episode
        (the repairer found no plan, see :attr:`terminated`); after the episode ended it
        does nothing.

        Args:
            action: a plan node index, ``WAIT`` or ``REPAIR``.

        Returns:
            float: the action's immediate reward: ``-invalid`` for an invalid action,
            ``-replan`` for a REPAIR, else 0 (the rest is computed by :meth:`end_step`).
        """
        ex, cfg = self._running, self.reward_config
        if self._terminated:
            return 0.0
        if action < 0 or action >= self.max_nodes + 2 or not self.current_mask()[action]:
            self._last_invalid = True
            return -cfg.invalid
        if action == self.WAIT:
            ex.wait()  # the mask offers WAIT only when there is something to wait for
            return 0.0
        if action == self.REPAIR:
            result = ex.repair()
            self._repaired_key = (id(ex), ex.state_key)
            self._owners_and_schemas()  # the plan graph may be new
            if not result.ok and not ex.done:
                self._failure_reason = f"repair failed: {result.reason}"
                self._planner_limited = result.planner_limited
                self._terminated = True
            return -cfg.replan
        ex.dispatch(action)
        return 0.0

    def end_step(self, before: float, reward: float = 0.0,
                 strong_proof: bool = True) -> Tuple[float, bool, bool]:
        """End a step begun by :meth:`begin_step`: counts it, adds the reward terms of what
        happened in it (time elapsed, action failures, goal facts achieved, deadlines passed,
        success or dead end) and checks truncation.

        Args:
            before: the clock :meth:`begin_step` returned.
            reward: the sum of the step's :meth:`apply` rewards.
            strong_proof: False: the goal-lost proof's relaxed schedule alone, also as a
                deadline passes (:meth:`goal_lost`'s ``strong=False``; ten times cheaper, and
                still sound: a lost goal may only be found a step later).

        Returns:
            tuple[float, bool, bool]: the step's reward, terminated, truncated.
        """
        ex, cfg = self._running, self.reward_config
        self._steps += 1
        reward -= cfg.time * (ex.now - before)
        failures = ex.metrics.failures - self._failures_seen
        self._failures_seen = ex.metrics.failures
        reward -= cfg.failure * failures
        goals = self._goals_achieved()
        reward += cfg.goal * (goals - self._goal_count)
        self._goal_count = goals
        events, self._events_seen = ex.events[self._events_seen:], len(ex.events)
        if len(self._deadline_times) and self._deadline_times[0] <= ex.now and not ex.done:
            passed = int(np.searchsorted(self._deadline_times, ex.now, side="right")
                         - np.searchsorted(self._deadline_times, before, side="right"))
            if (passed or any(e.kind in ("end", "failure") for e in events)) \
                    and not ex.world.goal_reached():
                reward -= cfg.deadline * passed
                if not self._terminated:
                    # the strong tests (about 10 ms) as a deadline passes, the relaxed
                    # schedule alone (about 1 ms) after an action ends
                    lost = self.goal_lost(strong=bool(passed) and strong_proof)
                    if lost is not None:
                        self._failure_reason = lost
                        self._terminated = True
        if ex.done:
            self._terminated = True
            reward += cfg.success
        elif self._terminated:
            reward -= cfg.dead_end
            ex.metrics.failure_reason = self._failure_reason
        truncated = not self._terminated and (self._steps >= self.max_steps
                                              or ex.now >= self.time_limit)
        if truncated:
            ex.metrics.failure_reason = "time limit" if ex.now >= self.time_limit \
                else "step limit"
        if self.render_mode == "human":  # the single- and the multi-agent step end here
            self.render()
        return float(reward), self._terminated, truncated

    def goal_lost(self, strong: bool = True) -> Optional[str]:
        """Why the goal can no longer be reached from the world's true state, or None when the
        proof cannot tell (see Episode End).

        The proof is :func:`~planexec_env.task.reachability.goal_loss` (temporal relaxed
        reachability: deletes ignored, shortest durations, the future TILs kept) from the
        true state made optimistic, so that it stays sound: the at-end add effects of every
        executing action hold now (as if it ended now and did not fail), and so do the facts
        an exogenous event may make true (the TILs that delete those are dropped).

        Args:
            strong: also the proof's stronger tests (pairs, competing goals: ten times the
                relaxed schedule's cost on the suite's deadline tasks).

        Returns:
            str | None: ``"goal lost: <goal facts> can no longer be reached: the deadline at
            <time> passed (<the proof>)"``, or None.
        """
        ex, task = self._running, self.task
        world, now = ex.world, ex.now
        props = world.props | self._exogenous_adds
        for a, running in world.running.items():
            end = task.actions[a].end
            if end is not None:
                props |= end.add_bits
            if running.redirect is not None:  # a bail-out's own end effects
                props |= running.redirect[0]
        exogenous = self._exogenous_adds
        tils = [(max(0.0, t - now), p, v) for t, p, v in world.future_tils()
                if t >= now and (v or not exogenous >> p & 1)]
        loss = goal_loss(task, props, world.values, tils, strong)
        if loss is None:
            return None
        goals, why = loss
        return (f"goal lost: {' '.join(task.propositions[g] for g in goals)} can no longer be "
                f"reached: {self._deadline_text(goals, now)} ({why})")

    def _deadline_text(self, goals: Sequence[int], now: float) -> str:
        """Which deadlines took ``goals`` away: those (TILs deleting a fact) on a condition
        of an action that adds one of them, passed or still ahead; else the last passed."""
        task = self.task
        needed = _needed_bits(task, goals)
        times = sorted({t.time for t in task.tils if not t.value and needed >> t.prop & 1})
        passed = [t for t in times if t <= now]
        if passed:
            return _times_text("the deadline", passed) + " passed"
        if times:
            return _times_text("the deadline", times[:1]) + " is too near"
        last = float(self._deadline_times[np.searchsorted(self._deadline_times, now,
                                                          side="right") - 1])
        return _times_text("the deadline", [last]) + " passed"

    @property
    def _running(self) -> Executor:
        """The current episode's executor (reset() builds it)."""
        ex = self.executor
        if ex is None:
            raise RuntimeError("call reset() before stepping the env")
        return ex

    @property
    def terminated(self) -> bool:
        """Whether the episode has ended (success or dead end); truncation is not counted."""
        return self._terminated

    def observe(self) -> Union[dict, np.ndarray]:
        """The observation of the current state (see Observation Space): the Dict, or in
        ``observation_mode="flat"`` its ``gymnasium.spaces.flatten``."""
        obs = build_observation(self.layout, self._running, self.current_mask(),
                                self._owners, self._schema_ids)
        obs["action_mask"] = self.current_mask().copy()
        if self.observation_mode == "flat":
            return flat_observation(self._flat_keys, obs)
        return obs

    def step_info(self) -> dict:
        """The ``info`` dict of the current state (see Info), as step() and reset() return
        it: numbers only, the same keys every step, unless ``symbolic_info``."""
        ex = self._running
        m = ex.metrics
        causes = m.replan_causes
        info = {"action_mask": self.current_mask().copy(), "triggers": len(ex.triggers),
                "invalid_action": bool(self._last_invalid), "replans": int(m.replans),
                "actions_executed": int(m.actions_executed), "failures": int(m.failures),
                "success": bool(ex.done),
                "gat": GAT_UNREACHED if m.goal_time is None else float(m.goal_time),
                **{key: int(causes.get(cause, 0))
                   for cause, key in zip(REPLAN_CAUSES, REPLAN_CAUSE_KEYS)},
                "clock_limited": int(m.clock_limited),
                "repair_effort_level": int(m.repair_effort_level),
                "planner_limited": int(self._planner_limited), "clock": float(ex.now)}
        if self.symbolic_info:
            info.update(symbolic=SymbolicView(ex), task=self.task_name,
                        failure_reason=self.failure_reason, trigger_names=self.trigger_names)
        return info

    def symbolic(self) -> SymbolicView:
        """The symbolic state for scripted policies (plan graph, belief, world, clock,
        executing nodes, task, executor): ``info["symbolic"]`` with ``symbolic_info=True``."""
        return SymbolicView(self._running)

    @property
    def failure_reason(self) -> Optional[str]:
        """Why the episode failed or was cut (``"repair failed: ..."``, ``"goal lost: ..."``,
        ``"time limit"``, ``"step limit"``), None while it has not (see Episode End)."""
        ex = self.executor
        if ex is None:
            return None
        return ex.metrics.failure_reason or self._failure_reason or None

    @property
    def trigger_names(self) -> List[str]:
        """The replanning triggers raised since the plan was installed, sorted (a new list;
        ``info["triggers"]`` counts them)."""
        return [] if self.executor is None else sorted(self.executor.triggers)

    def action_masks(self) -> np.ndarray:
        """np.int8 over the action space (see the class docstring's Action Space); a copy."""
        return self.current_mask().copy()

    def current_mask(self) -> np.ndarray:
        """The action mask of the current state, as :meth:`action_masks` but not a copy.

        It is cached per executor state and read-only (writing to it raises); it stays
        valid as a record of the state it was computed in after the state changes.

        Returns:
            np.ndarray: np.int8 of shape ``(max_nodes + 2,)``, 1 = allowed.
        """
        ex = self.executor
        key = None if ex is None else (id(ex), ex.state_key, self._terminated)
        if key is not None and key == self._mask_key:
            return self._mask_value
        out = self._blank_mask.copy()  # WAIT set, and REPAIR when "always"
        if ex is None or self._terminated:
            out[self.REPAIR] = 1
        else:
            m = ex.mask(copy=False)  # no longer than max_nodes (reset and REPAIR check)
            out[:len(m)] = m
            if math.isinf(ex.next_decision_time()):
                out[self.WAIT] = 0  # nothing executing and nothing ahead to wait for
            if self.repair_when == "needed":
                # a trigger since the last dispatch, or nothing to dispatch or run; never the
                # state the last REPAIR left (the same repair again)
                idle = not np.count_nonzero(out[:self.max_nodes]) and not ex.world.running
                needed = ex.has_recent_triggers or idle
                out[self.REPAIR] = needed and (id(ex), ex.state_key) != self._repaired_key
                if idle and not ex.stn.consistent:
                    out[self.WAIT] = 0  # a broken plan starts no node again: only REPAIR helps
            if not np.count_nonzero(out):
                out[self.REPAIR] = 1  # nothing else is valid
        out.flags.writeable = False
        self._mask_key, self._mask_value = key, out
        return out

    def render(self):
        """The current state: ``"ansi"``, a text (the task, clock, robots and plan nodes);
        ``"rgb_array"``, an (H, W, 3) uint8 frame (the map beside the plan's Gantt chart);
        ``"human"``, that frame in a matplotlib window where a display exists, else the text
        printed to stdout after a one-time warning (None; reset and every step render
        too)."""
        if self.render_mode is None:
            gym.logger.warn("render() without render_mode; pass render_mode='ansi', "
                            "'rgb_array' or 'human' to the constructor")
            return None
        if self.executor is None:
            raise RuntimeError("call reset() before render()")
        from .render import HumanWindow, render_ansi, render_rgb

        if self.render_mode == "ansi":
            return render_ansi(self)
        if self.render_mode == "rgb_array":
            return render_rgb(self)
        if self._window is None:
            self._window = HumanWindow(self.metadata["render_fps"])
        self._window.show(self)
        return None

    def close(self):
        self.executor = None
        if self._window is not None:
            self._window.close()
            self._window = None

    # --- snapshots and fast rollouts -----------------------------------------------------

    def snapshot(self) -> "EnvSnapshot":
        """The episode's state, for search: :meth:`restore` puts the env back in it, and the
        same actions then give the same observations, rewards, infos and random draws.

        It holds the executor's state (:meth:`Executor.snapshot
        <planexec_env.sim.executor.Executor.snapshot>`: plan graph and networks, statuses,
        world, belief, metrics, the repairer's attributes), the env's episode fields
        (:data:`EPISODE_FIELDS`: step count, terminated, the cached mask and the last REPAIR's
        state, ...) and ``np_random``'s state. What never changes in an episode (the compiled
        task, the stochastic model, the plan's tables) is shared, not copied: about 0.1 ms on
        the hard tier's five-robot plans (``benchmarks/snapshot.py``). A snapshot lives in
        memory only (it is never pickled or written).

        Returns:
            EnvSnapshot: an opaque, immutable object; restore it any number of times.
        """
        ex = self._running
        return EnvSnapshot(ex, ex.snapshot(), tuple(
            (k, getattr(self, k)) for k in EPISODE_FIELDS if hasattr(self, k)))

    def restore(self, snapshot: "EnvSnapshot") -> None:
        """Puts the env back in the state of ``snapshot`` (from :meth:`snapshot` of this env,
        in this episode or an earlier one); the snapshot is not changed."""
        snapshot.executor.restore(snapshot.state)
        self.executor = snapshot.executor
        for k, v in snapshot.fields:
            setattr(self, k, v)

    def reseed(self, seed: Union[int, np.random.SeedSequence], hidden: bool = True,
               keyed: bool = False) -> None:
        """Reseeds ``np_random`` (the world's generator) in place, for a simulated future
        from a :meth:`snapshot`: restoring one snapshot and reseeding with the same seeds for
        every candidate action gives them common random numbers.

        Args:
            seed: the generator's new seed.
            hidden: also redraw, from the new seed, what the agent cannot know (the running
                actions' ends and failures, the facts it does not observe now, from its
                belief, and the next exogenous event: :meth:`Executor.redraw_hidden
                <planexec_env.sim.executor.Executor.redraw_hidden>`); False keeps the true
                world's draws already made (a clairvoyant simulation).
            keyed: also draw each action start's duration and failure from a generator of
                its own, keyed by the seed, the action and its starts so far
                (:meth:`World.key_draws <planexec_env.sim.world.World.key_draws>`): one seed
                then gives an action the same duration and outcome in every candidate's
                future, whenever it starts. :meth:`restore` ends it (the snapshot's world
                draws from ``np_random``).
        """
        ex = self._running
        rng = ex.rng
        sequence = seed if isinstance(seed, np.random.SeedSequence) else \
            np.random.SeedSequence(seed)
        rng.bit_generator.state = type(rng.bit_generator)(sequence).state
        if keyed:
            ex.world.key_draws(tuple(sequence.generate_state(4).tolist()))
        if hidden:
            ex.redraw_hidden()
            self._mask_key = None  # WAIT's validity reads the world's next event time

    def advance(self, action, strong_proof: bool = True) -> Tuple[float, bool, bool]:
        """:meth:`step` without building the observation and the info, for rollouts and
        evaluation: the same transition, reward and episode end (read :meth:`observe`,
        :meth:`step_info` or :attr:`executor` afterwards when needed).

        Args:
            action: as :meth:`step`'s (a value outside the action space raises ValueError).
            strong_proof: False: the goal-lost proof's cheap test alone (see
                :meth:`end_step`), for simulated futures: a lost goal may end the episode a
                step later than :meth:`step` would.

        Returns:
            tuple[float, bool, bool]: reward, terminated, truncated.
        """
        if self.executor is None:
            raise RuntimeError("call reset() before advance()")
        if not (type(action) is int and 0 <= action < self.max_nodes + 2):  # the fast path
            action = checked_action(action, cast(spaces.Discrete, self.action_space))
        if self._terminated:
            self._last_invalid = True
            return 0.0, True, False
        before = self.begin_step()
        reward = self.apply(action)
        return self.end_step(before, reward, strong_proof)

    @property
    def step_count(self) -> int:
        """Steps taken in the current episode (0 before the first)."""
        return int(getattr(self, "_steps", 0))

    # --- helpers --------------------------------------------------------------------------

    def timings(self) -> Dict[str, float]:
        """Wall-clock seconds of the episode so far (machine-dependent, so not in ``info``):
        ``repair_time``, the repairer's compute time."""
        return {"repair_time": 0.0 if self.executor is None
                else self.executor.metrics.repair_time}

    def _owners_and_schemas(self):
        g = self._running.graph
        robots = self.task.objects_of_type(self.owner_type)
        index = {r: i for i, r in enumerate(robots)}
        self._owners, self._schema_ids = [-1], [-1]
        for n in range(1, g.num_nodes):
            action = self.task.actions[int(g.actions[n])]
            self._owners.append(index.get(action.args[0], -1) if action.args else -1)
            self._schema_ids.append(self._schemas.index(action.schema)
                                    if action.schema in self._schemas else -1)

    def _goals_achieved(self) -> int:
        return (self._running.world.props & self.task.goal_pos_bits).bit_count()


_NEEDED: Dict[Tuple[str, Tuple[int, ...]], int] = {}


def _needed_bits(task: Task, goals: Sequence[int]) -> int:
    """The conditions (a bitset) of every action of ``task`` that adds one of ``goals``;
    memoised per task and goals (simulated futures meet the same lost goals again)."""
    key = (task.content_hash, tuple(goals))
    needed = _NEEDED.get(key)
    if needed is None:
        needed = 0
        for a in task.actions:
            adds = a.start.add_bits | (a.end.add_bits if a.end is not None else 0)
            if any(adds >> g & 1 for g in goals):
                needed |= _conditions_bits(a)
        if len(_NEEDED) > 4096:
            _NEEDED.clear()
        _NEEDED[key] = needed
    return needed


def _conditions_bits(action) -> int:
    """The propositions ground ``action`` needs (at start, over all, at end), as a bitset."""
    return action.start.pre_pos_bits | bitset(action.inv_pos) | (
        action.end.pre_pos_bits if action.end is not None else 0)


def _times_text(head: str, times: Sequence[float]) -> str:
    """``"the deadline at 111"``, ``"the deadlines at 100, 111"``."""
    return f"{head}{'s' if len(times) > 1 else ''} at {', '.join(f'{t:g}' for t in times)}"


def declared_predicates(domains: Iterable[str]) -> Optional[Set[str]]:
    """The predicate names the domain texts declare (a stochastic model naming another one
    is refused when the env is made, not at the first reset); None when a domain declares no
    ``:predicates`` section (nothing to check against)."""
    names: Set[str] = set()
    for text in sorted(set(domains)):
        try:
            names.update(sexpr.predicates(cast(List[sexpr.SExpr], sexpr.parse(text, "domain"))))
        except KeyError:
            return None
    return names


def _read_text(path: str) -> str:
    """A domain file's text, as :func:`~planexec_env.task.load_task` reads it."""
    return Path(path).read_text()


def checked_action(action, space: spaces.Discrete) -> int:
    """``action`` as an int if it is in ``space``; ValueError naming it otherwise, as
    Gymnasium's own envs refuse an action outside their action space (a masked action in it
    is a penalised no-op instead, see the Action Space)."""
    if isinstance(action, (bool, np.bool_)) or not space.contains(action):
        raise ValueError(f"action {action!r} is not in the action space {space}: give an "
                         f"integer in 0..{int(space.n) - 1} (a node, WAIT = {int(space.n) - 2},"
                         f" REPAIR = {int(space.n) - 1})")
    return int(action)


def flat_observation(keys: Sequence[str], obs: dict) -> np.ndarray:
    """``gymnasium.spaces.flatten(space, obs)`` of a Dict of Boxes whose key order is
    ``keys``, as one float32 vector (a fifth of flatten's time: one concatenation)."""
    return np.concatenate([obs[k].ravel() for k in keys], dtype=np.float32)


def _plan_of(result: PlannerResult) -> TimeTriggeredPlan:
    """The plan of a solved result (``DispatchEnv._initial_plan`` raises on the others)."""
    return cast(TimeTriggeredPlan, result.plan)


#: DispatchEnv's attributes that belong to an episode (set by reset and changed by steps),
#: kept by :meth:`DispatchEnv.snapshot` (each is replaced, never changed in place, so a
#: snapshot shares its value); gymnasium's ``_np_random`` is the executor's generator, whose
#: state the executor's snapshot keeps. tests/test_snapshot.py checks that no other attribute
#: changes in an episode.
EPISODE_FIELDS = ("task_name", "task", "_owners", "_schema_ids", "_deadline_times",
                  "_events_seen", "_exogenous_adds", "_steps", "_goal_count", "_failures_seen",
                  "_failure_reason", "_planner_limited", "_terminated", "_last_invalid",
                  "_mask_key", "_mask_value", "_repaired_key", "_np_random", "_np_random_seed")


@dataclass(frozen=True)
class EnvSnapshot:
    """A :class:`DispatchEnv`'s state at one instant (:meth:`DispatchEnv.snapshot`): the
    episode's executor, its state, and the env's episode fields. Opaque and never changed;
    in memory only."""

    executor: Executor
    state: ExecutorSnapshot
    fields: Tuple[Tuple[str, Any], ...]


class PDDLDispatchEnv(DispatchEnv):
    """``planexec/Dispatch-v0``: :class:`DispatchEnv` over one PDDL2.1 domain and problem.

    ## Arguments
    domain, problem: the PDDL2.1 files (the task is named after the problem file's stem);
    stochastic: a TOML path or a :class:`~planexec_env.sim.StochasticModel` (None: a
    deterministic world); everything else: :class:`DispatchEnv`'s keyword arguments.
    """

    def __init__(self, domain: Union[str, Path], problem: Union[str, Path],
                 stochastic: Optional[Union[str, Path, StochasticModel]] = None, **kwargs):
        super().__init__([(Path(problem).stem, str(domain), str(problem))],
                         stochastic=stochastic, **kwargs)
