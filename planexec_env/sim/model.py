"""The stochastic model of a domain, loaded from a TOML file next to the domain.

Format (every field is checked; an error names the file and the field)::

    [defaults]                       # for action schemas not listed under [actions]
    failure_probability = 0.0
    duration = { kind = "fixed" }

    [actions.goto_waypoint]
    failure_probability = 0.05       # the action reports failure at its end, no end effects
    duration = { kind = "truncnormal", sd = 0.15, low = 0.7, high = 1.6 }

    [[events]]                       # exogenous events
    name = "machine_turns_on"
    literal = "(machine_on ?m)"      # what the event makes true ("(not ...)": false)
    rate = 0.004                     # per time unit, per ground instance that it would change
    condition = ["(not (charging_station ?m))"]   # optional, over the literal's variables

    [[sensing]]                      # propositions not listed are always observed
    fact = "(machine_on ?m)"
    when = "(robot_at ?r ?m)"        # observed while some robot is at the machine
    prior = 0.3                      # the belief an unobserved fact ages towards
    half_life = 200.0                # time units for the belief to get halfway there

Durations are multipliers of the nominal (planned) duration: ``fixed`` (1), ``uniform``
(``low``, ``high``) and ``truncnormal`` (mean 1, ``sd``, truncated to [``low``, ``high``]);
each kind takes exactly its own fields.

Every number must be finite: probabilities (``failure_probability``, ``prior``) in [0, 1],
``low``, ``high``, ``sd`` and ``half_life`` > 0 with ``low <= high`` (and ``low <= 1 <= high``
for ``truncnormal``), ``rate`` >= 0. :meth:`StochasticModel.resolve` turns any ``stochastic=``
argument (None, a model, a path) into a checked model; call it where the model is configured,
so that a bad model fails there and not at the first episode.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Collection, Dict, List, NoReturn, Optional, Sequence, Tuple, Union

from ..errors import StochasticModelError

DURATION_KINDS = ("fixed", "uniform", "truncnormal")


@dataclass(frozen=True)
class DurationModel:
    kind: str = "fixed"
    low: float = 1.0
    high: float = 1.0
    sd: float = 0.0

    def sample(self, rng) -> float:
        """A multiplier of the nominal duration."""
        if self.kind == "fixed":
            return 1.0
        if self.kind == "uniform":
            return float(rng.uniform(self.low, self.high))
        for _ in range(1000):  # rejection sampling of the truncated normal
            x = float(rng.normal(1.0, self.sd))
            if self.low <= x <= self.high:
                return x
        return min(max(1.0, self.low), self.high)

    def sample_above(self, rng, lower: float) -> float:
        """A multiplier drawn given that it is at least ``lower`` (the duration of an action
        that has run ``lower`` times its nominal duration and not ended); ``lower`` itself
        when no multiplier reaches it (the model says the action should have ended)."""
        if lower <= self.low:
            return self.sample(rng)
        if self.kind == "fixed" or lower >= self.high:
            return lower
        if self.kind == "uniform":
            return float(rng.uniform(lower, self.high))
        for _ in range(1000):  # rejection sampling of the truncated normal, cut at lower
            x = float(rng.normal(1.0, self.sd))
            if lower <= x <= self.high:
                return x
        return lower


@dataclass(frozen=True)
class ActionModel:
    failure_probability: float = 0.0
    duration: DurationModel = DurationModel()


@dataclass(frozen=True)
class Literal:
    predicate: str
    args: Tuple[str, ...]  # "?x" variables or object names
    positive: bool = True

    def variables(self) -> Tuple[str, ...]:
        return tuple(a for a in self.args if a.startswith("?"))


@dataclass(frozen=True)
class EventModel:
    name: str
    literal: Literal
    rate: float
    condition: Tuple[Literal, ...] = ()


@dataclass(frozen=True)
class SensingRule:
    fact: Literal
    when: Literal
    prior: float
    half_life: float


@dataclass
class StochasticModel:
    """Failure probabilities, duration noise, exogenous events and sensing of a domain."""

    defaults: ActionModel = field(default_factory=ActionModel)
    actions: Dict[str, ActionModel] = field(default_factory=dict)
    events: List[EventModel] = field(default_factory=list)
    sensing: List[SensingRule] = field(default_factory=list)
    source: str = ""

    def action(self, schema: str) -> ActionModel:
        return self.actions.get(schema, self.defaults)

    @classmethod
    def deterministic(cls) -> "StochasticModel":
        """No failures, nominal durations, no events, everything observed."""
        return cls(source="<deterministic>")

    @classmethod
    def load(cls, path: Union[str, os.PathLike], schemas: Optional[Collection[str]] = None,
             predicates: Optional[Collection[str]] = None) -> "StochasticModel":
        """Reads and validates a TOML model; ``schemas``/``predicates`` (the domain's) are
        checked against the names it uses. Raises StochasticModelError naming the file and
        the field."""
        path = str(path)
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise StochasticModelError(f"{path}: file not found") from None
        except (OSError, UnicodeDecodeError) as e:
            raise StochasticModelError(f"{path}: cannot read the file: {e}") from None
        except tomllib.TOMLDecodeError as e:
            raise StochasticModelError(f"{path}: not valid TOML: {e}") from None
        return _parse(data, path, schemas, predicates)

    @classmethod
    def resolve(cls, source: Union[None, str, os.PathLike, "StochasticModel"],
                schemas: Optional[Collection[str]] = None,
                predicates: Optional[Collection[str]] = None) -> "StochasticModel":
        """The checked model of a ``stochastic=`` argument: None (deterministic), a
        StochasticModel (validated) or the path of a TOML file (loaded and validated)."""
        if source is None:
            return cls.deterministic()
        if isinstance(source, StochasticModel):
            return source.validate(schemas, predicates)
        if isinstance(source, (str, os.PathLike)):
            return cls.load(source, schemas, predicates)
        raise StochasticModelError(f"stochastic: expected None, a StochasticModel or the path "
                                   f"of a TOML file, got {source!r}")

    def validate(self, schemas: Optional[Collection[str]] = None,
                 predicates: Optional[Collection[str]] = None) -> "StochasticModel":
        """Checks a model built in code the way :meth:`load` checks a file; returns it."""
        path = self.source or "<StochasticModel>"
        _checked_action(path, "defaults", self.defaults)
        for name, action in self.actions.items():
            _check_schema(path, name, schemas)
            _checked_action(path, f"actions.{name}", action)
        for i, event in enumerate(self.events):
            _checked_event(path, f"events[{i}]", event, predicates)
        for i, rule in enumerate(self.sensing):
            _checked_sensing(path, f"sensing[{i}]", rule, predicates)
        return self


def _fail(path: str, where: str, message: str) -> NoReturn:
    raise StochasticModelError(f"{path}: {where}: {message}")


def _check_keys(path: str, where: str, table, allowed: Sequence[str]) -> None:
    if not isinstance(table, dict):
        _fail(path, where, f"expected a table, got {table!r}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        _fail(path, where, f"unknown field(s) {', '.join(unknown)}; expected "
                           f"{', '.join(sorted(allowed))}")


def _required(path: str, where: str, table, allowed: Sequence[str],
              required: Sequence[str]) -> None:
    _check_keys(path, where, table, allowed)
    for name in required:
        if name not in table:
            _fail(path, f"{where}.{name}", "required")


def _tables(path: str, where: str, value) -> list:
    """An array of tables (``[[events]]``)."""
    if not isinstance(value, list):
        _fail(path, where, f"expected an array of tables ([[{where}]]), got {value!r}")
    return value


def _check_predicate(path: str, where: str, literal: Literal,
                     predicates: Optional[Collection[str]]) -> None:
    if predicates is not None and literal.predicate not in predicates:
        _fail(path, where, f"unknown predicate {literal.predicate!r}")


def _check_schema(path: str, name: str, schemas: Optional[Collection[str]]) -> None:
    if schemas is not None and name not in schemas:
        _fail(path, f"actions.{name}", f"no action schema {name!r} in the domain "
                                       f"(has {', '.join(sorted(schemas))})")


def _number(path: str, where: str, value, low: Optional[float] = None,
            high: Optional[float] = None, positive: bool = False) -> float:
    """``value`` as a finite float in [low, high] (and > 0 when ``positive``)."""
    if positive:
        expected = "a finite number > 0"
    elif high is None:
        expected = f"a finite number >= {low:g}"
    else:
        expected = f"a number in [{low:g}, {high:g}]"
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not number or not math.isfinite(value):
        _fail(path, where, f"must be {expected}, got {value!r}")
    value = float(value)
    if (low is not None and value < low or high is not None and value > high
            or positive and value <= 0):
        _fail(path, where, f"must be {expected}, got {value:g}")
    return value


_LITERAL = re.compile(r"^\(\s*(not\s*\(\s*)?([^\s()]+)((?:\s+[^\s()]+)*)\s*\)\s*(\))?$")


def parse_literal(text, path: str = "", where: str = "literal") -> Literal:
    if not isinstance(text, str):
        _fail(path, where, f"expected a literal like \"(machine_on ?m)\", got {text!r}")
    m = _LITERAL.match(text.strip().lower())
    if not m or bool(m.group(1)) != bool(m.group(4)):
        _fail(path, where, f"not a literal: {text!r} (write \"(p ?x)\" or \"(not (p ?x))\")")
    return Literal(m.group(2), tuple(m.group(3).split()), positive=not m.group(1))


# --- value checks, shared by the TOML parser and StochasticModel.validate ----------------

def _checked_duration(path: str, where: str, d: DurationModel) -> DurationModel:
    if d.kind not in DURATION_KINDS:
        _fail(path, f"{where}.kind", f"must be one of {', '.join(DURATION_KINDS)}, "
                                     f"got {d.kind!r}")
    if d.kind == "fixed":
        return DurationModel()
    low = _number(path, f"{where}.low", d.low, positive=True)
    high = _number(path, f"{where}.high", d.high, positive=True)
    if high < low:
        _fail(path, f"{where}.high", f"must be >= low ({low:g}), got {high:g}")
    sd = 0.0
    if d.kind == "truncnormal":
        sd = _number(path, f"{where}.sd", d.sd, positive=True)
        if not low <= 1.0 <= high:
            _fail(path, where, "a truncnormal duration is centred on the nominal duration: "
                               f"low <= 1 <= high, got low = {low:g}, high = {high:g}")
    return DurationModel(d.kind, low, high, sd)


def _checked_action(path: str, where: str, a: ActionModel) -> ActionModel:
    p = _number(path, f"{where}.failure_probability", a.failure_probability, 0, 1)
    return ActionModel(p, _checked_duration(path, f"{where}.duration", a.duration))


def _checked_event(path: str, where: str, e: EventModel,
                   predicates: Optional[Collection[str]]) -> EventModel:
    if not isinstance(e.name, str) or not e.name:
        _fail(path, f"{where}.name", f"must be a non-empty string, got {e.name!r}")
    _check_predicate(path, f"{where}.literal", e.literal, predicates)
    for j, c in enumerate(e.condition):
        _check_predicate(path, f"{where}.condition[{j}]", c, predicates)
    extra = {v for c in e.condition for v in c.variables()} - set(e.literal.variables())
    if extra:
        _fail(path, f"{where}.condition", f"variables {sorted(extra)} do not appear in "
                                          "the literal")
    rate = _number(path, f"{where}.rate", e.rate, low=0)
    return EventModel(e.name, e.literal, rate, e.condition)


def _checked_sensing(path: str, where: str, s: SensingRule,
                     predicates: Optional[Collection[str]]) -> SensingRule:
    _check_predicate(path, f"{where}.fact", s.fact, predicates)
    _check_predicate(path, f"{where}.when", s.when, predicates)
    return SensingRule(s.fact, s.when, _number(path, f"{where}.prior", s.prior, 0, 1),
                       _number(path, f"{where}.half_life", s.half_life, positive=True))


# --- the TOML parser: structure here, values through the checks above ---------------------

DURATION_FIELDS = {"fixed": ("kind",), "uniform": ("kind", "low", "high"),
                   "truncnormal": ("kind", "sd", "low", "high")}


def _duration(path: str, where: str, table) -> DurationModel:
    _check_keys(path, where, table, DURATION_FIELDS["truncnormal"])
    kind = table.get("kind", "fixed")
    if kind not in DURATION_KINDS:
        _fail(path, f"{where}.kind", f"must be one of {', '.join(DURATION_KINDS)}, "
                                     f"got {kind!r}")
    for name in sorted(set(table) - set(DURATION_FIELDS[kind])):
        _fail(path, f"{where}.{name}", f"not a field of a {kind} duration")
    for name in DURATION_FIELDS[kind][1:]:
        if name not in table:
            _fail(path, f"{where}.{name}", f"required for a {kind} duration")
    raw = DurationModel(kind, table.get("low", 1.0), table.get("high", 1.0), table.get("sd", 0.0))
    return _checked_duration(path, where, raw)


def _action(path: str, where: str, table, base: ActionModel) -> ActionModel:
    _check_keys(path, where, table, ("failure_probability", "duration"))
    duration = base.duration
    if "duration" in table:
        duration = _duration(path, f"{where}.duration", table["duration"])
    raw = ActionModel(table.get("failure_probability", base.failure_probability), duration)
    return _checked_action(path, where, raw)


def _event(path: str, where: str, table, index: int,
           predicates: Optional[Collection[str]]) -> EventModel:
    _required(path, where, table, ("name", "literal", "rate", "condition"), ("literal", "rate"))
    literal = parse_literal(table["literal"], path, f"{where}.literal")
    conditions = table.get("condition", [])
    if not isinstance(conditions, list):
        _fail(path, f"{where}.condition", f"expected an array of literals, got {conditions!r}")
    condition = tuple(parse_literal(c, path, f"{where}.condition[{j}]")
                      for j, c in enumerate(conditions))
    raw = EventModel(table.get("name", f"event{index}"), literal, table["rate"], condition)
    return _checked_event(path, where, raw, predicates)


def _sensing(path: str, where: str, table,
             predicates: Optional[Collection[str]]) -> SensingRule:
    _required(path, where, table, ("fact", "when", "prior", "half_life"), ("fact", "when"))
    raw = SensingRule(parse_literal(table["fact"], path, f"{where}.fact"),
                      parse_literal(table["when"], path, f"{where}.when"),
                      table.get("prior", 0.5), table.get("half_life", 100.0))
    return _checked_sensing(path, where, raw, predicates)


def _parse(data: dict, path: str, schemas: Optional[Collection[str]],
           predicates: Optional[Collection[str]]) -> StochasticModel:
    _check_keys(path, "top level", data, ("defaults", "actions", "events", "sensing"))
    defaults = _action(path, "defaults", data.get("defaults", {}), ActionModel())
    tables = data.get("actions", {})
    if not isinstance(tables, dict):
        _fail(path, "actions", f"expected a table of [actions.NAME] tables, got {tables!r}")
    actions = {}
    for name, table in tables.items():
        _check_schema(path, name, schemas)
        actions[name] = _action(path, f"actions.{name}", table, defaults)
    events = [_event(path, f"events[{i}]", table, i, predicates)
              for i, table in enumerate(_tables(path, "events", data.get("events", [])))]
    sensing = [_sensing(path, f"sensing[{i}]", table, predicates)
               for i, table in enumerate(_tables(path, "sensing", data.get("sensing", [])))]
    return StochasticModel(defaults, actions, events, sensing, path)
