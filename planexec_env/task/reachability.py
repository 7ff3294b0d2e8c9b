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

Two stronger tests follow when that one proves nothing, both sound for the same reason (each
only raises lower bounds that every plan respects), and both built on temporal "at most one"
groups (:mod:`planexec_env.task.temporal_groups`, e.g. ``(robot_at r0 *)``):

- *pairs*: an action that needs at once a proposition made only by actions that hold a group
  member ``m`` over all, and another member ``f``, cannot start before that producer ends
  plus the shortest way from ``m`` to ``f`` (a robot loads at a machine, then drives to the
  destination; the relaxation has it at both at once);
- *competing goals*: achievers that use up a proposition true now (an order carried) and
  cannot end in time once it must be produced again serve one goal each (one load, two
  deliveries), checked by a matching of goals to those propositions.

On the Robot Delivery running example the relaxation alone proves deadlines before 49 lost,
with the pairs every deadline before 63, the makespan of the optimal plan.
"""

from __future__ import annotations

import heapq
import math
from typing import AbstractSet, Dict, FrozenSet, Iterable, List, Optional, Sequence, Set, Tuple

import numpy as np

from .expressions import fluents_of
from .model import Task, bits_of, derived
from .temporal_groups import temporal_groups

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
        self.num_props = task.num_props
        self.rows = []
        self.start_deletes: List[FrozenSet[int]] = []
        self.deletes: List[FrozenSet[int]] = []
        self.producers: Dict[int, List[int]] = {}
        for a in task.actions:
            end = a.end
            row = (frozenset(a.start.pre_pos.tolist()), frozenset(a.inv_pos.tolist()),
                   frozenset(end.pre_pos.tolist()) if end is not None else frozenset(),
                   tuple(a.start.add.tolist()), tuple(end.add.tolist()) if end else (),
                   self._duration(a))
            self.rows.append(row)
            self.adders.update(row[3] + row[4])
            for p in set(row[3] + row[4]):
                self.producers.setdefault(p, []).append(len(self.rows) - 1)
            self.start_deletes.append(frozenset(a.start.delete.tolist()))
            self.deletes.append(self.start_deletes[-1] | (
                frozenset(end.delete.tolist()) if end is not None else frozenset()))
        self.conditions = [r[0] | r[1] | r[2] for r in self.rows]
        self._moves: Dict[FrozenSet[int], List[Tuple[int, int, float, FrozenSet[int]]]] = {}

    def token_moves(self, group: FrozenSet[int]) -> List[Tuple[int, int, float, FrozenSet[int]]]:
        """The actions that move ``group``'s token from one member ``x`` to another ``y``:
        ``(x, y, shortest time from start to the add, the other conditions)``."""
        if group not in self._moves:
            moves = []
            for i, row in enumerate(self.rows):
                source = group.intersection(row[0])
                target = group.intersection(row[3] + row[4])
                if len(source) == 1 and len(target) == 1 and source != target:
                    (x,), (y,) = source, target
                    moves.append((x, y, 0.0 if y in row[3] else row[5],
                                  self.conditions[i] - group))
            self._moves[group] = moves
        return self._moves[group]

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


class _Layout:
    """What every relaxed schedule from one state shares: per action, the conditions it waits
    for (``waits``) and its window conditions by part (``parts``), and who waits for each
    proposition (``users``)."""

    def __init__(self, static: _Actions, windows: Dict[int, Window]):
        self.static, self.windows = static, windows
        window_props = frozenset(windows)
        self.waits: List[Tuple[int, ...]] = []
        self.parts: List[Tuple[List[Window], List[Window], List[Window]]] = []
        self.users: Dict[int, List[int]] = {}
        for i, (row, conditions) in enumerate(zip(static.rows, static.conditions)):
            if conditions & window_props:
                plain = tuple(conditions - window_props)
                self.parts.append(tuple([windows[p] for p in sorted(part & window_props)]
                                        for part in row[:3]))  # type: ignore[arg-type]
            else:
                plain = tuple(conditions)
                self.parts.append(_NO_WINDOWS)
            self.waits.append(plain)
            for p in plain:
                self.users.setdefault(p, []).append(i)


class _Schedule:
    """One relaxed schedule from a state: the earliest time of each proposition (``est``) and
    the earliest start of each action (``starts``; inf when it never starts), no action
    starting before its ``not_before``."""

    def __init__(self, layout: _Layout, initial: Iterable[int], til_adds: Dict[int, float],
                 not_before: Optional[Sequence[float]] = None):
        static, windows = layout.static, layout.windows
        self.static, self.layout = static, layout
        est = [math.inf] * static.num_props
        for p in initial:
            est[p] = 0.0
        for p, t in til_adds.items():
            est[p] = min(est[p], t)
        for p in windows:
            est[p] = windows[p][0][0] if windows[p] else math.inf
        users = layout.users
        missing = [len(w) for w in layout.waits]
        starts = [math.inf] * len(static.rows)
        self.est, self.starts, self.not_before = est, starts, not_before

        queue = [(t, p) for p, t in enumerate(est) if t < math.inf and p not in windows]
        heapq.heapify(queue)
        done = set()

        def fire(i: int) -> None:
            _, _, _, start_adds, end_adds, duration = static.rows[i]
            s = self.start_from(i, self.ready(i))
            if math.isinf(s):
                return
            starts[i] = s
            for adds, t in ((start_adds, s), (end_adds, s + duration)):
                for p in adds:
                    if t < est[p]:
                        est[p] = t
                        heapq.heappush(queue, (t, p))

        for i, w in enumerate(layout.waits):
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

    def ready(self, i: int) -> float:
        ready = max([self.est[p] for p in self.layout.waits[i]], default=0.0)
        return ready if self.not_before is None else max(ready, self.not_before[i])

    def start_from(self, i: int, ready: float) -> float:
        """Action ``i``'s earliest start at or after ``ready`` (inf when no window allows)."""
        parts = self.layout.parts[i]
        if parts is _NO_WINDOWS:
            return ready
        return _earliest_start(ready, self.static.rows[i][5], *parts)

    def add_time(self, i: int, p: int) -> float:
        """When action ``i`` adds ``p`` at the earliest (inf when it never starts)."""
        _, _, _, start_adds, _, duration = self.static.rows[i]
        return self.starts[i] if p in start_adds else self.starts[i] + duration


