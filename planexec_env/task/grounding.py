"""Grounding a unified-planning Problem into a compiled :class:`Task` (cold path).

What is compiled: typing with subtypes, instantaneous and durative actions (at-start,
over-all and at-end conditions and effects), negative conditions, equality between objects,
numeric fluents with assign/increase/decrease, timed initial literals and the metric.

Resolved here, where PDDL leaves a choice to the implementation:

- A predicate or function that no action and no TIL changes is *static*: its ground atoms
  are folded at compile time (a false static condition prunes the ground action; a true one
  disappears) and do not appear among ``Task.propositions``/``Task.fluents``. Pass
  ``dynamic=`` to keep some of them (for example a predicate flipped by exogenous events).
- An undefined static function in a condition or a duration prunes the ground action (PDDL2.1:
  a condition over an undefined value is false).
- Disjunctions, quantifiers, implications and conditional effects are rejected with
  :class:`PDDLUnsupportedError` naming the action.
"""

from __future__ import annotations

import math
import re
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from ..errors import PDDLUnsupportedError
from .expressions import Expr, const, holds, is_const, simplify
from .model import GroundAction, NumericEffect, SnapAction, Task, TimedLiteral, index_array


def atom_name(name: str, args: Sequence[str]) -> str:
    return "(" + " ".join((name.lower(), *[a.lower() for a in args])) + ")"


class _Unsupported(Exception):
    pass


