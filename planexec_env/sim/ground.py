"""A StochasticModel bound to a compiled Task: ground events and sensing as bitsets."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Tuple

from ..errors import StochasticModelError
from ..task.model import Task
from .model import ActionModel, Literal, StochasticModel


def _parse_atom(atom: str) -> Tuple[str, Tuple[str, ...]]:
    words = atom.strip("()").split()
    return words[0], tuple(words[1:])


def _match(pattern: Literal, pred: str, args: Tuple[str, ...], binding: Dict[str, str]):
    """The binding extended so that ``pattern`` matches the atom, or None."""
    if pattern.predicate != pred or len(pattern.args) != len(args):
        return None
    out = dict(binding)
    for p, a in zip(pattern.args, args):
        if p.startswith("?"):
            if out.setdefault(p, a) != a:
                return None
        elif p != a:
            return None
    return out


@dataclass(frozen=True)
class GroundEvent:
    name: str
    prop: int
    value: bool
    rate: float
    cond_pos: int
    cond_neg: int

    def enabled(self, props: int) -> bool:
        current = bool(props >> self.prop & 1)
        return current != self.value and (props & self.cond_pos) == self.cond_pos \
            and not props & self.cond_neg


@dataclass(frozen=True)
class GroundSensing:
    prop: int
    witnesses: int   # the fact is observed while any of these propositions is true
    prior: float
    half_life: float


class GroundModel:
    """Per ground action its failure/duration model; ground events; sensing per proposition.

    Args:
        task: the compiled task.
        model: the stochastic model (its predicates must be dynamic in the task: an event on
            a static predicate is an error naming the event).
    """

    def __init__(self, task: Task, model: StochasticModel):
        self.task = task
        self.model = model
        self.actions: List[ActionModel] = [model.action(a.schema) for a in task.actions]
        atoms = [_parse_atom(p) for p in task.propositions]
        by_pred: Dict[str, List[int]] = {}
        for i, (pred, _) in enumerate(atoms):
            by_pred.setdefault(pred, []).append(i)
        self.events: List[GroundEvent] = []
        for ev in model.events:
            if ev.literal.predicate not in by_pred:
                raise StochasticModelError(
                    f"{model.source}: event {ev.name}: no ground atom of "
                    f"{ev.literal.predicate!r} changes in task {task.name} (a static predicate "
                    "cannot be flipped by events)")
            for i in by_pred[ev.literal.predicate]:
                binding = _match(ev.literal, *atoms[i], {})
                if binding is None:
                    continue
                pos = neg = 0
                ok = True
                for c in ev.condition:
                    atom = "(" + " ".join((c.predicate,) + tuple(
                        binding.get(a, a) for a in c.args)) + ")"
                    j = task.prop_index.get(atom)
                    if j is None:
                        static_true = atom in task.static_facts
                        if static_true != c.positive:
                            ok = False
                        continue
                    if c.positive:
                        pos |= 1 << j
                    else:
                        neg |= 1 << j
                if ok:
                    self.events.append(GroundEvent(ev.name, i, ev.literal.positive, ev.rate,
                                                   pos, neg))
        self.sensing: List[GroundSensing] = []
        sensed = 0
        for rule in model.sensing:
            for i in by_pred.get(rule.fact.predicate, []):
                binding = _match(rule.fact, *atoms[i], {})
                if binding is None:
                    continue
                witnesses = 0
                for j in by_pred.get(rule.when.predicate, []):
                    if _match(rule.when, *atoms[j], binding) is not None:
                        witnesses |= 1 << j
                self.sensing.append(GroundSensing(i, witnesses, rule.prior, rule.half_life))
                sensed |= 1 << i
        self.sensed_bits = sensed
        self._live_events = tuple(e for e in self.events if e.rate > 0)
        self._event_bits = 0   # the facts that decide which events are enabled
        for e in self._live_events:
            self._event_bits |= 1 << e.prop | e.cond_pos | e.cond_neg
        self._enabled_memo: Dict[int, tuple] = {}

    def enabled_events(self, props: int) -> tuple:
        """``(events, total rate)`` of the exogenous events enabled in ``props`` (memoised
        on the facts they read)."""
        key = props & self._event_bits
        hit = self._enabled_memo.get(key)
        if hit is None:
            enabled = tuple(e for e in self._live_events if e.enabled(props))
            hit = (enabled, sum(e.rate for e in enabled))
            if len(self._enabled_memo) < 1 << 16:
                self._enabled_memo[key] = hit
        return hit