_NO_WINDOWS: Tuple[List[Window], List[Window], List[Window]] = ([], [], [])


def unreachable_goals(task: Task, props: int, values, tils: Sequence[Tuple[float, int, bool]],
                      strong: bool = True) -> Optional[str]:
    """Why the goal cannot be reached from (``props``, ``values``) now with the future
    ``tils`` (``(time relative to now, proposition, value)``), or None when these relaxations
    cannot tell (the goal may be reachable).

    The relaxed schedule first; then (``strong``) the same schedule where an action waits
    until the propositions it needs at once can hold together (:func:`_pair_bounds`), and a
    count of the goals that compete for one consumable proposition
    (:func:`_competing_goals`)."""
    loss = goal_loss(task, props, values, tils, strong)
    return None if loss is None else loss[1]


def goal_loss(task: Task, props: int, values, tils: Sequence[Tuple[float, int, bool]],
              strong: bool = True) -> Optional[Tuple[Tuple[int, ...], str]]:
    """As :func:`unreachable_goals`, with the goal propositions the proof is about: ``(goals,
    why)``, or None."""
    static = _Actions.of(task)
    til_props = frozenset(p for _, p, _ in tils)
    window_props = til_props - static.adders
    windows = _windows(props, tils, window_props)
    til_adds: Dict[int, float] = {}
    for t, p, value in tils:
        if value and p not in window_props:
            til_adds[p] = min(til_adds.get(p, math.inf), t)
    initial = bits_of(props)
    layout = _Layout(static, windows)
    schedule = _Schedule(layout, initial, til_adds)
    open_goals = [p for p in task.goal_pos.tolist() if not props >> p & 1]
    lost = [p for p in open_goals if math.isinf(schedule.est[p])]
    if lost:
        return tuple(lost), _lost_text(task, lost, "no relaxed schedule reaches ", tils)
    if not strong:
        return None
    groups = temporal_groups(task, props, til_props)
    for _ in range(3 if windows else 0):  # without windows every start is reached anyway
        bounds = _pair_bounds(static, schedule, props, til_adds, groups)
        if bounds is None:
            break
        schedule = _Schedule(layout, initial, til_adds, bounds)
        lost = [p for p in open_goals if math.isinf(schedule.est[p])]
        if lost:
            return tuple(lost), _lost_text(
                task, lost, "no relaxed schedule reaches ", tils,
                " once an action waits until what it needs at once can hold"
                " together (one member of each at-most-one group at a time)")
    return _competing_goals(task, static, schedule, props, open_goals, til_adds, groups)


