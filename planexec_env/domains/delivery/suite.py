"""The task suites: the shipped paper suite, the hard tier, and any folder of problem files.

- ``"paper"``: paper 000's 39 tasks (``suite/``, see :mod:`.make_suite`);
- ``"hard"``: the hard tier (``suite_hard/``, see :mod:`.make_hard_suite`); ``split="test"``
  (the default) is shipped as files, ``split="train"`` is made from seeds on demand;
- a folder: every ``*.pddl`` problem file in it (sorted by name), in the folder's
  ``domain.pddl`` when there is one, else in the Robot Delivery domain.

Each entry carries what the evaluation tables need (orders, deadlines) and, for the shipped
suites, its reference plan: the best plan known, which is the env's initial plan for it.
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional, Tuple, cast

from . import DOMAIN_FILE, HERE, SUITE_DIR
from ...task import load_task, sexpr

HARD_DIR = HERE / "suite_hard"
SPLITS = ("test", "train")


@dataclass(frozen=True)
class SuiteEntry:
    """One task of a suite.

    Attributes:
        name: the task's name (unique in its suite).
        problem_file, domain_file: its PDDL files.
        deadlines: whether its goals have due times (TILs that delete facts).
        params: the generator's parameters (``orders``, ...), or what is known of a file.
        deadline: the orders' due time, when they share one.
        plan_file: its reference plan (the env's initial plan), or None: planned at reset.
        best_makespan, lower_bound: the reference plan's makespan and a proven lower bound.
        summary: what of the task and its reference plan sizes an env's spaces
            (:class:`~planexec_env.envs.summary.TaskSummary`'s JSON record), or None; an env
            over the suite then compiles the task only when a reset first draws it.
    """

    name: str
    problem_file: str
    deadlines: bool
    params: dict = field(default_factory=dict)
    deadline: Optional[float] = None
    domain_file: str = str(DOMAIN_FILE)
    plan_file: Optional[str] = None
    best_makespan: Optional[float] = None
    lower_bound: Optional[float] = None
    summary: Optional[dict] = None

    @property
    def orders(self) -> Optional[int]:
        value = self.params.get("orders")
        return None if value is None else int(value)

    def task(self):
        return load_task(self.domain_file, self.problem_file)

    def source(self) -> Tuple[str, str, str]:
        """``(name, domain file, problem file)``, as DispatchEnv's ``tasks`` lists them."""
        return self.name, self.domain_file, self.problem_file


def load_suite(name: Optional[str] = "paper", split: Optional[str] = None) -> List[SuiteEntry]:
    """The entries of a suite, in manifest order (a manifest is read once per process).

    Args:
        name: ``"paper"``, ``"hard"`` or a folder of problem files.
        split: the hard tier's ``"test"`` (default) or ``"train"`` split; None for the others.

    Raises:
        ValueError: an unknown suite or split, a folder without problem files.
    """
    if split is not None and split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; choose one of {', '.join(SPLITS)}")
    if name == "paper":
        if split is not None:
            raise ValueError("the paper suite has no splits; --split is for --suite hard")
        return list(_entries(str(SUITE_DIR / "manifest.json")))
    if name == "hard":
        if split == "train":
            from .make_hard_suite import train_split

            return train_split()
        return list(_entries(str(HARD_DIR / "manifest.json")))
    if name is not None and Path(name).is_dir():
        if split is not None:
            raise ValueError(f"suite folder {name}: a folder has no splits")
        return folder_suite(name)
    raise ValueError(f"unknown suite {name!r}; the shipped suites are 'paper' and 'hard', or "
                     f"give a folder of PDDL problem files")


@functools.lru_cache(maxsize=8)
def _entries(manifest_file: str) -> Tuple[SuiteEntry, ...]:
    folder = Path(manifest_file).parent
    manifest = json.loads(Path(manifest_file).read_text())
    try:
        recorded = json.loads((folder / SUMMARIES).read_text())
    except FileNotFoundError:
        recorded = {}
    return tuple(entry_of({"summary": recorded.get(t["name"]), **t}, folder)
                 for t in manifest["tasks"])


def entry_of(record: dict, folder: Path) -> SuiteEntry:
    """A manifest record as a SuiteEntry (its files relative to ``folder``)."""
    plan = record.get("plan")
    return SuiteEntry(record["name"], str(folder / record["file"]), bool(record["deadlines"]),
                      record.get("params", {}), record.get("deadline"),
                      plan_file=None if plan is None else str(folder / plan),
                      best_makespan=record.get("best_makespan"),
                      lower_bound=record.get("lower_bound"), summary=record.get("summary"))


def summaries(entries: List[SuiteEntry]) -> List[dict]:
    """Each entry's :class:`~planexec_env.envs.summary.TaskSummary` record, from its compiled
    task and reference plan (what a manifest's ``summary`` records hold)."""
    from ...envs.summary import TaskSummary
    from ...planning.reference import shipped_plan

    out = []
    for e in entries:
        if e.plan_file is None:
            raise ValueError(f"{e.name}: no reference plan to summarise")
        task = e.task()
        plan = shipped_plan(task, e.plan_file).plan
        assert plan is not None  # a shipped plan is a solved result
        out.append(TaskSummary.of(task, plan).to_json())
    return out


#: each shipped suite's task summaries, beside its manifest: ``{task name: record}``
SUMMARIES = "summaries.json"


def write_summaries(folder: Path) -> None:
    """Records the summary of each task of the manifest in ``folder`` in its
    :data:`SUMMARIES` file, one task a line (make_suite and make_hard_suite call it after
    writing the tasks; ``python -m planexec_env.domains.delivery.make_suite --summaries``
    refreshes both shipped suites')."""
    _entries.cache_clear()  # the manifest may have just been written
    entries = list(_entries(str(Path(folder) / "manifest.json")))
    lines = [f" {json.dumps(e.name)}: {json.dumps(s)}"
             for e, s in zip(entries, summaries(entries))]
    (Path(folder) / SUMMARIES).write_text("{\n" + ",\n".join(lines) + "\n}\n")
    _entries.cache_clear()


_TIL_DELETE = re.compile(r"\(\s*at\s+[-+]?\d[\d.]*\s+\(\s*not\b", re.IGNORECASE)


def folder_suite(folder) -> List[SuiteEntry]:
    """Every problem file of ``folder`` (``*.pddl`` but ``domain.pddl``, sorted by name) in
    ``folder/domain.pddl``, or in the Robot Delivery domain when the folder has none. A
    problem with a TIL that deletes a fact counts as one with deadlines; its number of goal
    facts is its ``orders``. ``folder/plans/NAME.plan``, where it exists, is the task's
    reference plan (the shipped suites' layout), checked when first used."""
    path = Path(folder)
    domain = path / "domain.pddl"
    files = sorted(p for p in path.glob("*.pddl") if p.name != "domain.pddl")
    if not files:
        raise ValueError(f"suite folder {path}: no PDDL problem files (*.pddl) in it")
    entries = []
    for problem in files:
        text = problem.read_text()
        plan = path / "plans" / f"{problem.stem}.plan"
        entries.append(SuiteEntry(problem.stem, str(problem), bool(_TIL_DELETE.search(text)),
                                  {"orders": _goal_count(text, problem)},
                                  domain_file=str(domain if domain.exists() else DOMAIN_FILE),
                                  plan_file=str(plan) if plan.exists() else None))
    names = [e.name for e in entries]
    if len(set(names)) != len(names):
        raise ValueError(f"suite folder {path}: two problem files share a name")
    return entries


def _goal_count(text: str, source: Path) -> int:
    """The number of positive goal atoms of a problem text (the conjuncts of its ``:goal``
    that are not negated); ValueError naming ``source`` when it has no ``:goal``."""
    try:
        goal = sexpr.section(cast(List[sexpr.SExpr], sexpr.parse(text, str(source))),
                             ":goal")
    except KeyError:
        raise ValueError(f"{source}: not a PDDL problem file (no :goal)") from None
    return sum(1 for c in sexpr.conjuncts(goal[1] if len(goal) > 1 else None)
               if isinstance(c, list) and c and c[0] != "not")

