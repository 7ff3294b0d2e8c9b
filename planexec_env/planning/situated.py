"""The situated replanning task (paper 001, Figure 1) and the waiting baseline B.

Replanning is triggered at time ``now`` while actions are still executing. Planning from the
current state alone is wrong: an executing ``goto_waypoint`` has deleted ``robot_at`` at its
start and adds it only at its end, so the robot is nowhere; its over-all conditions must keep
holding until it ends; the task's TILs have to move to the new time origin. Figure 1's task
Pi' handles it, and :func:`situated_problem` writes it as PDDL for an off-the-shelf planner:

- the new time origin is ``now + delay`` (``delay``: the time the planner is expected to take;
  the plan must be executable when it returns). Executing actions expected to end before the
  origin, and TILs before it, are applied to the initial state in time order;
- every other executing action ``a`` (expected end ``t_a + d_a``) gives TILs at
  ``t_a + d_a - origin`` for each of its end effects (Figure 1 prints ``eff_start``; the end
  effects are what is still to happen);
- ``e_a`` ("a has ended") guards the snap actions that would delete a fact of ``a``'s over-all
  condition. We write it lifted, per protected fact: ``(planexec_lock_P args)`` is true in the
  initial state and removed by a TIL at the end of the last executing action protecting
  ``(P args)``, and every schema that deletes ``P`` at start (at end) gets the condition
  ``(not (planexec_lock_P ...))`` at start (at end) on the deleted atom's arguments. For a
  ground action this is exactly Figure 1's ``cond(a') = cond(a) + {e_b | del(a) & inv(b)}``,
  without grounding the domain. A negative over-all condition ``(not (P args))`` locks the
  schemas that add ``P`` the same way (``planexec_lock_not_P``);
- future TILs are shifted by ``-origin``; past ones are dropped (already in the state);
- numeric end effects of executing actions (``recharge`` assigns the battery at its end)
  cannot be TILs in PDDL2.1: they are applied to the initial values. This is sound when no
  other action touches those fluents before the action ends (true in the delivery domain: the
  locks keep the recharging robot where it is) and is documented as an approximation.

Baseline B (``wait_for_executing=True``): the same task, plus a fact ``(planexec_go)``
that one TIL adds when the last executing action ends and that every action needs at its
start: nothing new starts until everything executing has finished, but the planner still
plans while they run.

The result also carries the :class:`~planexec_env.plans.graph.PlanContext` of the new plan
(initial state, relative TILs, locks), so that the plan graph, the mask and the executor see
the same dynamic initial state as the planner did.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple, cast

import numpy as np

from ..plans.graph import PlanContext
from ..task import sexpr
from ..task.model import Task
from ..task.writer import number_literal, problem_text
from ..plans.time_triggered import round_time

LOCK_PREFIX = "planexec_lock_"
GO_FACT = "planexec_go"


@dataclass(frozen=True)
class ExecutingAction:
    """An action occurrence still executing: ground action index, absolute start time and
    the absolute time it is expected to end."""

    action: int
    start: float
    expected_end: float


@dataclass
class SituatedProblem:
    """The replanning task Pi' as PDDL texts, with its time origin and plan context."""

    domain: str
    problem: str
    origin: float                     # absolute time of the new plan's time 0
    context: PlanContext              # its initial state, relative TILs and locks


def _atom(text: str) -> Tuple[str, Tuple[str, ...]]:
    parts = text.strip("()").split()
    return parts[0], tuple(parts[1:])


def _predicate_decls(domain: List) -> Dict[str, List]:
    # a predicate declaration starts with its name
    return {cast(str, decl[0]): decl for decl in sexpr.section(domain, ":predicates")[1:]
            if isinstance(decl, list) and decl}


def _literal_effects(effect, timing_default: str):
    """``(timing, positive, predicate, args)`` for every propositional effect."""
    for item in sexpr.conjuncts(effect):
        timing = timing_default
        if isinstance(item, list) and item and item[0] == "at" and len(item) == 3:
            timing, item = cast(str, item[1]), item[2]  # (at start|end effect)
        if not isinstance(item, list) or not item:
            continue
        positive = True
        if item[0] == "not":
            positive, item = False, item[1]
        if isinstance(item, list) and item and item[0] not in ("increase", "decrease", "assign",
                                                              "scale-up", "scale-down", "when",
                                                              "forall"):
            yield timing, positive, item[0], item[1:]