def _lost_text(task: Task, lost: Sequence[int], head: str, tils, tail: str = "") -> str:
    names = [task.propositions[p] for p in lost]
    return (head + " ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3
                                          else "")
            + (" before the timed initial literals take away what it needs" if tils else "")
            + tail + " (deletes ignored, shortest durations)")


def _pair_bounds(static: _Actions, schedule: _Schedule, props: int,
                 til_adds: Dict[int, float], groups: Sequence[FrozenSet[int]]
                 ) -> Optional[List[float]]:
    """Later earliest starts, where an action needs at its start a proposition ``f1`` that
    only actions holding a group member ``m`` over all add (at their end), and another
    member ``f2`` of that group: ``f2`` can only come after ``f1``'s producer ends, reached
    from ``m`` (a robot loads at a machine, then drives to the destination); the time from
    ``m`` to ``f2`` is :func:`_member_distances`'. None when no start moves."""
    group_of: Dict[int, List[FrozenSet[int]]] = {}
    for group in groups:
        for p in group:
            group_of.setdefault(p, []).append(group)
    if not group_of:
        return None
    distances: Dict[Tuple[FrozenSet[int], int], Dict[int, float]] = {}

    def distance(group: FrozenSet[int], m: int, f2: int) -> float:
        if (group, m) not in distances:
            distances[(group, m)] = _member_distances(static, schedule, group, m)
        return distances[(group, m)].get(f2, math.inf)

    bounds = list(schedule.not_before) if schedule.not_before is not None \
        else [0.0] * len(static.rows)
    moved = False
    for i, row in enumerate(static.rows):
        if math.isinf(schedule.starts[i]):
            continue
        needs = row[0]
        for f1 in needs:
            if props >> f1 & 1 or f1 in til_adds or f1 in schedule.layout.windows:
                continue  # true now, or given by a TIL: no producer needed
            producers = [b for b in static.producers.get(f1, ())
                         if schedule.starts[b] < math.inf]
            if any(f1 in static.rows[b][3] for b in producers):
                continue  # added at a start: the producer need not have ended
            for f2 in needs:
                for group in group_of.get(f2, ()) if f2 != f1 else ():
                    best = math.inf
                    for b in producers:
                        held = group & static.rows[b][1]
                        if len(held) != 1:
                            best = -math.inf
                            break
                        (m,) = held
                        best = min(best, schedule.starts[b] + static.rows[b][5]
                                   + distance(group, m, f2))
                    if best > bounds[i] + 1e-9:
                        bounds[i] = best
                        moved = True
    return bounds if moved else None


def _member_distances(static: _Actions, schedule: _Schedule, group: FrozenSet[int],
                      m: int) -> Dict[int, float]:
    """The shortest time from holding ``m`` to holding each other member of ``group``: a
    shortest path over the actions that move the group's token (each needs one member at its
    start and adds another), their shortest durations as lengths (0 for an add at the start),
    those with a condition this schedule never reaches left out. Every other condition is
    taken as met, so no plan gets from ``m`` to a member sooner."""
    edges: Dict[int, List[Tuple[int, float]]] = {}
    for x, y, length, others in static.token_moves(group):
        if not any(math.isinf(schedule.est[p]) for p in others
                   if p not in schedule.layout.windows):
            edges.setdefault(x, []).append((y, length))
    best = {m: 0.0}
    queue = [(0.0, m)]
    while queue:
        d, x = heapq.heappop(queue)
        if d > best[x]:
            continue
        for y, w in edges.get(x, ()):
            if d + w < best.get(y, math.inf):
                best[y] = d + w
                heapq.heappush(queue, (d + w, y))
    return best