class _Grounder:
    def __init__(self, problem, dynamic: Iterable[str], domain_file: str):
        self.problem = problem
        self.file = domain_file
        changed = set(n.lower() for n in dynamic)
        for action in problem.actions:
            for effect in _effects_of(action):
                changed.add(effect.fluent.fluent().name.lower())
        for effects in problem.timed_effects.values():
            for effect in effects:
                changed.add(effect.fluent.fluent().name.lower())
        self.dynamic_symbols = changed
        self.true_static: set = set()
        self.static_values: Dict[str, float] = {}
        self.init_true: set = set()
        self.init_values: Dict[str, float] = {}
        for fluent in problem.fluents:
            if fluent.type.is_bool_type() or fluent.arity > 0:
                continue
            default = problem.fluents_defaults.get(fluent)
            if default is not None:
                self._record(fluent.name, (), default)
        for fexp, value in problem.explicit_initial_values.items():
            self._record(fexp.fluent().name, [str(a.object().name) for a in fexp.args], value)
        self.props: Dict[str, int] = {}
        self.fluents: Dict[str, int] = {}

    def _record(self, name: str, args, value):
        key = atom_name(name, args)
        dynamic = name.lower() in self.dynamic_symbols
        if value.is_bool_constant():
            if value.bool_constant_value():
                (self.init_true if dynamic else self.true_static).add(key)
        else:
            number = float(value.constant_value())
            (self.init_values if dynamic else self.static_values)[key] = number

    # --- ground expressions -----------------------------------------------------------------

    def _ground_atom(self, node, binding) -> Tuple[str, str]:
        args = []
        for a in node.args:
            if a.is_parameter_exp():
                args.append(binding[a.parameter().name])
            elif a.is_object_exp():
                args.append(a.object().name)
            else:
                raise _Unsupported(f"non-object argument {a} of {node.fluent().name}")
        return node.fluent().name.lower(), atom_name(node.fluent().name, args)

    def _object_of(self, node, binding) -> str:
        if node.is_parameter_exp():
            return binding[node.parameter().name]
        if node.is_object_exp():
            return node.object().name
        raise _Unsupported(f"expected an object, found {node}")

    def numeric(self, node, binding) -> Expr:
        if node.is_int_constant() or node.is_real_constant():
            return const(float(node.constant_value()))
        if node.is_fluent_exp():
            symbol, key = self._ground_atom(node, binding)
            if symbol in self.dynamic_symbols:
                if key not in self.fluents:
                    self.fluents[key] = len(self.fluents)
                return ("f", key)
            return const(self.static_values.get(key, math.nan))
        ops = {"is_plus": "+", "is_minus": "-", "is_times": "*", "is_div": "/"}
        for test, op in ops.items():
            if getattr(node, test)():
                args = [self.numeric(a, binding) for a in node.args]
                if op == "-" and len(args) == 1:
                    return simplify(("neg", args[0]))
                expr = args[0]
                for a in args[1:]:
                    expr = (op, expr, a)
                return simplify(expr)
        raise _Unsupported(f"numeric expression {node}")

    def literals(self, node, binding, positive=True):
        """Flattens a condition into literals: ('pos'|'neg', atom) or ('num', cmp).
        Returns None when the condition is statically false."""
        if node.is_and() and positive:
            out = []
            for child in node.args:
                lits = self.literals(child, binding)
                if lits is None:
                    return None
                out.extend(lits)
            return out
        if node.is_not():
            return self.literals(node.arg(0), binding, not positive)
        if node.is_bool_constant():
            return [] if node.bool_constant_value() == positive else None
        if node.is_fluent_exp():
            symbol, key = self._ground_atom(node, binding)
            if symbol in self.dynamic_symbols:
                if key not in self.props:
                    self.props[key] = len(self.props)
                return [("pos" if positive else "neg", key)]
            return [] if (key in self.true_static) == positive else None
        if node.is_equals() and node.arg(0).type.is_user_type():
            same = self._object_of(node.arg(0), binding) == self._object_of(node.arg(1), binding)
            return [] if same == positive else None
        if node.is_le() or node.is_lt() or node.is_equals():
            cmp = "<=" if node.is_le() else "<" if node.is_lt() else "=="
            if not positive:
                if cmp == "==":
                    raise _Unsupported(f"negated numeric equality {node}")
                cmp = {"<=": ">", "<": ">="}[cmp]
            left, right = self.numeric(node.arg(0), binding), self.numeric(node.arg(1), binding)
            if is_const(left) and is_const(right):
                return [] if holds((cmp, left, right), ()) else None
            return [("num", (cmp, left, right))]
        raise _Unsupported(f"condition {node} (only conjunctions of literals and numeric "
                           "comparisons are compiled)")

    def effect(self, eff, binding):
        if eff.is_conditional():
            raise _Unsupported(f"conditional effect {eff}")
        if eff.is_forall():
            raise _Unsupported(f"universal effect {eff}")
        symbol, key = self._ground_atom(eff.fluent, binding)
        if eff.value.is_bool_constant():
            if key not in self.props:
                self.props[key] = len(self.props)
            return ("add" if eff.value.bool_constant_value() else "del", key)
        if key not in self.fluents:
            self.fluents[key] = len(self.fluents)
        kind = "assign" if eff.is_assignment() else "increase" if eff.is_increase() else "decrease"
        return ("num", (key, kind, self.numeric(eff.value, binding)))


def _effects_of(action):
    if hasattr(action, "effects") and isinstance(action.effects, dict):
        for effs in action.effects.values():
            yield from effs
    else:
        yield from action.effects


def _candidates(problem, param) -> List[str]:
    return [o.name for o in problem.objects(param.type)]


def _bindings(problem, action) -> Iterable[Dict[str, str]]:
    params = list(action.parameters)
    pools = [_candidates(problem, p) for p in params]

    def rec(i, binding):
        if i == len(params):
            yield dict(binding)
            return
        for obj in pools[i]:
            binding[params[i].name] = obj
            yield from rec(i + 1, binding)
        binding.pop(params[i].name, None)

    yield from rec(0, {})


class _Partial:
    """A ground action under construction, with atoms still as names."""

    duration: Tuple[Expr, Expr]  # (lower, upper), set once the schema's duration is ground

    def __init__(self):
        self.pre = {"start": [], "end": [], "inv": []}
        self.eff = {"start": [], "end": []}


