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
(``low``, ``high``) and ``truncnormal`` (mean 1, ``sd``, truncated to [``low``, ``high``]).
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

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
    def load(cls, path, schemas: Optional[List[str]] = None,
             predicates: Optional[List[str]] = None) -> "StochasticModel":
        """Reads and validates a TOML model; ``schemas``/``predicates`` (the domain's) are
        checked against the names it uses."""
        path = str(path)
        try:
            data = tomllib.loads(Path(path).read_text())
        except FileNotFoundError:
            raise StochasticModelError(f"{path}: file not found") from None
        except tomllib.TOMLDecodeError as e:
            raise StochasticModelError(f"{path}: not valid TOML: {e}") from None
        return _parse(data, path, schemas, predicates)


def _fail(path: str, where: str, message: str):
    raise StochasticModelError(f"{path}: {where}: {message}")


def _check_keys(path, where, table, allowed):
    if not isinstance(table, dict):
        _fail(path, where, f"expected a table, got {type(table).__name__}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        _fail(path, where, f"unknown field(s) {', '.join(unknown)}; expected "
                           f"{', '.join(sorted(allowed))}")


def _required(path, where, table, allowed, required):
    _check_keys(path, where, table, allowed)
    for name in required:
        if name not in table:
            _fail(path, f"{where}.{name}", "required")


def _check_predicate(path, where, literal, predicates):
    if predicates is not None and literal.predicate not in predicates:
        _fail(path, where, f"unknown predicate {literal.predicate!r}")


def _number(path, where, value, low=None, high=None, positive=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(path, where, f"expected a number, got {value!r}")
    value = float(value)
    if low is not None and value < low or high is not None and value > high:
        _fail(path, where, f"must be in [{low}, {high}], got {value:g}")
    if positive and value <= 0:
        _fail(path, where, f"must be > 0, got {value:g}")
    return value


_LITERAL = re.compile(r"^\(\s*(not\s*\(\s*)?([^\s()]+)((?:\s+[^\s()]+)*)\s*\)\s*(\))?$")


def parse_literal(text, path: str = "", where: str = "literal") -> Literal:
    if not isinstance(text, str):
        _fail(path, where, f"expected a literal like \"(machine_on ?m)\", got {text!r}")
    m = _LITERAL.match(text.strip().lower())
    if not m or bool(m.group(1)) != bool(m.group(4)):
        _fail(path, where, f"not a literal: {text!r} (write \"(p ?x)\" or \"(not (p ?x))\")")
    return Literal(m.group(2), tuple(m.group(3).split()), positive=not m.group(1))


def _duration(path, where, table) -> DurationModel:
    _check_keys(path, where, table, ("kind", "low", "high", "sd"))
    kind = table.get("kind", "fixed")
    if kind not in DURATION_KINDS:
        _fail(path, f"{where}.kind", f"must be one of {', '.join(DURATION_KINDS)}, "
                                     f"got {kind!r}")
    if kind == "fixed":
        return DurationModel()
    low = _number(path, f"{where}.low", table.get("low", 1.0), positive=True)
    high = _number(path, f"{where}.high", table.get("high", 1.0), positive=True)
    if high < low:
        _fail(path, f"{where}.high", f"must be >= low ({low:g}), got {high:g}")
    sd = 0.0
    if kind == "truncnormal":
        if "sd" not in table:
            _fail(path, f"{where}.sd", "required for a truncnormal duration")
        sd = _number(path, f"{where}.sd", table["sd"], positive=True)
        if not low <= 1.0 <= high:
            _fail(path, where, "a truncnormal duration is centred on the nominal duration: "
                               "low <= 1 <= high")
    return DurationModel(kind, low, high, sd)


def _action(path, where, table, base: ActionModel) -> ActionModel:
    _check_keys(path, where, table, ("failure_probability", "duration"))
    p = base.failure_probability
    if "failure_probability" in table:
        p = _number(path, f"{where}.failure_probability", table["failure_probability"], 0, 1)
    duration = base.duration
    if "duration" in table:
        duration = _duration(path, f"{where}.duration", table["duration"])
    return ActionModel(p, duration)


def _parse(data, path, schemas, predicates) -> StochasticModel:
    _check_keys(path, "top level", data, ("defaults", "actions", "events", "sensing"))
    defaults = _action(path, "defaults", data.get("defaults", {}), ActionModel())
    actions = {}
    for name, table in data.get("actions", {}).items():
        if schemas is not None and name not in schemas:
            _fail(path, f"actions.{name}", f"no action schema {name!r} in the domain "
                                           f"(has {', '.join(sorted(schemas))})")
        actions[name] = _action(path, f"actions.{name}", table, defaults)
    events = []
    for i, table in enumerate(data.get("events", [])):
        where = f"events[{i}]"
        _required(path, where, table, ("name", "literal", "rate", "condition"),
                  ("literal", "rate"))
        literal = parse_literal(table["literal"], path, f"{where}.literal")
        condition = tuple(parse_literal(c, path, f"{where}.condition[{j}]")
                          for j, c in enumerate(table.get("condition", [])))
        _check_predicate(path, f"{where}.literal", literal, predicates)
        for j, c in enumerate(condition):
            _check_predicate(path, f"{where}.condition[{j}]", c, predicates)
        extra = {v for c in condition for v in c.variables()} - set(literal.variables())
        if extra:
            _fail(path, f"{where}.condition", f"variables {sorted(extra)} do not appear in "
                                              "the literal")
        events.append(EventModel(table.get("name", f"event{i}"), literal,
                                 _number(path, f"{where}.rate", table["rate"], 0, None),
                                 condition))
    sensing = []
    for i, table in enumerate(data.get("sensing", [])):
        where = f"sensing[{i}]"
        _required(path, where, table, ("fact", "when", "prior", "half_life"), ("fact", "when"))
        fact = parse_literal(table["fact"], path, f"{where}.fact")
        when = parse_literal(table["when"], path, f"{where}.when")
        _check_predicate(path, f"{where}.fact", fact, predicates)
        _check_predicate(path, f"{where}.when", when, predicates)
        sensing.append(SensingRule(fact, when,
                                   _number(path, f"{where}.prior", table.get("prior", 0.5), 0, 1),
                                   _number(path, f"{where}.half_life",
                                           table.get("half_life", 100.0), positive=True)))
    return StochasticModel(defaults, actions, events, sensing, path)
