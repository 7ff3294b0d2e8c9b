"""Paper 003's experiments in our setting: the estimation model's training, Table 2 (the first
three repairing structures per problem) and Tables 3-4 (repairing failures in the first window
with the repairing tree, LPG-ADAPT and LAMA).

Instances: the Mars exploration suite (12 problems) and the vehicle-routing suite (10), sizes
of the paper's Table 2 (``planexec_env.domains.mars`` / ``logistics``), planned by the planning
service (LAMA, Fast Downward's ``lama-first``). Training trees come from other problems of the
same sizes (seed 1), so the model is not fitted on the trees it predicts.

Failures (section 7.2): for each position ``k`` of the first window, the plan runs correctly up
to ``a_k`` and one change to the state makes ``a_{k+1}`` fail (its regressed state no longer
holds): A1 the rover is not where the navigation starts, A2 the path is blocked
(``can_traverse`` removed), B1 the sample is lost before sampling (it must be sought again),
B2 the camera loses its calibration, C the rover's equipment breaks (another rover must do it),
D a positive failure (the action's effects happen by themselves). Every system repairs from the
changed state: the repairing tree (search time in the tree built before execution, as the
paper measures), LPG-ADAPT (LPG-td ``-input_plan`` with the remaining plan) and LAMA from
scratch (wall time of the planner process, the overhead of calling a deliberative planner
included). A plan counts only if it reaches the goal in simulation from the changed state.
"""

from __future__ import annotations

import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from planexec_env.domains import logistics, mars
from planexec_env.planning import make_planner, plan_task
from planexec_env.planning.schedule import ground_steps
from planexec_env.task import load_task
from planexec_env.task.model import Task
from planexec_env.task.sas import regressed_plan
from planexec_env.plans.retiming import retime
from planexec_env.task.sequential import reaches_goal, sequential_view, simulate
from planexec_env.task.writer import problem_text

import baselines.repair_tree as rt
from baselines.repair_tree import (MAX_DEPTH, MAX_LENGTH, EstimationModel, ReactiveMonitor,
                                   build_tree, multi_valued, reused, window_features)

from .runs import read_rows, sweep

DOMAINS = {"mars": mars, "logistics": logistics}
#: predicates the failures change that no action changes (kept out of static folding)
DYNAMIC = {"mars": ("can_traverse", "equipped_for_soil_analysis",
                    "equipped_for_rock_analysis", "equipped_for_imaging"),
           "logistics": ()}
SYSTEMS = ("tree", "lpg_adapt", "lama")


@dataclass
class Instance:
    domain: str
    name: str
    problem_file: str
    task: Task
    plan: List[int]


def instances(domain: str, folder: Path, seed: int = 0, planner: str = "lama",
              time_limit: float = 60.0) -> List[Instance]:
    """The domain's paper suite, written to ``folder`` and planned (problems the planner does
    not solve are left out)."""
    package = DOMAINS[domain]
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for problem in package.paper_suite(seed):
        path = folder / f"{problem.name}_s{seed}.pddl"
        path.write_text(problem.to_pddl())
        task = load_task(package.DOMAIN_FILE, path, dynamic=DYNAMIC[domain])
        result = plan_task(task, planner=planner, time_limit=time_limit)
        if not result.solved:
            continue
        out.append(Instance(domain, problem.name, str(path), task,
                            [a.index for a in ground_steps(task, result.plan)]))
    return out


# --- the estimation model ----------------------------------------------------------------------

def training_samples(items: Sequence[Instance], per_instance: int = 16,
                     max_length: int = MAX_LENGTH, max_depth: int = MAX_DEPTH,
                     time_cap: float = 2.0, seed: int = 0
                     ) -> List[Tuple[Tuple[float, ...], int, float]]:
    """Random windows ``(l, d)`` of each instance's plan, their trees built (Algorithm 1):
    ``(x1..x7, nodes, seconds)`` per complete tree."""
    rng = np.random.default_rng(seed)
    samples = []
    for item in items:
        mv = multi_valued(item.task)
        regressed = regressed_plan(mv, item.plan)
        n = len(item.plan)
        for _ in range(per_instance):
            length = int(rng.integers(1, min(max_length, n) + 1))
            start = int(rng.integers(0, n - length + 1))
            depth = int(rng.integers(length + 1, max(length + 2, max_depth + 1)))
            tree = build_tree(mv, item.plan, start, length, depth, regressed, time_cap=time_cap)
            if tree.complete and tree.size > 1:
                features = window_features(mv, regressed[start + length],
                                           item.plan[start:start + length], depth)
                samples.append((features, tree.size, tree.build_time))
    return samples