def _competing_goals(task: Task, static: _Actions, schedule: _Schedule, props: int,
                     open_goals: Sequence[int], til_adds: Dict[int, float],
                     groups: Sequence[FrozenSet[int]]) -> Optional[Tuple[Tuple[int, ...], str]]:
    """The goals and why they cannot all be reached when several can only be reached in time by
    actions that use up one proposition true now (``(carrying_order r1)``: two deliveries of
    one load), or None.

    An achiever *uses up* ``c`` when it needs ``c`` at its start and deletes it; it is
    *bound* to ``c`` when it cannot end in time once ``c`` must first be produced again (by
    an action, or a TIL). Two achievers bound to ``c`` cannot share it when both delete it at
    their start, or when they hold different members of one temporal group over all (one
    robot in two places), so they cannot overlap: the later one needs ``c`` produced again.
    Then at most one goal per such ``c`` can be reached by an achiever bound to it; a goal
    whose every achiever is bound needs a ``c`` of its own, and a maximum matching of goals to
    those propositions tells whether each can have one."""
    open_set = set(open_goals)
    starts = schedule.starts

    def produced_again(c: int) -> float:
        reopens = [a for a, _ in schedule.layout.windows.get(c, ()) if a > 0]
        return min([til_adds.get(c, math.inf)] + reopens
                   + [schedule.add_time(b, c) for b in static.producers.get(c, ())
                      if starts[b] < math.inf])

    bound: Dict[int, List[int]] = {}
    achievers: Dict[int, List[int]] = {}
    again: Dict[int, float] = {}
    for g in open_goals:
        achievers[g] = [a for a in static.producers.get(g, ()) if starts[a] < math.inf]
        for a in achievers[g]:
            row = static.rows[a]
            adds = set(row[3]) | set(row[4])
            if len(open_set & adds) > 1:
                continue
            for c in row[0]:
                if not props >> c & 1 or c in adds or c not in static.deletes[a]:
                    continue
                if c not in again:
                    again[c] = produced_again(c)
                if math.isinf(schedule.start_from(a, max(schedule.ready(a), again[c]))):
                    bound.setdefault(c, []).append(a)
    shared = {c for c, members in bound.items()
              if all(_exclusive(static, x, y, c, groups)
                     for k, x in enumerate(members) for y in members[k + 1:])}
    needs: Dict[int, Set[int]] = {}
    for g in open_goals:
        if g in til_adds or g in schedule.layout.windows:
            continue  # a TIL may give it: no achiever needed
        slots: Set[int] = set()
        for a in achievers[g]:
            own = [c for c in shared if a in bound[c]]
            if not own:
                break
            slots.update(own)
        else:
            needs[g] = slots
    if len(needs) < 2 or _matching_size(needs) == len(needs):
        return None
    goals = " ".join(task.propositions[g] for g in needs)
    uses = " ".join(sorted({task.propositions[c] for s in needs.values() for c in s}))
    return tuple(needs), (f"the goals {goals} can only be reached in time by actions that use "
                          f"up {uses}, and each of those serves one goal before it can be "
                          "produced again (otherwise deletes ignored, shortest durations)")


def _exclusive(static: _Actions, x: int, y: int, c: int,
               groups: Sequence[FrozenSet[int]]) -> bool:
    """Whether achievers ``x`` and ``y``, which both use up ``c``, cannot both use one
    instance of it."""
    if c in static.start_deletes[x] and c in static.start_deletes[y]:
        return True
    if static.rows[x][5] <= 0 or static.rows[y][5] <= 0:
        return False
    for group in groups:
        hx, hy = group & static.rows[x][1], group & static.rows[y][1]
        if len(hx) == 1 and len(hy) == 1 and hx != hy:
            return True
    return False


def _matching_size(options: Dict[int, Set[int]]) -> int:
    """The size of a maximum matching of keys to one of their options each (Kuhn)."""
    owner: Dict[int, int] = {}

    def place(key: int, seen: Set[int]) -> bool:
        for slot in options[key]:
            if slot in seen:
                continue
            seen.add(slot)
            if slot not in owner or place(owner[slot], seen):
                owner[slot] = key
                return True
        return False

    return sum(place(key, set()) for key in options)
