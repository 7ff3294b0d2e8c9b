"""The Dict observation of the dispatch environments: fixed sizes, PDDL-derived, padded."""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, NamedTuple, Sequence, Tuple

import numpy as np
from gymnasium import spaces

from ..kernels import fill_observation
from ..plans.graph import END, INSTANT, START
from ..sim.executor import DONE, EXECUTING, PENDING, Executor

NODE_KINDS = (START, END, INSTANT)
STATUSES = (PENDING, EXECUTING, DONE)
assert STATUSES == (0, 1, 2), "fill_observation's status one-hot puts status s in column 4 + s"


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
    """

    max_nodes: int
    max_props: int
    max_fluents: int
    max_deadlines: int
    schemas: Sequence[str]
    robots: int
    time_scale: float = 100.0
    value_scale: float = 1000.0

    @property
    def node_features(self) -> int:
        # present, kind (3), status (3), failed before, schema one-hot, owner one-hot, probability,
        # earliest-start slack, latest-start slack, duration, mask
        return 1 + 3 + 4 + len(self.schemas) + self.robots + 5

    def space(self) -> spaces.Dict:
        f32 = np.float32
        return spaces.Dict({
            "nodes": spaces.Box(-1.0, 1.0, (self.max_nodes, self.node_features), f32),
            "beliefs": spaces.Box(0.0, 1.0, (self.max_props,), f32),
            "fluents": spaces.Box(-10.0, 10.0, (self.max_fluents,), f32),
            "clock": spaces.Box(0.0, 10.0, (1,), f32),
            "deadlines": spaces.Box(-1.0, 10.0, (self.max_deadlines,), f32),
        })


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


def _flat_template(layout: ObservationLayout, ex: Executor, owners: List[int],
                   schema_ids: List[int]) -> np.ndarray:
    """The whole observation as one float32 vector (nodes, beliefs, fluents, clock,
    deadlines) holding what only changes with the plan; a step copies it once and views it."""
    L = layout
    return np.concatenate([_template(layout, ex, owners, schema_ids).ravel(),
                           np.zeros(L.max_props + L.max_fluents + 1, dtype=np.float32),
                           np.full(L.max_deadlines, -1.0, dtype=np.float32)])


class _Template(NamedTuple):
    """What one plan graph's observations share: the flat template, the TIL times, where
    beliefs, fluents and the clock start in it, the first per-step node column and the node
    block's shape."""

    graph: object
    flat: np.ndarray
    til_times: np.ndarray
    beliefs_at: int
    fluents_at: int
    clock_at: int
    base: int
    node_shape: Tuple[int, int]


def build_observation(layout: ObservationLayout, ex: Executor, mask: np.ndarray,
                      owners: List[int], schema_ids: List[int]) -> dict:
    """The observation of the executor's current state; ``mask`` is the action mask (its
    first ``max_nodes`` entries are the nodes'). The five arrays are views of one fresh
    buffer."""
    g = ex.graph
    L = layout
    cached = getattr(ex, "_observation_template", None)
    if cached is None or cached.graph is not g:
        til_times = np.array([t.time for t in ex.task.tils[:L.max_deadlines]], dtype=np.float64)
        a = L.max_nodes * L.node_features
        cached = _Template(g, _flat_template(layout, ex, owners, schema_ids), til_times, a,
                           a + L.max_props, a + L.max_props + L.max_fluents,
                           8 + len(L.schemas) + L.robots, (L.max_nodes, L.node_features))
        ex._observation_template = cached
    _, template, til_times, a, b, c, base, shape = cached
    buf = template.copy()
    now = ex.world.time
    fill_observation(buf, shape[1], base, a, b, c, ex.status, ex.failed_attempts, g.kinds,
                     END, ex.probabilities(), ex.stn.d, mask, ex.belief.rho, ex.world.values,
                     til_times, now - ex.offset, now, L.time_scale, L.value_scale)
    return {"nodes": buf[:a].reshape(shape), "beliefs": buf[a:b], "fluents": buf[b:c],
            "clock": buf[c:c + 1], "deadlines": buf[c + 1:]}