def fit_model(items: Sequence[Instance], **kwargs):
    return EstimationModel.fit(training_samples(items, **kwargs))


# --- Table 2 -----------------------------------------------------------------------------------

def first_trees(item: Instance, model, latency: float = 1.0, count: int = 3) -> dict:
    """The first ``count`` repairing structures of the anytime loop for one instance."""
    monitor = ReactiveMonitor(item.task, item.plan, latency, model)
    for _ in range(count):
        if monitor.build_next() is None:
            break
    return {"domain": item.domain, "name": item.name, "plan_length": len(item.plan),
            "trees": [vars(r) for r in monitor.records]}


def table2(rows: Sequence[dict]) -> str:
    """Markdown: per problem, for T1..T3: |Pi_A| left, (l, d), t_s, build time, nodes."""
    head = "| domain | problem | " + " | ".join(
        f"T{i} Pi_A | T{i} l,d | T{i} t_s | T{i} t_T | T{i} N" for i in (1, 2, 3)) + " |"
    lines = [head, "|" + "---|" * (2 + 15)]
    total = in_time = 0
    for row in rows:
        cells = [row["domain"], row["name"]]
        for k in range(3):
            if k < len(row["trees"]):
                t = row["trees"][k]
                total += 1
                in_time += t["build_time"] <= t["time_limit"]
                cells += [str(t["remaining"]), f"{t['length']}, {t['depth']}",
                          f"{t['time_limit']:.2f}", f"{t['build_time']:.3f}", str(t["nodes"])]
            else:
                cells += [""] * 5
        lines.append("| " + " | ".join(cells) + " |")
    share = 100.0 * in_time / total if total else 0.0
    lines.append("")
    lines.append(f"{in_time} of {total} trees built within their time limit ({share:.0f}%).")
    return "\n".join(lines) + "\n"


# --- Tables 3 and 4 ----------------------------------------------------------------------------

@dataclass(frozen=True)
class FailureCase:
    domain: str
    name: str               # instance + failure id
    instance: str
    position: int           # the failing action's index in the plan
    kind: str               # A1, A2, B1, B2, C, D
    change: Tuple[Tuple[str, bool], ...]    # (proposition, new value)


def _state_before(task: Task, plan: Sequence[int], k: int) -> int:
    return simulate(task, plan[:k])[1]


def _changes(task: Task, action, props: int, rng) -> Dict[str, List[Tuple[str, bool]]]:
    """The failures of each kind that apply to ``action`` (the next one to run)."""
    schema, args = action.schema, action.args
    out: Dict[str, List[Tuple[str, bool]]] = {}
    if schema == "navigate":
        rover, here, there = args
        others = [w for w in task.objects_of_type("waypoint") if w not in (here, there)]
        if others:
            w = str(rng.choice(others))
            out["A1"] = [(f"(at {rover} {here})", False), (f"(at {rover} {w})", True)]
        out["A2"] = [(f"(can_traverse {rover} {here} {there})", False)]
    elif schema in ("sample_soil", "sample_rock"):
        kind = schema.split("_")[1]
        rover, _, where = args
        out["B1"] = [(f"(at_{kind}_sample {where})", False)]
        out["C"] = [(f"(equipped_for_{kind}_analysis {rover})", False)]
    elif schema == "take_image":
        rover, _, _, camera, _ = args
        out["B2"] = [(f"(calibrated {camera} {rover})", False)]
    seq = sequential_view(task)[action.index]
    effects = [(task.propositions[p], False) for p in seq.delete.tolist()]
    effects += [(task.propositions[p], True) for p in seq.add.tolist()]
    out["D"] = effects
    return out


def _apply(task: Task, props: int, change) -> Optional[int]:
    for prop, value in change:
        index = task.prop_index.get(prop)
        if index is None:
            return None
        props = props | (1 << index) if value else props & ~(1 << index)
    return props


