"""Plan validation with unified-planning's time-triggered plan validator (cold path)."""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from fractions import Fraction

from ..task.loader import up_problem
from ..task.model import Task
from ..plans.time_triggered import TimeTriggeredPlan
from .schedule import ground_steps


@dataclass(frozen=True)
class Validation:
    valid: bool
    reason: str = ""

    def __bool__(self) -> bool:
        return self.valid


def _fraction(x: float) -> Fraction:
    return Fraction(repr(round(float(x), 6)))


def to_up_plan(problem, plan: TimeTriggeredPlan):
    # unified-planning's model (0.4 s) and kairos load on first use: import planexec_env
    # needs neither
    import unified_planning.plans as upp

    em = problem.environment.expression_manager
    timed = []
    for step in plan.steps:
        action = problem.action(step.action)
        args = [em.ObjectExp(problem.object(a)) for a in step.args]
        duration = None if step.duration is None else _fraction(step.duration)
        timed.append((_fraction(step.start), upp.ActionInstance(action, args), duration))
    return upp.TimeTriggeredPlan(timed, problem.environment)


def validate(task: Task, plan: TimeTriggeredPlan) -> Validation:
    """Whether ``plan`` solves ``task``, by unified-planning's TimeTriggeredPlanValidator."""
    try:
        ground_steps(task, plan)
    except KeyError as e:
        return Validation(False, str(e).strip("'\""))
    return validate_texts(task.domain_pddl, task.problem_pddl, plan)


def validate_texts(domain_text: str, problem_text: str, plan: TimeTriggeredPlan) -> Validation:
    """Whether ``plan`` solves the PDDL problem given as texts (no compiled Task needed: the
    replanning tasks of paper 001 add predicates and actions to the domain)."""
    from unified_planning.engines.plan_validator import TimeTriggeredPlanValidator
    from unified_planning.engines.results import ValidationResultStatus

    problem = up_problem(domain_text, problem_text)
    try:
        up_plan = to_up_plan(problem, plan)
    except Exception as e:  # an unknown action or object name
        return Validation(False, f"plan does not fit the task: {e}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            # _validate skips the kind check, which refuses UNDEFINED_INITIAL_NUMERIC (the
            # delivery domain leaves (distance ?w ?w) undefined). Steps over undefined values
            # are rejected first by ground_steps: the Task pruned those groundings.
            result = TimeTriggeredPlanValidator()._validate(problem, up_plan)
        except Exception as e:  # e.g. conflicting effects at one instant
            return Validation(False, f"{type(e).__name__}: {e}")
    if result.status == ValidationResultStatus.VALID:
        return Validation(True)
    reasons = [m.message for m in result.log_messages or []]
    text = result.reason.name.lower() if result.reason is not None else "invalid"
    if getattr(result, "inapplicable_action", None) is not None:
        text += f": {result.inapplicable_action}"
    text = "; ".join([text] + reasons)
    return Validation(False, text)


@functools.lru_cache(maxsize=8)
def _kairos_domain(domain_text: str):
    import kairos

    return kairos.parse_domain(domain_text, "domain.pddl")


@functools.lru_cache(maxsize=64)
def _kairos_problem(domain_text: str, problem_text: str):
    import kairos

    return kairos.parse_problem(problem_text, _kairos_domain(domain_text), "problem.pddl")


def check_texts(domain_text: str, problem_text: str, plan: TimeTriggeredPlan,
                epsilon: float = 0.001) -> Validation:
    """Whether ``plan`` solves the problem, by Kairos' validator (VAL's PDDL2.1 semantics,
    mutex happenings ``epsilon`` apart): about 0.5 ms, where :func:`validate_texts` takes
    about 300 ms, so the planner portfolio and action elimination check every candidate with
    it (action elimination confirms its result with unified-planning's validator)."""
    import kairos

    try:
        problem = _kairos_problem(domain_text, problem_text)
        parsed = kairos.parse_plan(plan.to_text(), "plan")
    except kairos.PddlError as e:
        return Validation(False, f"plan does not fit the task: {str(e).splitlines()[0]}")
    options = kairos.ValidateOptions()
    options.epsilon = float(epsilon)
    report = kairos.validate(problem, parsed, options)
    if report.valid:
        return Validation(True)
    notes = [str(d) for d in report.diagnostics][:3]
    return Validation(False, "; ".join([f"kairos: {report.status.name.lower()}"] + notes))
