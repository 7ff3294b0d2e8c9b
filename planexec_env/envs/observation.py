"""The Dict observation of the dispatch environments: fixed sizes, PDDL-derived, padded."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, NamedTuple, Sequence, Tuple

import numpy as np
from gymnasium import spaces

from ..kernels import fill_observation
from ..plans.graph import CAUSAL, DURATION, END, INSTANT, INTERFERENCE, START, Edge
from ..sim.executor import DONE, EXECUTING, PENDING, Executor

NODE_KINDS = (START, END, INSTANT)
STATUSES = (PENDING, EXECUTING, DONE)
assert STATUSES == (0, 1, 2), "fill_observation's status one-hot puts status s in column 4 + s"
#: the label one-hot's order in ``edge_attr`` (columns 1-3)
EDGE_LABELS = (CAUSAL, INTERFERENCE, DURATION)
#: ``edge_attr``'s columns: present, label one-hot (causal, interference, duration),
#: tanh(lb / time_scale), tanh(ub / time_scale), upper bound finite
EDGE_FEATURES = 1 + len(EDGE_LABELS) + 3
#: ``alarms``' columns: the plan's temporal network is inconsistent (an executed time broke
#: a constraint), a replanning trigger was raised since the plan began, one was raised since
#: the last dispatch
ALARMS = ("inconsistent", "triggered", "triggered_recently")


@dataclass(frozen=True)
class ObservationLayout:
    """Sizes shared by every task an env may load (so one policy serves them all).

    Args:
        max_nodes: plan nodes (the plan start included).
        max_props: propositions; max_fluents: numeric fluents; max_deadlines: TILs.
        schemas: the domain's action schemas (one-hot per node).
        robots: max owners (first parameter of an action, one-hot per node).
        time_scale: times are divided by this.
        value_scale: numeric fluents are divided by this.
        max_edges: plan graph edges; 0 (the default) leaves out the plan graph keys
            (``edges``, ``edge_attr``, ``owner``, ``rank``, ``alarms``: the observation is
            then the five-key Dict of earlier versions).
    """

    max_nodes: int
    max_props: int
    max_fluents: int
    max_deadlines: int
    schemas: Sequence[str]
    robots: int
    time_scale: float = 100.0
    value_scale: float = 1000.0
    max_edges: int = 0

    @property
    def node_features(self) -> int:
        # present, kind (3), status (3), failed before, schema one-hot, owner one-hot, probability,
        # earliest-start slack, latest-start slack, duration, mask
        return 1 + 3 + 4 + len(self.schemas) + self.robots + 5

    def space(self) -> spaces.Dict:
        f32 = np.float32
        keys: Dict[str, spaces.Space] = {
            "nodes": spaces.Box(-1.0, 1.0, (self.max_nodes, self.node_features), f32),
            "beliefs": spaces.Box(0.0, 1.0, (self.max_props,), f32),
            "fluents": spaces.Box(-10.0, 10.0, (self.max_fluents,), f32),
            "clock": spaces.Box(0.0, 10.0, (1,), f32),
            "deadlines": spaces.Box(-1.0, 10.0, (self.max_deadlines,), f32),
        }
        if self.max_edges > 0:
            keys["edges"] = spaces.Box(0.0, float(self.max_nodes - 1), (self.max_edges, 2), f32)
            keys["edge_attr"] = spaces.Box(-1.0, 1.0, (self.max_edges, EDGE_FEATURES), f32)
            keys["owner"] = spaces.Box(-1.0, float(max(self.robots - 1, 0)), (self.max_nodes,),
                                       f32)
            keys["rank"] = spaces.Box(0.0, 1.0, (self.max_nodes,), f32)
            keys["alarms"] = spaces.Box(0.0, 1.0, (len(ALARMS),), f32)
        return spaces.Dict(keys)


def _template(layout: ObservationLayout, ex: Executor, owners: List[int],
              schema_ids: List[int]) -> np.ndarray:
    """The per-node features that only change with the plan (cached per plan graph)."""
    g = ex.graph
    L = layout
    feats = np.zeros((L.max_nodes, L.node_features), dtype=np.float32)
    k = min(g.num_nodes, L.max_nodes)
    idx = np.arange(k)
    feats[idx, 0] = 1.0
    kinds = g.kinds[:k]
    for j, kind in enumerate(NODE_KINDS):
        feats[idx, 1 + j] = kinds == kind
    base = 8
    sch = np.asarray(schema_ids[:k])
    valid = sch >= 0
    feats[idx[valid], base + sch[valid]] = 1.0
    base += len(L.schemas)
    own = np.asarray(owners[:k])
    valid = (own >= 0) & (own < L.robots)
    feats[idx[valid], base + own[valid]] = 1.0
    base += L.robots
    feats[idx, base + 3] = np.clip(ex.nominal_durations[:k] / L.time_scale, 0, 1)
    return feats


def kept_edges(edges: Sequence[Edge], max_edges: int) -> List[Edge]:
    """The edges the observation shows: all of them, in the graph's order, when they fit in
    ``max_edges`` rows; otherwise the duration and interference edges first, then the causal
    ones (each in the graph's order), cut at ``max_edges``: causal edges are the ones to
    lose, as the dispatch mask (the adaptable POP) does not read them."""
    edges = list(edges)
    if len(edges) <= max_edges:
        return edges
    return ([e for e in edges if e.label != CAUSAL] + [e for e in edges if e.label == CAUSAL]
            )[:max_edges]


def _edge_template(layout: ObservationLayout, ex: Executor, owners: List[int]) -> np.ndarray:
    """``edges``, ``edge_attr`` and ``owner`` of the plan graph, flat (they only change with
    the plan)."""
    L = layout
    edges = np.zeros((L.max_edges, 2), dtype=np.float32)
    attr = np.zeros((L.max_edges, EDGE_FEATURES), dtype=np.float32)
    kept = kept_edges(ex.graph.edges, L.max_edges)
    if kept:
        k = len(kept)
        edges[:k, 0] = [e.source for e in kept]
        edges[:k, 1] = [e.target for e in kept]
        lb = np.array([e.lb for e in kept], dtype=np.float64)
        ub = np.array([e.ub for e in kept], dtype=np.float64)
        attr[:k, 0] = 1.0
        attr[np.arange(k), 1 + np.array([EDGE_LABELS.index(e.label) for e in kept])] = 1.0
        attr[:k, 4] = np.tanh(lb / L.time_scale)
        attr[:k, 5] = np.tanh(ub / L.time_scale)
        attr[:k, 6] = np.isfinite(ub)
    owner = np.full(L.max_nodes, -1.0, dtype=np.float32)
    own = np.asarray(owners[:L.max_nodes], dtype=np.float32)
    owner[:len(own)] = np.where((own >= 0) & (own < L.robots), own, -1.0)
    return np.concatenate([edges.ravel(), attr.ravel(), owner])


def _flat_template(layout: ObservationLayout, ex: Executor, owners: List[int],
                   schema_ids: List[int]) -> np.ndarray:
    """The whole observation as one float32 vector (nodes, beliefs, fluents, clock,
    deadlines, then, with ``max_edges``, edges, edge_attr and owner) holding what only
    changes with the plan; a step copies it once and views it."""
    L = layout
    parts = [_template(layout, ex, owners, schema_ids).ravel(),
             np.zeros(L.max_props + L.max_fluents + 1, dtype=np.float32),
             np.full(L.max_deadlines, -1.0, dtype=np.float32)]
    if L.max_edges > 0:
        parts.append(_edge_template(layout, ex, owners))
    return np.concatenate(parts)


class _Template(NamedTuple):
    """What one plan graph's observations share: the flat template, the TIL times, where
    beliefs, fluents and the clock start in it, the first per-step node column, the node
    block's shape and where the deadlines end (the edge keys follow)."""

    graph: object
    flat: np.ndarray
    til_times: np.ndarray
    beliefs_at: int
    fluents_at: int
    clock_at: int
    base: int
    node_shape: Tuple[int, int]
    deadlines_end: int


def build_observation(layout: ObservationLayout, ex: Executor, mask: np.ndarray,
                      owners: List[int], schema_ids: List[int]) -> dict:
    """The observation of the executor's current state; ``mask`` is the action mask (its
    first ``max_nodes`` entries are the nodes'). The arrays are views of one fresh buffer
    (the edge keys' part of it a copy of the plan's template)."""
    g = ex.graph
    L = layout
    cached = ex.observation_cache
    if cached is None or cached.graph is not g:
        til_times = np.array([t.time for t in ex.task.tils[:L.max_deadlines]], dtype=np.float64)
        a = L.max_nodes * L.node_features
        c = a + L.max_props + L.max_fluents
        cached = _Template(g, _flat_template(layout, ex, owners, schema_ids), til_times, a,
                           a + L.max_props, c, 8 + len(L.schemas) + L.robots,
                           (L.max_nodes, L.node_features), c + 1 + L.max_deadlines)
        ex.observation_cache = cached
    _, template, til_times, a, b, c, base, shape, d = cached
    buf = template.copy()
    now = ex.world.time
    fill_observation(buf[:d], shape[1], base, a, b, c, ex.status, ex.failed_attempts, g.kinds,
                     END, ex.probabilities(), ex.stn.d, mask, ex.belief.rho, ex.world.values,
                     til_times, now - ex.offset, now, L.time_scale, L.value_scale)
    out = {"nodes": buf[:a].reshape(shape), "beliefs": buf[a:b], "fluents": buf[b:c],
           "clock": buf[c:c + 1], "deadlines": buf[c + 1:d]}
    if L.max_edges > 0:
        e = d + 2 * L.max_edges
        f = e + EDGE_FEATURES * L.max_edges
        out["edges"] = buf[d:e].reshape(L.max_edges, 2)
        out["edge_attr"] = buf[e:f].reshape(L.max_edges, EDGE_FEATURES)
        out["owner"] = buf[f:]
        out["rank"] = expected_rank(ex, L.max_nodes)
        out["alarms"] = np.array([not ex.stn.consistent, bool(ex.triggers),
                                  ex.has_recent_triggers], dtype=np.float32)
    return out


def expected_rank(ex: Executor, max_nodes: int) -> np.ndarray:
    """``1 / (1 + k)`` for the node that comes k-th by expected time among the nodes not
    done, in the order of :meth:`Executor.tie_rank` (expected times from now, starts before
    ends at equal times, then the plan's schedule); 0 for done nodes and padding."""
    out = np.zeros(max_nodes, dtype=np.float32)
    order = np.argsort(np.asarray(ex.tie_rank(), dtype=np.int64), kind="stable")
    order = order[ex.status[order] != DONE]
    position = np.arange(len(order))
    shown = order < max_nodes
    out[order[shown]] = 1.0 / (1.0 + position[shown])
    return out