def failure_cases(item: Instance, window: int, seed: int = 0) -> List[FailureCase]:
    """Every applicable failure of each of the first ``window`` actions, kept when plan
    monitoring sees it (the failing action's regressed state no longer holds)."""
    mv = multi_valued(item.task)
    regressed = regressed_plan(mv, item.plan)
    rng = np.random.default_rng([seed, len(item.plan)])
    cases = []
    for k in range(min(window, len(item.plan))):
        props = _state_before(item.task, item.plan, k)
        action = item.task.actions[item.plan[k]]
        for kind, change in sorted(_changes(item.task, action, props, rng).items()):
            changed = _apply(item.task, props, change)
            if changed is None or not regressed[k] & ~mv.state(changed):
                continue
            cases.append(FailureCase(item.domain, f"{item.name}_a{k + 1}_{kind}", item.name, k,
                                     kind, tuple(change)))
    return cases


def run_failure(case: FailureCase, system: str, items: Dict[str, Instance], trees: Dict,
                time_limit: float = 30.0) -> dict:
    """One system on one failure: found, plan length, actions reused, time (ms)."""
    item = items[case.instance]
    task = item.task
    props = _apply(task, _state_before(task, item.plan, case.position), case.change)
    remaining = item.plan[case.position:]
    row = {"domain": case.domain, "name": case.name, "method": system, "kind": case.kind,
           "remaining": len(remaining), "found": False, "length": None, "reused": None,
           "time_ms": None, "reason": ""}
    new: Optional[List[int]] = None
    if system == "tree":
        monitor = trees.get(case.instance)
        if monitor is None:
            monitor = trees[case.instance] = ReactiveMonitor(task, item.plan)
            monitor.build_next()
        recovery = monitor.repair(props, task.init_values, case.position)
        row["time_ms"] = round(1000 * recovery.search_time, 3) if recovery else None
        if recovery is None:
            row["reason"] = "no repair in the tree"
        else:
            new = recovery.plan
    else:
        text = problem_text(task, props, task.init_values, name=f"{case.name}_repair")
        began = time.perf_counter()
        if system == "lpg_adapt":
            old = retime(task, remaining)
            result = make_planner("lpg").adapt(task.domain_pddl, text, old, time_limit)
        elif system == "lama":
            result = make_planner("lama").solve_pddl(task.domain_pddl, text, time_limit)
        else:
            raise ValueError(f"unknown system {system!r}; choose one of {SYSTEMS}")
        row["time_ms"] = round(1000 * (time.perf_counter() - began), 1)
        if result.solved:
            try:
                new = [a.index for a in ground_steps(task, result.plan)]
            except KeyError as e:
                row["reason"] = str(e)[:200]
        else:
            row["reason"] = result.reason[:200]
    if new is not None:
        if reaches_goal(task, new, props, task.init_values):
            row.update(found=True, length=len(new), reused=reused(remaining, new))
        else:
            row["reason"] = "the plan does not reach the goal from the changed state"
    return row


def run_failures(cases: Sequence[FailureCase], items: Dict[str, Instance], out: Path,
                 systems: Sequence[str] = SYSTEMS, time_limit: float = 30.0) -> List[dict]:
    trees: Dict = {}
    return sweep(run_failure, cases, out, systems, items=items, trees=trees,
                 time_limit=time_limit)