def lock_domain(domain_text: str, locked: Sequence[Tuple[str, bool]], *,
                wait_fact: bool = False, extra_actions: Sequence[List] = (),
                extra_predicates: Sequence[str] = (), constants: Optional[Dict[str, str]] = None,
                source: str = "domain") -> str:
    """The domain with lock predicates for ``locked`` ``(predicate, positive)`` pairs (see
    the module docstring), the ``planexec_go`` gate when ``wait_fact``, and
    ``extra_actions`` (s-expressions) appended; ``constants`` (object -> type) are the
    objects the extra actions name, declared as the domain's ``:constants``."""
    # a domain text is a (define ...) list, never a bare atom
    domain = cast(List[sexpr.SExpr], sexpr.parse(domain_text, source))
    if constants:
        declared = []
        for obj, typ in constants.items():
            declared += [obj, "-", typ]
        at = next(k for k, c in enumerate(domain) if isinstance(c, list) and c
                  and c[0] in (":predicates", ":functions")) if len(domain) > 2 else len(domain)
        domain.insert(at, [":constants", *declared])
    decls = _predicate_decls(domain)
    predicates = sexpr.section(domain, ":predicates")
    names: Dict[Tuple[str, bool], str] = {}
    for pred, positive in sorted(set(locked)):
        if pred not in decls:
            raise KeyError(f"{source}: no predicate {pred!r} to protect")
        name = f"{LOCK_PREFIX}{'' if positive else 'not_'}{pred}"
        names[(pred, positive)] = name
        predicates.append([name, *decls[pred][1:]])
    if wait_fact:
        predicates.append([GO_FACT])
    predicates.extend([name] for name in extra_predicates)
    for action in list(sexpr.actions(domain)):
        effect = sexpr.field_value(action, ":effect")
        for timing, positive, pred, args in list(_literal_effects(effect, "start")):
            # a delete threatens a positive protected fact, an add a negative one
            lock = names.get((pred, not positive))
            if lock is not None:
                sexpr.add_condition(action, timing, ["not", [lock, *args]])
        if wait_fact:
            sexpr.add_condition(action, "start", [GO_FACT])
    domain.extend(copy.deepcopy(list(extra_actions)))
    return sexpr.to_text(domain) + "\n"


def situated_problem(task: Task, props: int, values: np.ndarray,
                     executing: Sequence[ExecutingAction], now: float,
                     tils: Sequence[Tuple[float, int, bool]] = (), *, delay: float = 0.0,
                     wait_for_executing: bool = False, extra_actions: Sequence[List] = (),
                     extra_init: Sequence[str] = (), extra_predicates: Sequence[str] = (),
                     extra_goals: Sequence[str] = (), name: str = "") -> SituatedProblem:
    """Pi' of Figure 1 (or baseline B with ``wait_for_executing``) for replanning at ``now``.

    ``tils`` are the task's TILs still to come, absolute; ``executing`` the action occurrences
    that have started and not ended. ``extra_actions``/``extra_init`` let bail-out generators
    add their actions, facts, 0-ary predicates and goals. Returns the PDDL texts, the origin and the
    plan context.
    """
    origin = now + max(0.0, delay)
    values = np.array(values, dtype=np.float64, copy=True)
    happenings: List[Tuple[float, int, int, bool]] = []   # (time, order, prop, value)
    for t, p, v in tils:
        happenings.append((t, 1, p, v))
    protect: Dict[Tuple[int, bool], float] = {}
    last_end = origin
    for ex in executing:
        action = task.actions[ex.action]
        end = max(ex.expected_end, now)
        if action.end is not None:
            for p in action.end.delete:
                happenings.append((end, 0, int(p), False))
            for p in action.end.add:
                happenings.append((end, 0, int(p), True))
            values = action.end.apply_values(values)
        if end > origin:
            last_end = max(last_end, end)
            for p in action.inv_pos:
                protect[(int(p), True)] = max(protect.get((int(p), True), end), end)
            for p in action.inv_neg:
                protect[(int(p), False)] = max(protect.get((int(p), False), end), end)
    # ends before starts at equal times; deletes before adds (PDDL2.1) within an end
    happenings.sort(key=lambda h: (h[0], h[1], h[3]))
    state = props
    future: List[Tuple[float, int, bool]] = []
    for t, _, p, v in happenings:
        if t <= origin:
            state = state | (1 << p) if v else state & ~(1 << p)
        else:
            future.append((t - origin, p, v))

    locked_preds = set()
    init_extra = list(extra_init)
    context_locks = []
    for (p, positive), end in sorted(protect.items()):
        pred, args = _atom(task.propositions[p])
        locked_preds.add((pred, positive))
        atom = f"({LOCK_PREFIX}{'' if positive else 'not_'}{pred} {' '.join(args)})"
        init_extra.append(atom)
        init_extra.append(f"(at {number_literal(round_time(end - origin))} (not {atom}))")
        bit = 1 << p
        context_locks.append((bit if positive else 0, 0 if positive else bit, end - origin))
    if wait_for_executing:
        if last_end > origin:
            init_extra.append(f"(at {number_literal(round_time(last_end - origin))} ({GO_FACT}))")
        else:
            init_extra.append(f"({GO_FACT})")
    constants = _objects_named(task, extra_actions)
    domain = lock_domain(task.domain_pddl, sorted(locked_preds), wait_fact=wait_for_executing,
                         extra_actions=extra_actions, extra_predicates=extra_predicates,
                         constants=constants, source=task.source[0] or "domain")
    future = [(round(t, 6), p, v) for t, p, v in future]
    problem = problem_text(task, state, values, tils=future,
                           name=name or f"{task.name}_situated", extra_init=init_extra,
                           extra_goals=extra_goals, constants=constants)
    gate = last_end - origin if wait_for_executing else 0.0
    context = PlanContext(state, tuple(future), tuple(context_locks), not_before=gate)
    return SituatedProblem(domain, problem, origin, context)



def _objects_named(task: Task, expressions) -> Dict[str, str]:
    """The task's objects that ``expressions`` mention (object -> its type)."""
    found: Dict[str, str] = {}

    def walk(e):
        if isinstance(e, str):
            if e in task.objects:
                found[e] = task.objects[e]
        else:
            for x in e:
                walk(x)
    walk(list(expressions))
    return dict(sorted(found.items()))
