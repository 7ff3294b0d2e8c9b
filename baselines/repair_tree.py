"""Reactive plan repair with time-bounded repairing structures (paper 003, sections 4-5).

The plan ``Pi_A`` is a sequence of ground actions of the sequential view (a durative action is
one instantaneous action, :mod:`planexec_env.task.sequential`) over multi-valued state variables
(:mod:`planexec_env.task.sas`). Its regressed plan ``G_0 .. G_n`` (Definition 2) says which
fluents must hold before each action.

A *plan window* is ``l`` consecutive actions ``a_{s+1} .. a_{s+l}``; its *repairing structure*
(:func:`build_tree`, Algorithm 1) is the tree of partial states regressed from the root
``G_r = G_{s+l}`` up to depth ``d``, expanding only fluents of the window's *relevant variables*
(those in the window's preconditions), without repeated states and without supersets of states
already in the tree, so that every node keeps its shortest path to the root. The window's own
regressed states ``G_s .. G_{s+l}`` are put in first, so the original plan is one of its paths.

A failure of ``a_k`` in the window (``G_{k-1}`` does not hold in the observed state ``S``)
starts the repair tasks ``R = <S, G_t>`` for ``t = k-1 .. s+l`` (:meth:`RepairingTree.repair`):
a breadth-first search below ``G_t`` for a node ``G_s`` contained in ``S``; the recovery plan is
the path from ``G_s`` to ``G_t``, then the window's actions after ``G_t``, then the rest of the
plan. No such node: replanning (the repairer's fallback).

The size of a tree is chosen by the estimation model (section 5.3, :class:`EstimationModel`):
the branching factor is a linear function of seven features of the window and depth (Eq. 2a),
``N = (b + 0.34)^d`` nodes (2b) at ``t_Gamma`` seconds each (2c), and ``(l, d)`` maximises the
estimated time within the limit ``t_s`` (2d). :class:`ReactiveMonitor` is the anytime loop: the
first tree gets the agent's latency, each next tree the time the current window takes to execute
(``latency * l``) plus what the previous tree left unused.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections import Counter, deque
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from planexec_env.plans.graph import PlanContext, build_plan_graph
from planexec_env.plans.stn import STN
from planexec_env.sim.repair import PlannerRepairer, RepairRequest, RepairResult
from planexec_env.task.loader import cache_dir
from planexec_env.task.model import Task, bits_of
from planexec_env.task.sas import MultiValuedTask, regressed_plan, relevant
from planexec_env.plans.retiming import retime
from planexec_env.task.sequential import reaches_goal
from planexec_env.task.writer import problem_text

BRANCH_OFFSET = 0.34         # Eq. (2b)
#: the largest window and depth the estimation model chooses (the trees it is trained on)
MAX_LENGTH = 5
MAX_DEPTH = 8
MODEL_FILE = Path(__file__).parent / "data" / "repair_tree_model.json"


# --- the repairing structure -------------------------------------------------------------------

class _SubsetIndex:
    """Partial states (bitsets), answering "is some stored state a subset of this one?".

    Per fluent, the set of stored states holding it, as a Python-int bitset over their
    insertion numbers; per variable, the union over its values. A stored state is a subset of
    the query unless it holds some fluent the query lacks: for each variable it assigns, a
    value the query does not give it. One pass over the variables answers the query."""

    __slots__ = ("fluent_var", "var_fluents", "holding", "by_var", "size")

    def __init__(self, fluent_var, var_fluents):
        self.fluent_var = fluent_var
        self.var_fluents = var_fluents
        self.holding: Dict[int, int] = {}
        self.by_var: Dict[int, int] = {}
        self.size = 0

    def add(self, state: int) -> None:
        bit = 1 << self.size
        self.size += 1
        holding, by_var, fluent_var = self.holding, self.by_var, self.fluent_var
        for f in bits_of(state):
            holding[f] = holding.get(f, 0) | bit
            v = fluent_var[f]
            by_var[v] = by_var.get(v, 0) | bit

    def has_subset(self, state: int) -> bool:
        holding, var_fluents = self.holding, self.var_fluents
        excluded = 0
        for v, members in self.by_var.items():
            value = state & var_fluents[v]
            excluded |= members & ~holding.get(value.bit_length() - 1, 0) if value else members
        return excluded != (1 << self.size) - 1


@dataclass
class RepairingTree:
    """A repairing structure: partial states (bitsets), each with the action that leads from it
    to its parent (towards the root) and its depth.

    Attributes:
        window: the window's ground actions ``a_{s+1} .. a_{s+l}``.
        path: the window's regressed states ``[G_s, ..., G_{s+l}]`` as node ids (``path[-1]``
            is the root).
        nodes, parent, action, depth: per node id.
        supersets: regressed states not added because a subset of them was in the tree.
        depth_limit: ``d``; relevant_vars: the variables expanded.
        build_time: seconds Algorithm 1 took; complete: whether it ran to the end (False when
            stopped by the node or time cap).
    """

    window: Tuple[int, ...]
    path: List[int]
    nodes: List[int] = field(default_factory=list)
    parent: List[int] = field(default_factory=list)
    action: List[int] = field(default_factory=list)
    depth: List[int] = field(default_factory=list)
    children: List[List[int]] = field(default_factory=list)
    index: Dict[int, int] = field(default_factory=dict)
    supersets: int = 0
    depth_limit: int = 0
    relevant_vars: Tuple[int, ...] = ()
    build_time: float = 0.0
    complete: bool = True

    @property
    def size(self) -> int:
        return len(self.nodes)

    def _add(self, state: int, parent: int, action: int, depth: int) -> int:
        node = len(self.nodes)
        self.nodes.append(state)
        self.parent.append(parent)
        self.action.append(action)
        self.depth.append(depth)
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(node)
        self.index[state] = node
        return node

    def plan_to(self, node: int, target: int) -> List[int]:
        """The actions from ``node`` up to its ancestor ``target``."""
        out = []
        while node != target:
            out.append(self.action[node])
            node = self.parent[node]
        return out

    def repair(self, state: int, failed: int,
               accept=None) -> Optional[Tuple[int, List[int]]]:
        """Repair tasks ``<S, G_t>`` for ``t = failed .. l`` (``failed``: the position in the
        window of the action that cannot run, 0-based, so ``G_t = path[failed]`` first).

        Returns ``(t, recovery)``: the target position and the actions that reach ``G_t`` from
        ``state``; None when no node of the tree holds in ``state``. ``accept(t, recovery)``
        may reject a candidate (e.g. a numeric condition fails), and the search goes on.
        """
        explored = set()
        for t in range(failed, len(self.path)):
            target = self.path[t]
            queue = deque([target])
            while queue:
                node = queue.popleft()
                if node in explored:
                    continue
                explored.add(node)
                if not self.nodes[node] & ~state:
                    recovery = self.plan_to(node, target)
                    if accept is None or accept(t, recovery):
                        return t, recovery
                queue.extend(self.children[node])
        return None


def window_features(mv: MultiValuedTask, root: int, window: Sequence[int], depth: int
                    ) -> Tuple[float, ...]:
    """x1..x7 of section 5.3: depth; fluents in the root; relevant variables; the sum of their
    domain sizes; actions modifying them counted per variable, and distinct; relevant variables
    that the root assigns."""
    rel = set()
    for a in window:
        rel.update(mv.variables_of(mv.actions[a].pre))
    per_var = Counter()
    distinct = set()
    for action in mv.actions:
        if action is None:
            continue
        hit = rel.intersection(action.modifies)
        per_var.update(hit)
        if hit:
            distinct.add(action.index)
    root_vars = set(mv.variables_of(root))
    return (float(depth), float(bin(root).count("1")), float(len(rel)),
            float(sum(mv.variables[v].size for v in rel)), float(sum(per_var.values())),
            float(len(distinct)), float(len(rel & root_vars)))


def build_tree(mv: MultiValuedTask, plan: Sequence[int], start: int, length: int, depth: int,
               regressed: Optional[List[int]] = None, max_nodes: int = 2_000_000,
               time_cap: Optional[float] = None) -> RepairingTree:
    """Algorithm 1 for the window ``plan[start:start+length]`` and depth ``d`` (see the module
    docstring). ``regressed`` is the plan's regressed plan (computed when omitted); the build
    stops early (``complete`` False) past ``max_nodes`` nodes or ``time_cap`` seconds."""
    began = time.perf_counter()
    if regressed is None:
        regressed = regressed_plan(mv, plan)
    window = tuple(plan[start:start + length])
    path_states = regressed[start:start + length + 1]
    rel_vars = set()
    for a in window:
        rel_vars.update(mv.variables_of(mv.actions[a].pre))
    expandable = 0
    for v in rel_vars:
        expandable |= mv.var_masks[v]
    tree = RepairingTree(window, [], depth_limit=depth, relevant_vars=tuple(sorted(rel_vars)))
    index = _SubsetIndex([int(v) for v in mv.fluent_var], mv.var_masks)
    # the window's own path, root first (a state met twice on it keeps its later occurrence)
    parent = -1
    ids = []
    for k in range(len(path_states) - 1, -1, -1):
        state = path_states[k]
        if state in tree.index:
            node = tree.index[state]
        else:
            node = tree._add(state, parent, window[k] if parent >= 0 else -1,
                             0 if parent < 0 else tree.depth[parent] + 1)
            index.add(state)
        ids.append(node)
        parent = node
    tree.path = ids[::-1]
    achievers = mv.achievers
    actions = mv.actions
    levels: List[List[int]] = [[] for _ in range(depth + 1)]
    for node in set(tree.path):
        if tree.depth[node] <= depth:
            levels[tree.depth[node]].append(node)
    deadline = None if time_cap is None else began + time_cap
    for level in range(depth):  # nodes at depth d are not expanded (line 4)
        for node in sorted(levels[level]):
            g = tree.nodes[node]
            candidates = set()
            for f in bits_of(g & expandable):
                candidates.update(achievers.get(f, ()))
            for a in sorted(candidates):
                g2 = relevant(g, actions[a], expandable)
                if g2 is None or g2 in tree.index:
                    continue
                if not g & ~g2 or index.has_subset(g2):   # the parent is a subset
                    tree.supersets += 1
                    continue
                levels[level + 1].append(tree._add(g2, node, a, level + 1))
                index.add(g2)
            if tree.size > max_nodes or (deadline is not None and
                                         time.perf_counter() > deadline):
                tree.complete = False
                break
        if not tree.complete:
            break
    tree.build_time = time.perf_counter() - began
    return tree


# --- the estimation model ----------------------------------------------------------------------

@dataclass
class EstimationModel:
    """Section 5.3: ``b = w . [1, x1..x7]`` (2a), ``N = (b + 0.34)^d`` (2b),
    ``delta(l, d) = N * t_gamma`` seconds (2c).

    Attributes:
        weights: w0..w7; t_gamma: seconds per tree node; machine: where it was fitted;
        samples: training trees.
    """

    weights: Tuple[float, ...]
    t_gamma: float
    machine: str = ""
    samples: int = 0

    def branching(self, features: Sequence[float]) -> float:
        return float(self.weights[0] + np.dot(self.weights[1:], features))

    def nodes(self, features: Sequence[float]) -> float:
        b = max(self.branching(features) + BRANCH_OFFSET, 1.0)
        return b ** features[0]

    def seconds(self, features: Sequence[float]) -> float:
        return self.nodes(features) * self.t_gamma

    def choose(self, mv: MultiValuedTask, plan: Sequence[int], start: int, time_limit: float,
               regressed: Sequence[int], max_length: int = MAX_LENGTH,
               max_depth: int = MAX_DEPTH
               ) -> Tuple[int, int, float, List[Tuple[int, int, float]]]:
        """Eq. (2d): ``(l, d)`` with the largest estimated time under ``time_limit``, for the
        window starting at ``start``. Returns ``(l, d, estimate, trace)``; the trace lists every
        ``(l, d, delta)`` tried, as Table 1 of the paper. ``l`` starts at 2 (1 when one action is
        left), ``d`` at ``l + 1``; ``d`` grows until ``delta`` passes the limit, then ``l`` grows.
        ``max_length`` and ``max_depth`` are the paper's ``x`` and ``y``: the model is not
        trusted beyond the windows it was trained on. When even the smallest window is over
        the limit, it is chosen anyway."""
        left = len(plan) - start
        if left <= 0:
            raise ValueError("no action left to build a window for")
        trace: List[Tuple[int, int, float]] = []
        best: Optional[Tuple[int, int, float]] = None
        for length in range(min(2, left), min(left, max_length) + 1):
            fits_any = False
            # x2..x7 depend on the window only; x1 is the depth
            window = window_features(mv, regressed[start + length], plan[start:start + length],
                                     0)[1:]
            for depth in range(length + 1, max_depth + 1):
                delta = self.seconds((float(depth),) + window)
                trace.append((length, depth, delta))
                if delta >= time_limit:
                    break
                fits_any = True
                if best is None or delta > best[2]:
                    best = (length, depth, delta)
            if not fits_any:
                break
        if best is None:
            length = min(2, left)
            best = (length, length + 1, trace[0][2])
        return best[0], best[1], best[2], trace

    # --- storage -----------------------------------------------------------------------------

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(self), indent=1) + "\n")

    @classmethod
    def load(cls, path: Path) -> "EstimationModel":
        try:
            data = json.loads(Path(path).read_text())
            model = cls(tuple(float(w) for w in data["weights"]), float(data["t_gamma"]),
                        str(data.get("machine", "")), int(data.get("samples", 0)))
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ValueError(f"{path}: not a repairing-tree estimation model ({e})") from None
        if len(model.weights) != 8 or not model.t_gamma > 0:
            raise ValueError(f"{path}: an estimation model needs 8 weights and t_gamma > 0")
        return model

    @classmethod
    def fit(cls, samples: Sequence[Tuple[Sequence[float], int, float]]) -> "EstimationModel":
        """Least squares on trees ``(features, nodes, seconds)``: each tree's branching factor
        from (2b), ``b = N^(1/d) - 0.34``; ``t_gamma`` the mean of seconds per node."""
        if len(samples) < 8:
            raise ValueError(f"fitting needs at least 8 trees, got {len(samples)}")
        x = np.array([[1.0, *f] for f, _, _ in samples])
        b = np.array([n ** (1.0 / f[0]) - BRANCH_OFFSET for f, n, _ in samples])
        weights, *_ = np.linalg.lstsq(x, b, rcond=None)
        t_gamma = float(np.mean([s / n for _, n, s in samples]))
        return cls(tuple(float(w) for w in weights), t_gamma, machine_id(), len(samples))


def machine_id() -> str:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.node()} | {cpu or platform.processor()} | {os.cpu_count()} cores"


def user_model_file() -> Path:
    return cache_dir() / "repair_tree_model.json"


def default_model() -> EstimationModel:
    """The model fitted on this machine (``planexec repair-tree --fit``), else the shipped one
    (fitted on the machine named in it)."""
    path = user_model_file()
    return EstimationModel.load(path if path.exists() else MODEL_FILE)


# --- the anytime loop --------------------------------------------------------------------------

@dataclass
class TreeRecord:
    """One repairing structure the monitor built (a row of the paper's Table 2)."""

    start: int              # actions of the plan before the window
    remaining: int          # |Pi_A| left when it was built
    length: int
    depth: int
    time_limit: float
    estimate: float
    build_time: float
    nodes: int
    complete: bool

    @property
    def in_time(self) -> bool:
        return self.build_time <= self.time_limit


class ReactiveMonitor:
    """The reactive execution model of paper 003 over a sequential plan: windows with their
    repairing structures, built one after the other under the time limits of section 5.3.

    Args:
        task: the compiled task; plan: the plan as ground action indices.
        latency: the agent's execution latency in seconds (the paper: 1 s); the first tree gets
            it as its limit, each next one ``latency * l`` of the window before it plus the
            unused time ``t_s - estimate`` carried over.
        model: the estimation model (default :func:`default_model`).
        max_depth: the largest ``d`` considered.
        hard_factor: a tree build is stopped after ``hard_factor * t_s`` (a guard against a
            badly wrong estimate; the record says it was incomplete).
        deterministic: stop at ``hard_factor`` times the estimated number of nodes instead,
            so that the same plan and state always give the same tree (the environments'
            "same seed, same episode"); the time limits still choose ``(l, d)``.
    """

    def __init__(self, task: Task, plan: Sequence[int], latency: float = 1.0,
                 model: Optional[EstimationModel] = None, max_depth: int = MAX_DEPTH,
                 hard_factor: float = 3.0, mv: Optional[MultiValuedTask] = None,
                 deterministic: bool = False):
        self.task = task
        self.mv = mv if mv is not None else multi_valued(task)
        self.plan = list(plan)
        self.latency = latency
        self.model = model if model is not None else default_model()
        self.max_depth = max_depth
        self.hard_factor = hard_factor
        self.deterministic = deterministic
        self.regressed = regressed_plan(self.mv, self.plan)
        self.records: List[TreeRecord] = []
        self.trees: List[RepairingTree] = []
        self._carry = 0.0

    def build_next(self) -> Optional[RepairingTree]:
        """Builds the repairing structure of the next window; None when the plan is covered."""
        start = self.records[-1].start + self.records[-1].length if self.records else 0
        if start >= len(self.plan):
            return None
        limit = (self.latency if not self.trees else self.latency * len(self.trees[-1].window))
        limit += self._carry
        length, depth, estimate, _ = self.model.choose(self.mv, self.plan, start, limit,
                                                       self.regressed, max_depth=self.max_depth)
        if self.deterministic:
            nodes = self.model.nodes(window_features(
                self.mv, self.regressed[start + length], self.plan[start:start + length], depth))
            caps = {"max_nodes": int(self.hard_factor * nodes) + len(self.plan) + 1}
        else:
            caps = {"time_cap": self.hard_factor * limit}
        tree = build_tree(self.mv, self.plan, start, length, depth, self.regressed, **caps)
        self._carry = max(0.0, limit - estimate)
        self.trees.append(tree)
        self.records.append(TreeRecord(start, len(self.plan) - start, length, depth, limit,
                                       estimate, tree.build_time, tree.size, tree.complete))
        return tree

    def tree_for(self, position: int) -> RepairingTree:
        """The tree whose window holds plan position ``position`` (built on demand)."""
        while True:
            for tree, record in zip(self.trees, self.records):
                if record.start <= position < record.start + record.length:
                    return tree
            if self.build_next() is None:
                raise IndexError(f"plan position {position} is past the plan's end")

    def window_start(self, tree: RepairingTree) -> int:
        for t, record in zip(self.trees, self.records):
            if t is tree:
                return record.start
        raise ValueError("not one of this monitor's trees")

    def repair(self, props: int, values, position: int) -> Optional["Recovery"]:
        """Repairs a failure of the action at plan ``position`` in the observed state: the new
        plan (recovery, rest of the window, rest of the plan) or None (replanning needed)."""
        began = time.perf_counter()
        tree = self.tree_for(position)
        start = self.window_start(tree)
        state = self.mv.state(props)

        def accept(t, recovery):
            # the regression is exact for the propositional part; numbers need a simulation
            return not self.task.num_fluents or reaches_goal(
                self.task, recovery + self.plan[start + t:], props, values)

        found = tree.repair(state, position - start, accept)
        elapsed = time.perf_counter() - began
        if found is None:
            return None
        t, recovery = found
        return Recovery(recovery + self.plan[start + t:], recovery, start + t, elapsed)


@dataclass
class Recovery:
    """A repaired plan: ``plan`` = ``recovery`` + the original plan from ``resume_at``."""

    plan: List[int]
    recovery: List[int]
    resume_at: int
    search_time: float


def multi_valued(task: Task) -> MultiValuedTask:
    """The task's multi-valued view, built once per task."""
    cached = task.__dict__.get("_multi_valued")
    if cached is None:
        cached = MultiValuedTask(task)
        object.__setattr__(task, "_multi_valued", cached)
    return cached


def reused(original: Sequence[int], new: Sequence[int]) -> int:
    """Actions of ``original`` kept in ``new`` (as multisets): paper 003's stability count."""
    return sum((Counter(original) & Counter(new)).values())


# --- the Repairer ------------------------------------------------------------------------------

class RepairTreeRepairer(PlannerRepairer):
    """Repairs with a repairing structure of the remaining plan; replans when it holds no repair.

    The remaining plan is the current plan's steps not started yet, in planned order, on the
    sequential view. The repairer builds the first window's tree within ``latency`` seconds
    (the budget of the anytime loop's first tree), searches it from the observed state, checks
    the repaired sequence by simulation (numeric conditions are not part of the regression)
    and re-times it. TILs are not part of the sequential view either: a re-timed plan whose
    plan graph is inconsistent with the future TILs (a deadline missed) counts as no repair.
    The tree is cut at three times its estimated size, not by the clock, so that an episode
    does not depend on the machine's load.

    Args:
        latency: seconds for the tree (Eq. 2d's ``t_s``).
        fallback: replan with ``planner`` when the tree holds no repair (default True).
        model: the estimation model (default :func:`default_model`).
        planner, time_limit, cache, epsilon, validate_plans: the fallback planner, as
            :class:`~planexec_env.sim.repair.PlannerRepairer`.

    After each repair ``last`` says how: ``unchanged`` (the remaining plan still reaches the
    goal), ``tree`` (with the tree's size, build and search times), ``none`` (with the
    reason) or ``replan``.
    """

    name = "repair_tree"
    needs_idle = True

    def __init__(self, latency: float = 1.0, fallback: bool = True,
                 model: Optional[EstimationModel] = None, planner="kairos",
                 time_limit: float = 10.0, cache=None, epsilon: float = 0.001,
                 validate_plans=None):
        super().__init__(planner, time_limit, cache, epsilon, validate_plans)
        self.latency = latency
        self.fallback = fallback
        self.model = model
        self.last: Dict[str, object] = {}

    def repair(self, request: RepairRequest) -> RepairResult:
        if request.running:
            return RepairResult(None, "repair-tree repair needs every action finished first")
        task = request.task
        steps = list(request.pending)
        began = time.perf_counter()
        if steps:
            try:
                found = self._tree_repair(task, steps, request)
            except ValueError as e:     # an action of the plan that can never apply
                found = None
                self.last = {"method": "none", "reason": str(e)}
            if found is not None:
                plan = retime(task, found.plan, self.epsilon, values=request.values)
                missed = _misses_deadlines(task, plan, request, self.epsilon)
                if missed is None:
                    return RepairResult(plan, "", time.perf_counter() - began)
                self.last = {**self.last, "method": "none", "reason": missed}
        if not self.fallback:
            return RepairResult(None, self.last.get("reason",
                                                    "the repairing structure holds no repair"),
                                time.perf_counter() - began)
        self.last = {**self.last, "method": "replan"}
        text = problem_text(task, request.props, request.values, tils=request.relative_tils(),
                            name=f"{task.name}_replan")
        tree_time = time.perf_counter() - began
        result = self.solve(task, task.domain_pddl, text, request.max_steps)
        result.compute_time += tree_time
        return result

    def _tree_repair(self, task: Task, steps: List[int], request: RepairRequest
                     ) -> Optional[Recovery]:
        if reaches_goal(task, steps, request.props, request.values):
            self.last = {"method": "unchanged"}
            return Recovery(steps, [], 0, 0.0)
        if self.model is None:
            self.model = default_model()
        monitor = ReactiveMonitor(task, steps, self.latency, self.model, deterministic=True)
        monitor.build_next()
        found = monitor.repair(request.props, request.values, 0)
        record = monitor.records[0]
        self.last = {"method": "tree" if found else "none", "nodes": record.nodes,
                     "length": record.length, "depth": record.depth,
                     "build_time": record.build_time,
                     "search_time": found.search_time if found else None}
        return found


def _misses_deadlines(task: Task, plan, request: RepairRequest, epsilon: float
                      ) -> Optional[str]:
    """Why the re-timed plan cannot run from the request's state with its future TILs (the
    executor's own test: the plan graph's STN), or None."""
    try:
        graph = build_plan_graph(task, plan, epsilon,
                                 PlanContext(request.props, tuple(request.relative_tils())))
    except ValueError as e:
        return f"the repaired plan does not fit the state: {e}"
    n = graph.num_nodes
    stn = STN(n, graph.constraints(after_start=True))
    return None if stn.consistent else "the repaired plan misses a deadline (TILs)"


def tree_repair(planner="kairos", time_limit: float = 10.0, **kwargs) -> RepairTreeRepairer:
    return RepairTreeRepairer(planner=planner, time_limit=time_limit, **kwargs)


__all__ = ["EstimationModel", "ReactiveMonitor", "Recovery", "RepairTreeRepairer",
           "RepairingTree", "TreeRecord", "build_tree", "default_model", "machine_id",
           "multi_valued", "reused", "tree_repair", "window_features"]