def compile_problem(problem, *, domain_file: str = "", problem_file: str = "",
                    domain_pddl: str = "", problem_pddl: str = "",
                    dynamic: Iterable[str] = ()) -> Task:
    """Grounds and compiles a unified-planning Problem into a Task."""
    # unified-planning's model (0.4 s) loads with the first compile: import planexec_env
    # and a cached task never need it
    import unified_planning.model as upm

    g = _Grounder(problem, dynamic, domain_file)
    partials = []
    for action in problem.actions:
        durative = isinstance(action, upm.DurativeAction)
        try:
            for binding in _bindings(problem, action):
                part = _ground_schema(g, action, binding, durative)
                if part is not None:
                    partials.append((action.name.lower(), tuple(binding[p.name].lower()
                                                                for p in action.parameters),
                                     durative, part))
        except _Unsupported as e:
            raise PDDLUnsupportedError(f"action {action.name}: {e}", domain_file) from None

    goal_lits: List = []
    try:
        for goal in problem.goals:
            lits = g.literals(goal, {})
            if lits is None:
                raise PDDLUnsupportedError("the goal is statically false", problem_file)
            goal_lits.extend(lits)
    except _Unsupported as e:
        raise PDDLUnsupportedError(f"goal: {e}", problem_file) from None

    metric = _metric(g, problem)
    til_raw = []
    for timing, timed in problem.timed_effects.items():
        for eff in timed:
            kind, payload = g.effect(eff, {})
            if kind == "num":
                raise PDDLUnsupportedError(f"timed initial fluent {eff} (only timed initial "
                                           "literals are compiled)", problem_file)
            til_raw.append((float(timing.delay), payload, kind == "add"))
    for key in g.init_true:
        g.props.setdefault(key, len(g.props))
    for key in g.init_values:
        g.fluents.setdefault(key, len(g.fluents))

    # Canonical order: sorted names, so that the same task always gets the same indices.
    props = tuple(sorted(g.props))
    fluents = tuple(sorted(g.fluents))
    pidx = {p: i for i, p in enumerate(props)}
    fidx = {f: i for i, f in enumerate(fluents)}

    def remap(expr):
        if expr[0] == "f":
            return ("f", fidx[expr[1]])
        if expr[0] == "c":
            return expr
        return (expr[0],) + tuple(remap(e) for e in expr[1:])

    def split(lits):
        pos = [pidx[a] for k, a in lits if k == "pos"]
        neg = [pidx[a] for k, a in lits if k == "neg"]
        num = tuple((c, remap(left), remap(right)) for k, (c, left, right) in
                    ((k, a) for k, a in lits if k == "num"))
        return index_array(pos), index_array(neg), num

    def effects(effs):
        add = [pidx[a] for k, a in effs if k == "add"]
        dele = [pidx[a] for k, a in effs if k == "del"]
        num = tuple(NumericEffect(fidx[f], kind, remap(e)) for k, (f, kind, e) in
                    ((k, a) for k, a in effs if k == "num"))
        return index_array(add), index_array(dele), num

    def snap(name, index, kind, pre, eff):
        pos, neg, num = split(pre)
        add, dele, neff = effects(eff)
        return SnapAction(name, index, kind, pos, neg, add, dele, num, neff)

    actions: List[GroundAction] = []
    for schema, args, durative, part in partials:
        index = len(actions)
        name = atom_name(schema, args)
        if durative:
            start = snap(name + "@start", index, "start", part.pre["start"], part.eff["start"])
            end = snap(name + "@end", index, "end", part.pre["end"], part.eff["end"])
            inv_pos, inv_neg, inv_num = split(part.pre["inv"])
        else:
            start = snap(name, index, "instant", part.pre["start"], part.eff["start"])
            end = None
            inv_pos, inv_neg, inv_num = index_array(()), index_array(()), ()
        lo, hi = part.duration
        lo, hi = remap(lo), remap(hi)
        static_duration = (lo[1], hi[1]) if is_const(lo) and is_const(hi) else None
        actions.append(GroundAction(index, schema, args, durative, start, end, inv_pos,
                                    inv_neg, inv_num, static_duration,
                                    None if static_duration else (lo, hi)))

    init_props = np.zeros(len(props), dtype=bool)
    for key in g.init_true:
        init_props[pidx[key]] = True
    init_values = np.full(len(fluents), np.nan)
    for key, value in g.init_values.items():
        init_values[fidx[key]] = value
    goal_pos, goal_neg, goal_num = split(goal_lits)
    tils = tuple(sorted((TimedLiteral(t, pidx[a], v) for t, a, v in til_raw),
                        key=lambda t: (t.time, t.prop, t.value)))
    static_names = tuple(sorted(g.static_values))
    return Task(
        name=problem.name.lower(), domain_name=_domain_name(domain_pddl),
        objects={o.name.lower(): o.type.name.lower() for o in problem.all_objects},
        types={t.name.lower(): (t.father.name.lower() if t.father is not None else None)
               for t in problem.user_types},
        propositions=props, fluents=fluents, static_fluents=static_names,
        static_values=tuple(g.static_values[n] for n in static_names),
        init_props=init_props, init_values=init_values,
        goal_pos=goal_pos, goal_neg=goal_neg, goal_num=goal_num, tils=tils,
        actions=tuple(actions),
        metric=(metric[0], remap(metric[1])) if isinstance(metric, tuple) else metric,
        domain_pddl=domain_pddl, problem_pddl=problem_pddl,
        static_facts=tuple(sorted(g.true_static)), source=(domain_file, problem_file))


