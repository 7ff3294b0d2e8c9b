"""TaskSummary: what of a task and its initial plan sizes an env's spaces, recorded beforehand.

An env over many tasks sizes its observation and action spaces from all of them (the largest
plan, the most propositions, ...). Compiling every task to learn that is most of the cost of
making the env from empty caches (about 0.4 s a task: 15 s for the paper suite's 39). The
shipped suites record each task's summary in their manifests, so an env over them compiles a
task, and checks its reference plan, only when a reset first draws it; the summary is checked
against the compiled task then.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Optional, Tuple

from ..plans.graph import build_plan_graph
from ..plans.time_triggered import TimeTriggeredPlan
from ..task import Task


@dataclass(frozen=True)
class TaskSummary:
    """What sizes an env's layout, of one task with its initial plan.

    Attributes:
        props, fluents, tils: the compiled task's propositions, numeric fluents and TILs.
        owners: the objects of the env's ``owner_type`` (the PettingZoo env's agents), in
            declaration order.
        schemas: the action schemas of its ground actions, sorted.
        plan_steps: the initial plan's steps.
        plan_edges: the edges of the initial plan's graph.
    """

    props: int
    fluents: int
    tils: int
    owners: Tuple[str, ...]
    schemas: Tuple[str, ...]
    plan_steps: int
    plan_edges: int

    @classmethod
    def of(cls, task: Task, plan: TimeTriggeredPlan, owner_type: str = "robot") -> TaskSummary:
        """The summary of a compiled task and its initial plan."""
        return cls(task.num_props, task.num_fluents, len(task.tils),
                   tuple(task.objects_of_type(owner_type)),
                   tuple(sorted({a.schema for a in task.actions})), len(plan.steps),
                   len(build_plan_graph(task, plan).edges))

    def to_json(self) -> dict:
        """The summary as a JSON-able dict (a manifest's ``summary`` record)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, record: Optional[dict]) -> Optional[TaskSummary]:
        """The summary of a manifest record (None for None); ValueError on a malformed one."""
        if record is None:
            return None
        names = [f.name for f in fields(cls)]
        if not isinstance(record, dict) or sorted(record) != sorted(names):
            raise ValueError(f"a task summary has the keys {', '.join(names)}; got {record!r}")
        return cls(int(record["props"]), int(record["fluents"]), int(record["tils"]),
                   tuple(str(x) for x in record["owners"]),
                   tuple(str(x) for x in record["schemas"]), int(record["plan_steps"]),
                   int(record["plan_edges"]))
