"""The ground truth: state, clock, running actions and a discrete-event queue.

Pure transition logic on the compiled Task (no unified-planning objects); all randomness
from the ``rng`` it is given (the env's ``np_random``).

Semantics:

- Starting an action checks its at-start conditions, and its over-all conditions not achieved
  by its own start effects, in the ground truth; if they do not hold the action fails at once
  and has no effect. Otherwise the start effects apply, the actual duration is the nominal
  duration times a sample of the action's duration model, and whether it will fail is drawn.
- While it runs, its over-all conditions are checked after every change; a violation aborts
  it (a failure, no end effects).
- At its end, its at-end conditions are checked; the end effects apply unless it was drawn to
  fail or they do not hold.
- A failed or aborted action has no propositional effect: the facts its start changed are
  restored (a robot whose move fails is still where it started); numeric effects already
  spent (battery) stay spent.
- TILs happen at their times (deadlines really remove destinations). Exogenous events are
  competing exponential clocks, one per enabled ground event, resampled after every change
  (exact, by memorylessness).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import Dict, List, NamedTuple, Optional, Tuple, cast

import numpy as np

from ..task.expressions import holds
from ..task.model import Task, TimedLiteral, bitset
from .ground import GroundModel


@dataclass(slots=True)
class Running:
    action: int
    start_time: float
    end_time: float
    will_fail: bool
    undo_add: int = 0      # facts the start deleted (restored on failure)
    undo_delete: int = 0   # facts the start added (removed on failure)
    redirect: Optional[tuple] = None  # (add_bits, delete_bits) replacing the end (bail-out)
    nominal: float = 0.0   # its nominal duration (the duration model's multiplier scales it)


def _copy_running(r: Running) -> Running:
    return Running(r.action, r.start_time, r.end_time, r.will_fail, r.undo_add, r.undo_delete,
                   r.redirect, r.nominal)


@dataclass(frozen=True, slots=True)
class WorldState:
    """What :meth:`World.snapshot` keeps: the true facts and fluents, the clock, the running
    actions (copies), the TILs and how many have happened, and the next exogenous event drawn.
    Opaque: pass it to :meth:`World.restore`."""

    props: int
    values: np.ndarray
    time: float
    running: Tuple[Running, ...]
    tils: Tuple[TimedLiteral, ...]
    til: int
    next_exogenous: Optional[tuple]
    keyed: Optional[Tuple[int, ...]] = None
    starts: Tuple[Tuple[int, int], ...] = ()
    arrivals: Tuple[Tuple[int, Tuple[float, int]], ...] = ()
    key_time: float = 0.0


class KeyedDraws(random.Random):
    """The draws of one keyed action start (:meth:`World.key_draws`), with the
    ``numpy.random.Generator`` methods the duration and failure models call. Seeded by the
    hash of a tuple of ints (deterministic in every process: only str and bytes hashes are
    salted), it costs a few microseconds, where a keyed numpy generator costs about 40."""

    def normal(self, loc: float = 0.0, scale: float = 1.0) -> float:
        return self.gauss(loc, scale)


class WorldEvent(NamedTuple):
    """Something that happened: kind is ``start``, ``end``, ``failure``, ``til`` or
    ``exogenous`` (an immutable record; a named tuple because steps make many)."""

    time: float
    kind: str
    action: int = -1
    prop: int = -1
    value: bool = False
    reason: str = ""


class World:
    """Ground truth of one episode.

    Args:
        task: the compiled task.
        model: the ground stochastic model.
        rng: a ``numpy.random.Generator``.
    """

    def __init__(self, task: Task, model: GroundModel, rng: np.random.Generator):
        self.task, self.model, self.rng = task, model, rng
        self.props = task.init_bits()
        self.values = task.init_values.copy()
        self.time = 0.0
        self.running: Dict[int, Running] = {}
        self.tils = list(task.tils)   # the task's, and any scheduled later (schedule_til)
        self._til = 0
        self._inv = [(bitset(a.inv_pos), bitset(a.inv_neg)) for a in task.actions]
        self._next_exogenous: Optional[tuple] = None
        #: keyed draws (:meth:`key_draws`): the key, and the starts of each action so far
        self._keyed: Optional[Tuple[int, ...]] = None
        self._starts: Dict[int, int] = {}
        self._arrivals: Dict[int, Tuple[float, int]] = {}  # event -> (next arrival, index)
        self._key_time = 0.0
        self._event_index = {id(e): i for i, e in enumerate(model.events)}
        self._resample_exogenous()

    # --- queries ------------------------------------------------------------------------------

    def conditions_hold(self, snap, extra_pos: int = 0, extra_neg: int = 0, extra_num=()) -> bool:
        pos = snap.pre_pos_bits | extra_pos
        neg = snap.pre_neg_bits | extra_neg
        if (self.props & pos) != pos or self.props & neg:
            return False
        values = self.values
        return (not snap.num_pre or all(holds(c, values) for c in snap.num_pre)) and \
            (not extra_num or all(holds(c, values) for c in extra_num))

    def invariant_bits(self, a: int):
        """``(pos, neg)`` bitsets of ground action ``a``'s over-all conditions."""
        return self._inv[a]

    def invariant_holds(self, a: int) -> bool:
        pos, neg = self._inv[a]
        if (self.props & pos) != pos or self.props & neg:
            return False
        inv_num = self.task.actions[a].inv_num
        return not inv_num or all(holds(c, self.values) for c in inv_num)

    def goal_reached(self) -> bool:
        return self.task.goal_reached(self.props, self.values)

    def next_event_time(self) -> float:
        t = math.inf if self._next_exogenous is None else self._next_exogenous[0]
        if self._til < len(self.tils) and self.tils[self._til].time < t:
            t = self.tils[self._til].time
        for r in self.running.values():
            if r.end_time < t:
                t = r.end_time
        return t

    def future_tils(self):
        """``(time, prop, value)`` of the TILs still to happen (absolute times)."""
        return [(t.time, t.prop, t.value) for t in self.tils[self._til:]]

    # --- snapshots ----------------------------------------------------------------------------

    def snapshot(self) -> WorldState:
        """The world's state, copied (the task, model and generator are not part of it: the
        generator's state is the executor's to keep)."""
        return WorldState(self.props, self.values.copy(), self.time,
                          tuple(_copy_running(r) for r in self.running.values()),
                          tuple(self.tils), self._til, self._next_exogenous, self._keyed,
                          tuple(self._starts.items()), tuple(self._arrivals.items()),
                          self._key_time)

    def restore(self, state: WorldState) -> None:
        """Puts the world back in ``state`` (copied again: the snapshot stays as it was)."""
        self.props = state.props
        self.values = state.values.copy()
        self.time = state.time
        self.running = {r.action: _copy_running(r) for r in state.running}
        self.tils = list(state.tils)
        self._til = state.til
        self._next_exogenous = state.next_exogenous
        self._keyed = state.keyed
        self._starts = dict(state.starts)
        self._arrivals = dict(state.arrivals)
        self._key_time = state.key_time

    def key_draws(self, key: Optional[Tuple[int, ...]]) -> None:
        """Keyed draws from now on (None: back to ``rng``'s sequence), for simulated futures
        that share their randomness across candidate actions (common random numbers).

        Each action start draws its duration and failure from a generator of its own,
        seeded by ``(key, action, how many times it started before)``; each ground exogenous
        event fires at the arrivals of a Poisson process of its rate, keyed by ``(key,
        event)``, that fall while it is enabled (thinning: the same law as the competing
        clocks of :meth:`_resample_exogenous`, by memorylessness). Two futures with one key
        thus give an action the same duration and outcome whenever and in whatever order
        it starts, and a machine the same spontaneous switches, whatever was dispatched."""
        self._keyed = None if key is None else tuple(int(k) for k in key)
        self._starts = {}
        self._arrivals = {}
        self._key_time = self.time
        if self._keyed is not None:
            self._resample_exogenous()

    def _draws(self, a: int):
        """The generator of action ``a``'s start: ``rng``, or its keyed one."""
        if self._keyed is None:
            return self.rng
        count = self._starts.get(a, 0)
        self._starts[a] = count + 1
        return KeyedDraws(hash((*self._keyed, 0, a, count)))

    def _keyed_exogenous(self, enabled) -> tuple:
        """The next exogenous event under keyed draws: the first arrival after now of an
        enabled event's own Poisson process (arrivals up to now, fired or fallen while the
        event was disabled, are passed)."""
        keyed, now = cast(Tuple[int, ...], self._keyed), self.time
        best: Optional[tuple] = None
        for e in enabled:
            i = self._event_index[id(e)]
            t, n = self._arrivals.get(i, (self._key_time, 0))
            while t <= now:
                t += KeyedDraws(hash((*keyed, 1, i, n))).expovariate(e.rate)
                n += 1
            self._arrivals[i] = (t, n)
            if best is None or t < best[0]:
                best = (t, e)
        return cast(tuple, best)

    def redraw_hidden(self, believed_true: int, unobserved: int) -> None:
        """Draws anew, from ``self.rng``, what an agent cannot know about the world: when each
        running action ends (its duration given that it has not ended yet) and whether it will
        fail, the facts in ``unobserved`` (true where ``believed_true`` draws them true: the
        caller samples them from its belief), and the next exogenous event (exact, the events
        being memoryless). A simulated future from a snapshot then does not read the true
        future; bail-outs (a redirected end) keep their set end.

        Args:
            believed_true: a bitset: the facts of ``unobserved`` to make true.
            unobserved: a bitset: the facts the agent does not observe now.
        """
        if unobserved:
            self.props = (self.props & ~unobserved) | (believed_true & unobserved)
        rng = self.rng
        for a in sorted(self.running):
            r = self.running[a]
            if r.redirect is not None:
                continue
            spec, nominal = self.model.actions[a], r.nominal
            elapsed = self.time - r.start_time
            factor = spec.duration.sample_above(rng, elapsed / nominal if nominal > 0 else 0.0)
            r.end_time = max(self.time, r.start_time + nominal * factor)
            r.will_fail = bool(rng.random() < spec.failure_probability)
        self._resample_exogenous()

    # --- transitions --------------------------------------------------------------------------

    def start(self, a: int) -> List[WorldEvent]:
        """Starts ground action ``a`` now; the events it causes (its own failure included)."""
        action = self.task.actions[a]
        if a in self.running:
            return [WorldEvent(self.time, "failure", a, reason="already executing")]
        snap = action.start
        inv_pos, inv_neg = self._inv[a]
        if not self.conditions_hold(snap, inv_pos & ~snap.add_bits, inv_neg & ~snap.delete_bits,
                                    action.inv_num if action.durative else ()):
            return [WorldEvent(self.time, "failure", a, reason="conditions false at start")]
        nominal = action.duration_bounds(self.values)[0] if action.durative else 0.0
        undo_add = snap.delete_bits & self.props & ~snap.add_bits
        undo_delete = snap.add_bits & ~self.props
        self._apply(snap)
        events = [WorldEvent(self.time, "start", a)]
        if action.durative:
            spec = self.model.actions[a]
            rng = self._draws(a)
            duration = nominal * spec.duration.sample(rng)
            will_fail = bool(rng.random() < spec.failure_probability)
            self.running[a] = Running(a, self.time, self.time + duration, will_fail, undo_add,
                                      undo_delete, nominal=nominal)
        else:
            if self._draws(a).random() < self.model.actions[a].failure_probability:
                events.append(WorldEvent(self.time, "failure", a, reason="action failed"))
        events += self._check_invariants()
        self._resample_exogenous()
        return events

    def schedule_til(self, time: float, prop: int, value: bool) -> None:
        """A timed literal that becomes known during the episode (a machine to be fixed at a
        known time, paper 001's experiments); it happens at ``time`` like the task's own."""
        if time < self.time:
            raise ValueError(f"cannot schedule a TIL at {time} before now ({self.time})")
        til = TimedLiteral(float(time), int(prop), bool(value))
        k = self._til
        while k < len(self.tils) and self.tils[k].time <= til.time:
            k += 1
        self.tils.insert(k, til)

    def set_fact(self, prop: int, value: bool) -> List[WorldEvent]:
        """An external change of the ground truth now (an injected fault); the running
        actions' over-all conditions are checked against it."""
        self._set(prop, value)
        events = [WorldEvent(self.time, "exogenous", prop=prop, value=value, reason="injected")]
        events += self._check_invariants()
        self._resample_exogenous()
        return events

    def redirect(self, a: int, end_time: float, add_bits: int, delete_bits: int) -> bool:
        """Interrupts running action ``a`` with a bail-out (paper 001): it now ends at
        ``end_time`` with these effects instead of its own (its over-all conditions are still
        checked). False when ``a`` is not running."""
        r = self.running.get(a)
        if r is None:
            return False
        r.end_time = max(float(end_time), self.time)
        r.redirect = (add_bits, delete_bits)
        r.will_fail = False
        return True

    def set_value(self, fluent: int, value: float) -> List[WorldEvent]:
        """An external change of a numeric fluent now (a battery drop); the running actions'
        over-all conditions are checked against it (exogenous events read facts only)."""
        self.values[fluent] = float(value)
        return self._check_invariants()

    def abort(self, a: int) -> List[WorldEvent]:
        """Cancels a running action: no end effects, its start's facts restored."""
        r = self.running.pop(a, None)
        if r is None:
            return []
        self._undo(r)
        return [WorldEvent(self.time, "failure", a, reason="interrupted")]

    def _undo(self, r: Running) -> None:
        self.props = (self.props & ~r.undo_delete) | r.undo_add

    def step(self) -> List[WorldEvent]:
        """Advances the clock to the next event and processes it (nothing when none)."""
        t = self.next_event_time()
        if math.isinf(t):
            return []
        self.time = t
        events: List[WorldEvent] = []
        ending = sorted((r for r in self.running.values() if r.end_time <= t),
                        key=lambda r: (r.end_time, r.action))
        if ending:
            for r in ending:
                events += self._end(r)
        elif self._til < len(self.tils) and self.tils[self._til].time <= t:
            while self._til < len(self.tils) and self.tils[self._til].time <= t:
                til = self.tils[self._til]
                self._til += 1
                self._set(til.prop, til.value)
                events.append(WorldEvent(t, "til", prop=til.prop, value=til.value))
        elif self._next_exogenous is not None:
            _, ev = self._next_exogenous
            self._set(ev.prop, ev.value)
            events.append(WorldEvent(t, "exogenous", prop=ev.prop, value=ev.value,
                                     reason=ev.name))
        events += self._check_invariants()
        self._resample_exogenous()
        return events

    def advance_to(self, t: float) -> List[WorldEvent]:
        """Processes every event up to time ``t`` and sets the clock to ``t``."""
        events = []
        while self.next_event_time() <= t:
            events += self.step()
        self.time = max(self.time, t)
        return events

    # --- internals ----------------------------------------------------------------------------

    def _end(self, r: Running) -> List[WorldEvent]:
        del self.running[r.action]
        action = self.task.actions[r.action]
        if r.redirect is not None:  # a bail-out ends the interrupted action its own way
            add, delete = r.redirect
            self.props = (self.props & ~delete) | add
            return [WorldEvent(self.time, "end", r.action, reason="bail-out")]
        if r.will_fail:
            self._undo(r)
            return [WorldEvent(self.time, "failure", r.action, reason="action failed")]
        if not self.conditions_hold(action.end):
            self._undo(r)
            return [WorldEvent(self.time, "failure", r.action, reason="conditions false at end")]
        self._apply(action.end)
        return [WorldEvent(self.time, "end", r.action)]

    def _apply(self, snap) -> None:
        self.props = snap.apply_props(self.props)
        self.values = snap.apply_values(self.values)

    def _set(self, prop: int, value: bool) -> None:
        if value:
            self.props |= 1 << prop
        else:
            self.props &= ~(1 << prop)

    def _check_invariants(self) -> List[WorldEvent]:
        if not self.running:
            return []
        broken = [a for a in self.running if not self.invariant_holds(a)]
        broken.sort()
        for a in broken:
            self._undo(self.running.pop(a))
        return [WorldEvent(self.time, "failure", a, reason="over-all condition violated")
                for a in broken]

    def _resample_exogenous(self) -> None:
        enabled, total = self.model.enabled_events(self.props)
        if total <= 0:
            self._next_exogenous = None
            return
        if self._keyed is not None:
            self._next_exogenous = self._keyed_exogenous(enabled)
            return
        wait = float(self.rng.exponential(1.0 / total))
        pick = float(self.rng.random()) * total
        for e in enabled:
            pick -= e.rate
            if pick <= 0:
                break
        self._next_exogenous = (self.time + wait, e)