def _ground_schema(g: _Grounder, action, binding, durative: bool) -> Optional[_Partial]:
    part = _Partial()
    if durative:
        for interval, conditions in action.conditions.items():
            lower, upper = interval.lower, interval.upper
            if lower == upper:
                slot = "start" if lower.is_from_start() else "end"
            elif lower.is_from_start() and upper.is_from_end() and lower.delay == 0 \
                    and upper.delay == 0:
                slot = "inv"
            else:
                raise _Unsupported(f"condition interval {interval} (intermediate conditions)")
            for c in conditions:
                lits = g.literals(c, binding)
                if lits is None:
                    return None
                part.pre[slot].extend(lits)
        for timing, effects in action.effects.items():
            if timing.delay != 0:
                raise _Unsupported(f"effect at {timing} (intermediate effects)")
            slot = "start" if timing.is_from_start() else "end"
            for eff in effects:
                part.eff[slot].append(g.effect(eff, binding))
        try:
            lo = g.numeric(action.duration.lower, binding)
            hi = g.numeric(action.duration.upper, binding)
        except _Unsupported:
            raise
        for bound in (lo, hi):
            if is_const(bound) and math.isnan(bound[1]):
                return None
        part.duration = (lo, hi)
    else:
        for c in action.preconditions:
            lits = g.literals(c, binding)
            if lits is None:
                return None
            part.pre["start"].extend(lits)
        for eff in action.effects:
            part.eff["start"].append(g.effect(eff, binding))
        part.duration = (const(0.0), const(0.0))
    for slot in ("start", "end", "inv"):
        for kind, payload in part.pre[slot]:
            if kind == "num" and any(is_const(x) and math.isnan(x[1]) for x in payload[1:]):
                return None
    return part


def _metric(g: _Grounder, problem):
    import unified_planning.model.metrics as metrics

    for m in problem.quality_metrics:
        if isinstance(m, metrics.MinimizeMakespan):
            return "makespan"
        if isinstance(m, (metrics.MinimizeExpressionOnFinalState,
                          metrics.MaximizeExpressionOnFinalState)):
            sense = ("minimize" if isinstance(m, metrics.MinimizeExpressionOnFinalState)
                     else "maximize")
            return (sense, g.numeric(m.expression, {}))
        return repr(m)
    return None


def _domain_name(domain_pddl: str) -> str:
    match = re.search(r"\(\s*domain\s+([^\s()]+)", domain_pddl, re.IGNORECASE)
    return match.group(1).lower() if match else ""