def table3(rows: Sequence[dict], systems: Sequence[str] = SYSTEMS) -> str:
    """Markdown: per failure, each system's reused actions, plan length and time (ms)."""
    by = {(r["name"], r["method"]): r for r in rows}
    names = sorted({r["name"] for r in rows})
    head = "| failure | type | Pi_A | " + " | ".join(
        f"{s} reused | {s} Pi' | {s} ms" for s in systems) + " |"
    lines = [head, "|" + "---|" * (3 + 3 * len(systems))]
    for name in names:
        first = next(by[(name, s)] for s in systems if (name, s) in by)
        cells = [name, first["kind"], str(first["remaining"])]
        for s in systems:
            r = by.get((name, s))
            if r is None or not r["found"]:
                cells += ["X", "X", "" if r is None or r["time_ms"] is None
                          else f"{r['time_ms']:g}"]
            else:
                cells += [str(r["reused"]), str(r["length"]), f"{r['time_ms']:g}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table4(rows: Sequence[dict], systems: Sequence[str] = SYSTEMS) -> str:
    """Markdown: per system, stability (% of the remaining plan reused), the change in plan
    length and time (ms), mean and standard deviation over the failures every system repaired;
    the median time and the repairs found over all failures."""
    names = sorted({r["name"] for r in rows})
    by = {(r["name"], r["method"]): r for r in rows}
    common = [n for n in names if all((n, s) in by and by[(n, s)]["found"] for s in systems)]
    lines = [f"Over the {len(common)} failures all systems repaired "
             f"({len(names)} failures in all).", "",
             "| system | found | stability % mean | sd | delta Pi mean | sd | ms mean | sd "
             "| ms median |", "|---|---|---|---|---|---|---|---|---|"]

    def stats(values):
        return (statistics.fmean(values), statistics.pstdev(values)) if values else (0, 0)

    for s in systems:
        mine = [by[(n, s)] for n in common]
        stab = stats([100.0 * r["reused"] / r["remaining"] for r in mine])
        delta = stats([r["length"] - r["remaining"] for r in mine])
        ms = stats([r["time_ms"] for r in mine])
        found = sum(by[(n, s)]["found"] for n in names if (n, s) in by)
        median = statistics.median([r["time_ms"] for r in mine]) if mine else 0.0
        lines.append(f"| {s} | {found}/{len(names)} | {stab[0]:.0f} | {stab[1]:.0f} | "
                     f"{delta[0]:.2f} | {delta[1]:.2f} | {ms[0]:.2f} | {ms[1]:.2f} | "
                     f"{median:.3f} |")
    return "\n".join(lines) + "\n"


def repair_tree_command(*, out: Union[str, Path] = "results/repair_tree", fit: bool = False,
                        ship: bool = False, tables: Sequence[str] = ("2", "3"),
                        latency: float = 1.0, planner: str = "lama", seed: int = 0,
                        time_limit: float = 30.0) -> int:
    """``planexec repair-tree``: with ``fit``, first fits the estimation model on training
    trees of this machine (saved as the user's model and in ``out``; with ``ship`` also over
    the packaged one); then paper 003's ``tables`` (2: the first trees, 3: repairs, Tables
    3-4; resuming the rows already in ``out``), written to ``out/tables.md`` and printed."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if fit:
        train = []
        for domain in DOMAINS:
            train += instances(domain, out / "train", seed=seed + 1, planner=planner)
        model = fit_model(train)
        model.save(rt.user_model_file())
        model.save(out / "model.json")
        if ship:
            model.save(rt.MODEL_FILE)
        print(f"estimation model fitted on {model.samples} trees: {rt.user_model_file()}")
    model = rt.default_model()
    items = {d: instances(d, out / "tasks", seed=seed, planner=planner) for d in DOMAINS}
    text = f"Estimation model: {model.samples} trees, fitted on {model.machine}.\n\n"
    if "2" in tables:
        path = out / "table_2.jsonl"
        rows = {r["name"]: r for r in read_rows(path)}
        with path.open("a") as f:
            for domain in DOMAINS:
                for item in items[domain]:
                    if item.name not in rows:
                        rows[item.name] = first_trees(item, model, latency)
                        f.write(json.dumps(rows[item.name]) + "\n")
                        f.flush()
        text += "### Table 2: the first three repairing structures\n\n" + table2(
            [rows[i.name] for d in DOMAINS for i in items[d]])
    if "3" in tables:
        mars = {i.name: i for i in items["mars"]}
        cases = []
        for item in mars.values():
            window = first_trees(item, model, latency, count=1)["trees"][0]["length"]
            cases += failure_cases(item, window, seed=seed)
        failures = run_failures(cases, mars, out / "failure_runs.jsonl", time_limit=time_limit)
        text += ("\n### Table 3: repairing failures in the first window (Mars)\n\n"
                 + table3(failures) + "\n### Table 4: summary\n\n" + table4(failures))
    (out / "tables.md").write_text(text)
    print(text)
    return 0


__all__ = ["DOMAINS", "FailureCase", "Instance", "SYSTEMS", "failure_cases", "first_trees",
           "fit_model", "instances", "read_rows", "repair_tree_command", "run_failure",
           "run_failures", "table2", "table3", "table4", "training_samples"]
