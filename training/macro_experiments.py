"""Paper 002's experiment in our setting: repair cases on numeric domains (ZenoTravel,
DriverLog with fuel, Satellite, Rovers, Depots), solved by CLMA, SPMA, LPG-ADAPT and replanning from
scratch; IPC scores (Table 1) and the cpu-time distribution (Figure 2).

A case: a generated instance (sizes growing with the instance number), its plan (Kairos), and
a perturbation of up to 3 initial facts or resources and up to 3 goals (each domain
package's ``perturb``). Every system repairs the old plan for the
perturbed problem within ``time_limit`` seconds; a result counts only if unified-planning's
validator accepts it for the perturbed problem.

Systems: ``clma`` and ``spma`` (macros beside every ground action, Kairos on the enhanced
grounded domain), ``lpg_adapt`` (LPG-td ``-input_plan`` with the old plan, on the lifted
domain), ``scratch`` (Kairos on the lifted domain, the paper's "Metric-FF from scratch") and
``scratch_grounded`` (Kairos on the same grounded domain as the macro systems, without macros:
what the macros add, all else equal).

IPC scores per system (paper 002): coverage = solved cases; time = sum over solved cases of
``best time / time``; distance = sum of ``(1 + best D) / (1 + D)`` (D, the plan distance to the
old plan, can be 0, so both sides get +1). Unsolved cases score 0.

Rows go to a JSON-lines file as each run ends; a rerun skips what is there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Sequence, Union

import numpy as np
from tqdm import tqdm

from baselines.macro_repair import LpgAdaptRepairer, MacroRepairer, plan_distance

from planexec_env.domains import depots, driverlog, rovers, satellite, zenotravel
from planexec_env.planning import plan_task
from planexec_env.planning.schedule import ground_steps
from planexec_env.planning.validate import validate
from planexec_env.sim.repair import RepairRequest, RepairResult
from planexec_env.task import load_task

from .runs import read_rows, sweep

SYSTEMS = ("clma", "spma", "lpg_adapt", "scratch", "scratch_grounded")
#: per domain: its package and the generator arguments of instance k (the paper takes the
#: 10 hardest IPC instances; the first 10 are the default run, the rest larger)
DOMAINS = {
    "zenotravel": (zenotravel, ((5, 2, 4), (6, 2, 5), (6, 3, 6), (7, 3, 7), (8, 3, 8),
                                (8, 4, 9), (9, 4, 10), (10, 4, 11), (10, 5, 12), (11, 5, 13),
                                (12, 5, 14), (13, 6, 16), (14, 6, 17), (15, 7, 19),
                                (16, 7, 21))),
    "driverlog": (driverlog, ((5, 2, 2, 3), (6, 2, 2, 4), (6, 2, 3, 4), (7, 2, 3, 5),
                              (7, 3, 3, 5), (8, 3, 3, 6), (8, 3, 4, 6), (9, 3, 4, 7),
                              (10, 3, 4, 8), (10, 4, 4, 8), (11, 4, 5, 9), (12, 4, 5, 10))),
    "satellite": (satellite, ((2, 5, 3), (2, 6, 4), (3, 6, 5), (3, 7, 6), (3, 8, 7),
                              (4, 8, 8), (4, 9, 9), (4, 10, 10), (5, 11, 11), (5, 12, 12))),
    "rovers": (rovers, ((2, 5, 2, 3), (2, 6, 2, 4), (2, 7, 3, 5), (3, 7, 3, 5), (3, 8, 3, 6),
                        (3, 9, 4, 7), (4, 10, 4, 8), (4, 11, 4, 9), (4, 12, 5, 10),
                        (5, 13, 5, 11))),
    # depots grounds to places x crates^2 actions: the sizes stay below about 3000
    "depots": (depots, ((1, 1, 1, 3, 0), (1, 2, 1, 3, 0), (1, 2, 2, 4, 0), (1, 2, 2, 5, 0),
                        (2, 2, 2, 5, 0), (1, 2, 2, 5, 1), (2, 2, 2, 6, 0), (2, 2, 2, 6, 1),
                        (2, 2, 3, 6, 1), (2, 3, 2, 6, 1))),
}


@dataclass(frozen=True)
class RepairCase:
    domain: str
    name: str
    original_file: str
    perturbed_file: str
    old_plan: tuple            # (schema, args) per step, in plan order
    changes: tuple


def repair_cases(folder: Path, instances: int = 10, per_instance: int = 3, seed: int = 0,
                 time_limit: float = 60.0, domain: str = "zenotravel") -> List[RepairCase]:
    """``per_instance`` perturbations of each of the first ``instances`` sizes of ``domain``;
    instances whose original problem Kairos does not solve within ``time_limit`` are left
    out."""
    try:
        package, sizes = DOMAINS[domain]
    except KeyError:
        raise ValueError(f"unknown domain {domain!r}; choose one of {sorted(DOMAINS)}") from None
    folder.mkdir(parents=True, exist_ok=True)
    cases = []
    for k, size in enumerate(sizes[:instances]):
        problem = package.generate(seed + k, *size, name=f"{domain}_{k:02d}")
        original = folder / f"{problem.name}.pddl"
        original.write_text(problem.to_pddl())
        task = load_task(package.DOMAIN_FILE, original)
        result = plan_task(task, planner="kairos", time_limit=time_limit)
        if not result.solved:
            continue
        old = tuple((s.action, tuple(s.args)) for s in result.plan.steps)
        rng = np.random.default_rng([seed, k])
        for j in range(per_instance):
            changed = package.perturb(problem, rng, name=f"{domain}_{k:02d}_case{j}")
            path = folder / f"{changed.name}.pddl"
            path.write_text(changed.to_pddl())
            cases.append(RepairCase(domain, changed.name, str(original), str(path), old,
                                    changed.changes))
    return cases


def run_repair(case: RepairCase, system: str, time_limit: float = 30.0) -> Dict[str, object]:
    """One system on one case: solved (valid for the perturbed problem), cpu time, D."""
    task = load_task(DOMAINS[case.domain][0].DOMAIN_FILE, case.perturbed_file)
    try:
        old = [task.action(name, args).index for name, args in case.old_plan]
    except KeyError as e:
        raise ValueError(f"{case.name}: the old plan does not fit the perturbed task: {e}")
    request = RepairRequest(task, task.init_bits(), task.init_values.copy(), [], None, 0.0,
                            pending=tuple(old))
    began = time.perf_counter()
    if system in ("clma", "spma"):
        result = MacroRepairer(system, "kairos", time_limit).repair(request)
    elif system == "scratch_grounded":
        result = MacroRepairer("none", "kairos", time_limit).repair(request)
    elif system == "lpg_adapt":
        result = LpgAdaptRepairer("lpg", time_limit).repair(request)
    elif system == "scratch":
        planned = plan_task(task, planner="kairos", time_limit=time_limit, use_cache=False)
        result = RepairResult(planned.plan, planned.reason, planned.time, planned)
    else:
        raise ValueError(f"unknown system {system!r}; choose one of {SYSTEMS}")
    elapsed = time.perf_counter() - began
    row = {"domain": case.domain, "name": case.name, "method": system, "solved": False,
           "time": round(elapsed, 3),
           "distance": None, "length": None, "reason": result.reason[:200]}
    if result.ok:
        check = validate(task, result.plan)
        if check:
            new = [a.index for a in ground_steps(task, result.plan)]
            row.update(solved=True, distance=plan_distance(old, new), length=len(new))
        else:
            row["reason"] = f"invalid plan: {check.reason}"[:200]
    return row


def run_cases(cases: Sequence[RepairCase], out: Path, systems: Sequence[str] = SYSTEMS,
              time_limit: float = 30.0, progress=None) -> List[dict]:
    return sweep(run_repair, cases, out, systems, progress, time_limit=time_limit)


def ipc_scores(rows: List[dict], systems: Sequence[str] = SYSTEMS) -> Dict[str, Dict[str, float]]:
    """Coverage, time and distance scores per system (module docstring)."""
    by_case: Dict[str, Dict[str, dict]] = {}
    for r in rows:
        by_case.setdefault(r["name"], {})[r["method"]] = r
    scores = {s: {"coverage": 0.0, "time": 0.0, "distance": 0.0} for s in systems}
    for runs in by_case.values():
        solved = [r for m, r in runs.items() if m in systems and r["solved"]]
        if not solved:
            continue
        best_time = min(max(r["time"], 1e-3) for r in solved)
        best_distance = min(r["distance"] for r in solved)
        for r in solved:
            s = scores[r["method"]]
            s["coverage"] += 1
            s["time"] += best_time / max(r["time"], 1e-3)
            s["distance"] += (1 + best_distance) / (1 + r["distance"])
    return scores


def scores_table(rows: List[dict], systems: Sequence[str] = SYSTEMS) -> str:
    """Paper 002's Table 1 layout: per domain, the time, distance and coverage scores."""
    domains = sorted({r.get("domain", "zenotravel") for r in rows})
    lines = ["| Domain | Score | " + " | ".join(systems) + " |",
             "|" + "---|" * (len(systems) + 2)]
    for domain in domains:
        mine = [r for r in rows if r.get("domain", "zenotravel") == domain]
        scores = ipc_scores(mine, systems)
        cases = len({r["name"] for r in mine})
        for key in ("time", "distance", "coverage"):
            lines.append(f"| {domain} ({cases} cases) | {key} | "
                         + " | ".join(f"{scores[s][key]:.1f}" for s in systems) + " |")
    return "\n".join(lines) + "\n"


