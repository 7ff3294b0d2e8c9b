"""Temporal relaxed reachability: a proof, without search, that deadlines cannot be met.

Deletes, negative and numeric conditions are ignored and every action takes its shortest
duration, so a goal that cannot be reached here cannot be reached at all. The one thing kept
is what timed initial literals do to the propositions no action adds ("window"
propositions, e.g. ``delivery_destination`` in Robot Delivery): those hold only in the
intervals their initial value and the TILs give, so an action that needs one must start,
run or end inside such an interval. A deadline that has passed, or that the shortest
schedule cannot beat, shows up as a goal no relaxed schedule reaches.

The earliest times are computed by a Dijkstra-style sweep over the propositions (Knuth's
generalisation to AND-nodes: an action's earliest start is a monotone function, never
below, of its conditions' earliest times), in O(conditions log propositions).
"""

from __future__ import annotations

import heapq
import math
from typing import AbstractSet, Dict, List, Optional, Sequence, Set, Tuple

import numpy as np

from .expressions import fluents_of
from .model import Task, bits_of, derived

Window = List[Tuple[float, float]]  # closed intervals in which a window proposition holds


def _windows(props: int, tils: Sequence[Tuple[float, int, bool]],
             window_props: AbstractSet[int]) -> Dict[int, Window]:
    """The intervals (relative to now) in which each window proposition holds."""
    out: Dict[int, Window] = {}
    for p in window_props:
        holds, since, spans = bool(props >> p & 1), 0.0, []
        for t, q, value in sorted((t, q, v) for t, q, v in tils if q == p):
            if value and not holds:
                holds, since = True, t
            elif not value and holds:
                spans.append((since, t))
                holds = False
        if holds:
            spans.append((since, math.inf))
        out[p] = spans
    return out


def _inside(spans: Window, lo: float, hi: float) -> bool:
    return any(a <= lo and hi <= b for a, b in spans)


def _earliest_start(ready: float, duration: float, at_start: List[Window],
                    over_all: List[Window], at_end: List[Window]) -> float:
    """The earliest start >= ``ready`` at which the window conditions hold (inf if none)."""
    candidates = {ready}
    for spans in at_start + over_all:
        candidates.update(a for a, _ in spans if a > ready)
    for spans in at_end:
        candidates.update(a - duration for a, _ in spans if a - duration > ready)
    for s in sorted(candidates):
        if all(_inside(w, s, s) for w in at_start) and \
                all(_inside(w, s, s + duration) for w in over_all) and \
                all(_inside(w, s + duration, s + duration) for w in at_end):
            return s
    return math.inf


class _Actions:
    """What the sweep needs of a task's actions, computed once per task: conditions (start,
    over all, end), adds (start, end), and the shortest duration (None when it depends on
    fluents that actions change: 0 is used then)."""

    def __init__(self, task: Task):
        self.adders: Set[int] = set()
        self.rows = []
        for a in task.actions:
            end = a.end
            row = (frozenset(a.start.pre_pos.tolist()), frozenset(a.inv_pos.tolist()),
                   frozenset(end.pre_pos.tolist()) if end is not None else frozenset(),
                   tuple(a.start.add.tolist()), tuple(end.add.tolist()) if end else (),
                   self._duration(a))
            self.rows.append(row)
            self.adders.update(row[3] + row[4])
        self.conditions = [r[0] | r[1] | r[2] for r in self.rows]

    @staticmethod
    def _duration(action) -> float:
        if not action.durative:
            return 0.0
        if any(fluents_of(e) for e in action.duration_exprs or ()):
            return 0.0
        return max(0.0, float(action.duration_bounds(np.zeros(0))[0]))

    @classmethod
    def of(cls, task: Task) -> "_Actions":
        return derived(task, "_reachability", cls)


def unreachable_goals(task: Task, props: int, values, tils: Sequence[Tuple[float, int, bool]]
                      ) -> Optional[str]:
    """Why the goal cannot be reached from (``props``, ``values``) now with the future
    ``tils`` (``(time relative to now, proposition, value)``), or None when this relaxation
    cannot tell (the goal may be reachable)."""
    static = _Actions.of(task)
    window_props = frozenset(p for _, p, _ in tils) - static.adders
    windows = _windows(props, tils, window_props)

    est = [math.inf] * task.num_props
    for p in bits_of(props):
        est[p] = 0.0
    for t, p, value in tils:
        if value and p not in window_props:
            est[p] = min(est[p], t)
    for p in window_props:
        est[p] = windows[p][0][0] if windows[p] else math.inf

    # per action: the non-window conditions it waits for, and its window conditions by part
    waits: List[Tuple[int, ...]] = []
    parts = []
    users: Dict[int, List[int]] = {}
    no_windows: Tuple[List[Window], List[Window], List[Window]] = ([], [], [])
    for i, (row, conditions) in enumerate(zip(static.rows, static.conditions)):
        if conditions & window_props:
            plain = tuple(conditions - window_props)
            parts.append(tuple([windows[p] for p in sorted(part & window_props)]
                               for part in row[:3]))
        else:
            plain = tuple(conditions)
            parts.append(no_windows)
        waits.append(plain)
        for p in plain:
            users.setdefault(p, []).append(i)
    missing = [len(w) for w in waits]

    queue = [(t, p) for p, t in enumerate(est) if t < math.inf and p not in window_props]
    heapq.heapify(queue)
    done = set()

    def fire(i: int) -> None:
        _, _, _, start_adds, end_adds, duration = static.rows[i]
        ready = max([est[p] for p in waits[i]], default=0.0)
        s = _earliest_start(ready, duration, *parts[i]) if parts[i] is not no_windows \
            else ready
        if math.isinf(s):
            return
        for adds, t in ((start_adds, s), (end_adds, s + duration)):
            for p in adds:
                if t < est[p]:
                    est[p] = t
                    heapq.heappush(queue, (t, p))

    for i, w in enumerate(waits):
        if not w:
            fire(i)
    while queue:
        t, p = heapq.heappop(queue)
        if p in done or t > est[p]:
            continue
        done.add(p)
        for i in users.get(p, ()):
            missing[i] -= 1
            if missing[i] == 0:
                fire(i)

    lost = [task.propositions[p] for p in task.goal_pos.tolist() if math.isinf(est[p])]
    if lost:
        return ("no relaxed schedule reaches " + " ".join(lost[:3])
                + (f" and {len(lost) - 3} more" if len(lost) > 3 else "")
                + (" before the timed initial literals take away what it needs" if tils
                   else "") + " (deletes ignored, shortest durations)")
    return None