BINS = (0.1, 1.0, 10.0, 100.0)


def time_histogram(rows: List[dict], systems: Sequence[str] = SYSTEMS) -> str:
    """Figure 2 as a table: % of cases solved within each cpu-time interval."""
    cases = len({r["name"] for r in rows})
    edges = (0.0,) + BINS
    labels = [f"{lo:g}-{hi:g} s" for lo, hi in zip(edges, edges[1:])]
    lines = ["| system | " + " | ".join(labels) + " |", "|" + "---|" * (len(labels) + 1)]
    for s in systems:
        times = [r["time"] for r in rows if r["method"] == s and r["solved"]]
        counts = np.histogram(times, bins=edges)[0] if times else np.zeros(len(labels))
        lines.append(f"| {s} | " + " | ".join(f"{100 * c / max(cases, 1):.0f}%"
                                              for c in counts) + " |")
    return "\n".join(lines) + "\n"


def plot_histogram(rows: List[dict], path: Path, systems: Sequence[str] = SYSTEMS) -> None:
    import matplotlib  # for the figure only (0.2 s)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = max(len({r["name"] for r in rows}), 1)
    edges = (0.0,) + BINS
    x = np.arange(len(BINS))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    width = 0.8 / len(systems)
    for k, s in enumerate(systems):
        times = [r["time"] for r in rows if r["method"] == s and r["solved"]]
        counts = np.histogram(times, bins=edges)[0] if times else np.zeros(len(BINS))
        ax.bar(x + k * width, 100 * counts / cases, width, label=s)
    ax.set_xticks(x + 0.4 - width / 2)
    ax.set_xticklabels([f"{lo:g}-{hi:g} s" for lo, hi in zip(edges, edges[1:])])
    ax.set_ylabel("% of cases solved")
    ax.set_title("repair cases: cpu time (paper 002, Fig. 2)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def macro_repair_command(*, out: Union[str, Path] = "results/macro_repair",
                         domains: Sequence[str] = tuple(DOMAINS), instances: int = 10,
                         cases: int = 3, seed: int = 0, time_limit: float = 30.0) -> int:
    """``planexec macro-repair``: ``cases`` repair cases per instance of each of ``domains``,
    every system on each (resuming the runs already in ``out``); Table 1 and Figure 2 written
    to ``out/table_1.md`` and ``out/figure_2.png``, the table printed. ValueError for an
    unknown domain, before any file."""
    out = Path(out)
    unknown = [d for d in domains if d not in DOMAINS]
    if unknown:
        raise ValueError(f"--domains: unknown domain(s) {', '.join(unknown)}; choose from "
                         f"{','.join(sorted(DOMAINS))}")
    todo: List[RepairCase] = []
    for domain in domains:
        todo += repair_cases(out / "cases", instances=instances, per_instance=cases, seed=seed,
                             domain=domain)
    rows = run_cases(todo, out / "repair_runs.jsonl", time_limit=time_limit,
                     progress=lambda pending: tqdm(pending, desc="repair runs"))
    text = ("### Table 1: IPC scores\n\n" + scores_table(rows)
            + "\n### Figure 2: % of cases solved by cpu time (all domains)\n\n"
            + time_histogram(rows))
    (out / "table_1.md").write_text(text)
    plot_histogram(rows, out / "figure_2.png")
    print(text)
    return 0


__all__ = ["RepairCase", "SYSTEMS", "ipc_scores", "macro_repair_command", "read_rows",
           "repair_cases", "run_cases", "run_repair", "scores_table", "time_histogram"]
