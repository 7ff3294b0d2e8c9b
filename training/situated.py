"""Paper 001's experiments in our setting: situated replanning (R) against the waiting
baseline (B) after a machine failure (Tables 1 and 2).

A case is a generated delivery task with ``robots`` robots, with or without deadlines, its
first plan (Kairos), a failure time drawn uniformly over the plan's makespan, a machine drawn
uniformly, and the time the machine is fixed: 10-30% of the makespan after the failure, known
to the planner as a TIL (paper 001, "RCLL"). At the failure, ``(machine_on m)`` turns false
and ``(machine_broken m)`` true (a broken machine cannot be switched on); the executive
replans at once, with R (``SituatedReplanRepairer``) or B (``wait_for_executing=True``), and
then follows the new plan (replanning again on any trigger) in a deterministic world
(nominal durations, no action failures, no exogenous events), so that the two differ only
in how they replan. Reported: goal achievement time (GAT) from the failure, solved counts,
and the average GAT over the cases both solve.

Departures, forced by our domain: loading needs two robots at a machine, so the fleets are
2, 3 and 4 robots (the paper's 1, 2, 3); deadlines are ``DEADLINE_FACTOR`` times the first
plan's makespan, one per delivery (the suite's rule; they never bind, the first Kairos plans
being long), or, with ``deadline_factor``, that factor times the best known makespan (they
bind). A run that reaches the goal before the failure time is solved, with no GAT from the
failure.

Rows go to a JSON-lines file as each run ends; a rerun skips the runs already there (a killed
sweep resumes where it stopped).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np
from tqdm import tqdm

from baselines import PlanOrderPolicy
from baselines.bailout import BailoutReplanRepairer, GotoBailouts
from baselines.replanner import SituatedReplanRepairer
from planexec_env.domains.delivery import DOMAIN_FILE, generate
from planexec_env.domains.delivery.generator import deadline_at
from planexec_env.domains.delivery.make_suite import DEADLINE_FACTOR
from planexec_env.envs.dispatch import DispatchEnv
from planexec_env.planning import make_planner, plan_task
from planexec_env.task import load_task

from .runs import sweep

METHODS = ("R", "B")
FAULT_PREDICATES = ("machine_broken",)


@dataclass(frozen=True)
class FaultCase:
    """One replanning case: the task file, the failure and the repair time of the machine.

    ``makespan`` is that of the first plan (``first_planner``'s), the one executed and the one
    the failure time is drawn over; ``best_makespan`` the best known makespan of the
    deadline-free task (the shorter of the ``best`` planner's and ``planner``'s plans) and
    ``deadline`` the delivery deadline (None: no deadlines)."""

    name: str
    robots: int
    deadlines: bool
    problem_file: str
    makespan: float
    fail_time: float
    machine: str
    fix_time: float
    first_planner: str = "kairos"
    best_makespan: Optional[float] = None
    deadline: Optional[float] = None
    deadline_factor: Optional[float] = None


#: the planner of the best known makespan (planexec_env.planning.BestPlanner: the best of eight
#: effort-bounded LPG-td seeds, then action elimination and left-shifting)
BEST_PLANNER = "best"


def fault_cases(folder: Path, robots: Sequence[int] = (2, 3, 4), instances: int = 8,
                seed: int = 0, planner: str = "kairos", time_limit: float = 30.0,
                machines: int = 3, locations: int = 5, orders: int = 3,
                deadline_factor: Optional[float] = None) -> List[FaultCase]:
    """The cases of Tables 1 and 2, the same for the same arguments (files in ``folder``).

    Instance ``k`` is the same layout for every fleet size (``generate(seed + k, ...)``), as the
    paper runs each RCLL instance with 1, 2 and 3 robots. Instances whose first plan is not
    found within ``time_limit`` are left out (the paper keeps the 23 solved for all sizes).

    ``deadline_factor=None``: the first plans are ``planner``'s, and the deadlines of Table 2
    are ``DEADLINE_FACTOR`` times the first plan's makespan. A factor ``F`` gives the variant
    whose deadlines bind: every delivery is due at ``F`` times the best known makespan of the
    deadline-free task, the first plans (of both tables) are the ``best`` planner's, and each
    instance's failure is drawn from the same random numbers with and without deadlines (a
    paired comparison: where the two first plans are equal, so are the failures).
    """
    if deadline_factor is not None and not (math.isfinite(deadline_factor)
                                            and deadline_factor >= 1.0):
        raise ValueError(f"deadline_factor must be a finite number >= 1, got "
                         f"{deadline_factor!r}")
    folder.mkdir(parents=True, exist_ok=True)
    first_planner = planner if deadline_factor is None else BEST_PLANNER
    cases: List[FaultCase] = []
    for k in range(instances):
        group: Optional[List[FaultCase]] = []
        for r in robots:
            problem = generate(seed + k, robots=r, machines=machines, locations=locations,
                               orders=orders, name=f"fault_{k:02d}_r{r}")
            path = folder / f"{problem.name}.pddl"
            path.write_text(problem.to_pddl())
            free_task = load_task(DOMAIN_FILE, path, dynamic=FAULT_PREDICATES)
            result = plan_task(free_task, planner=planner, time_limit=time_limit)
            if not result.solved:
                group = None
                break
            best = plan_task(free_task, planner=BEST_PLANNER, time_limit=time_limit)
            best_makespan = min([result.plan.makespan]
                                + ([best.plan.makespan] if best.solved else []))
            if deadline_factor is None:
                deadline = deadline_at(DEADLINE_FACTOR, result.plan.makespan)
                suffix = ""
            else:
                deadline = deadline_at(deadline_factor, best_makespan)
                suffix = f"_x{round(deadline_factor * 100)}"
                result = best
                if not result.solved:
                    group = None
                    break
            timed = problem.with_deadlines({w: deadline for w in problem.destinations},
                                           name=f"fault_{k:02d}_r{r}_deadline{suffix}")
            timed_path = folder / f"{timed.name}.pddl"
            timed_path.write_text(timed.to_pddl())
            for deadlines, file in ((False, path), (True, timed_path)):
                if deadlines:
                    result = plan_task(load_task(DOMAIN_FILE, file, dynamic=FAULT_PREDICATES),
                                       planner=first_planner, time_limit=time_limit)
                    if not result.solved:
                        group = None
                        break
                makespan = result.plan.makespan
                draw = [seed, k, r, deadlines] if deadline_factor is None else [seed, k, r, 2]
                rng = np.random.default_rng(draw)
                fail = float(rng.uniform(0.0, makespan))
                machine = str(rng.choice(problem.machines))
                fix = fail + float(rng.uniform(0.1, 0.3)) * makespan
                name = file.stem if deadlines or deadline_factor is None \
                    else f"{file.stem}_best"
                group.append(FaultCase(
                    name, r, deadlines, str(file), makespan, round(fail, 3), machine,
                    round(fix, 3), first_planner, round(best_makespan, 3),
                    deadline if deadlines else None, deadline_factor if deadlines else None))
            if group is None:
                break
        if group:
            cases.extend(group)
    return cases


def run_case(case: FaultCase, method: str, planner: str = "kairos",
             time_limit: float = 30.0) -> Dict[str, object]:
    """Executes ``case`` with replanning method ``R`` or ``B``; one result row.

    ``solved``: the goal was reached, whenever (paper 001 counts solved problems). A run whose
    first plan reaches the goal before the failure time never fails (``before_failure``): it
    counts as solved, with no GAT from the failure (``gat`` None; R and B are the same run), so
    the tables leave it out of the average GAT."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    repairer = SituatedReplanRepairer(planner, time_limit, wait_for_executing=method == "B")
    env = DispatchEnv([(case.name, str(DOMAIN_FILE), case.problem_file)], stochastic=None,
                      planner=planner, initial_planner=case.first_planner,
                      plan_time_limit=time_limit, repairer=repairer, dynamic=FAULT_PREDICATES,
                      max_nodes=2000, max_steps=20000)
    policy = PlanOrderPolicy(env)
    obs, info = env.reset(seed=0)
    ex = env.executor
    task = ex.task
    injected = False
    t0 = time.perf_counter()
    while True:
        action = policy.act(obs, info)
        if not injected and (action == env.WAIT and ex.next_decision_time() >= case.fail_time
                             or ex.now >= case.fail_time):
            ex.advance_to(case.fail_time)
            on = task.prop_index[f"(machine_on {case.machine})"]
            broken = task.prop_index[f"(machine_broken {case.machine})"]
            ex.inject([(on, False), (broken, True)], [(case.fix_time, broken, False)])
            injected = True
            action = env.REPAIR
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    solved = bool(info["success"])
    return {**asdict(case), "method": method, "solved": solved,
            "before_failure": solved and not injected,
            "goal_time": round(info["gat"], 3) if solved else None,
            "gat": round(info["gat"] - case.fail_time, 3) if solved and injected else None,
            "replans": info["replans"],
            "planner_time": round(env.unwrapped.timings()["repair_time"], 3),
            "clock_limited": int(info.get("clock_limited", 0)),
            "failure_reason": "" if solved else env.failure_reason or "",
            "wall_time": round(time.perf_counter() - t0, 3)}


def run_sweep(cases: Iterable[FaultCase], out: Path, methods: Sequence[str] = METHODS,
              planner: str = "kairos", time_limit: float = 30.0, progress=None) -> List[dict]:
    """Tables 1/2: every (case, method) not yet in ``out``; returns the rows of ``cases``
    (a row whose case fields differ from the case's, e.g. from an older version, is run
    again)."""
    cases = list(cases)
    rows = sweep(run_case, cases, out, methods, progress, matches=_same_case, planner=planner,
                 time_limit=time_limit)
    wanted = {c.name: c for c in cases}
    latest = {(r["name"], r["method"]): r for r in rows
              if r["name"] in wanted and _same_case(r, wanted[r["name"]])}
    return list(latest.values())


def _same_case(row: dict, case: FaultCase) -> bool:
    return all(row.get(k) == v for k, v in asdict(case).items())


def gat_table(rows: List[dict], deadlines: bool, robots: Sequence[int] = (2, 3, 4)) -> str:
    """Markdown in the layout of paper 001's Tables 1/2: GAT from the failure per instance
    for R and B per fleet size (blank: not solved; ``before``: solved, the goal reached before
    the failure time), solved counts, and the average GAT over the instances both solve after
    the failure."""
    rows = [r for r in rows if r["deadlines"] == deadlines]
    by = {(r["name"].split("_r")[0], r["robots"], r["method"]): r for r in rows}
    instances = sorted({key[0] for key in by})
    header = "| # | " + " | ".join(f"{n} robots {m}" for n in robots for m in METHODS) + " |"
    lines = [header, "|" + "---|" * (1 + len(robots) * len(METHODS))]

    def row(inst, n, m) -> Optional[dict]:
        r = by.get((inst, n, m))
        return r if r and r["solved"] else None

    def cell(inst, n, m) -> Optional[float]:
        r = row(inst, n, m)
        return r["gat"] if r else None

    for inst in instances:
        cells = []
        for n in robots:
            for m in METHODS:
                r, g = row(inst, n, m), cell(inst, n, m)
                cells.append("" if r is None else "before" if g is None else f"{g:.1f}")
        lines.append(f"| {inst.split('_')[1]} | " + " | ".join(cells) + " |")
    solved, avg = [], []
    for n in robots:
        both = [i for i in instances if all(cell(i, n, m) is not None for m in METHODS)]
        for m in METHODS:
            solved.append(str(sum(row(i, n, m) is not None for i in instances)))
            avg.append(f"{np.mean([cell(i, n, m) for i in both]):.1f}" if both else "-")
    lines.append("| SOLVED | " + " | ".join(solved) + " |")
    lines.append("| Avg. GAT | " + " | ".join(avg) + " |")
    return "\n".join(lines) + "\n"


def makespan_table(cases: Sequence[FaultCase]) -> str:
    """Markdown: per case, the first plan's makespan, the best known makespan, the deadline
    and the failure (time, machine, fix time)."""
    lines = ["| case | first plan | best known | deadline | failure at | machine | fixed at |",
             "|---|---|---|---|---|---|---|"]
    for c in cases:
        lines.append(f"| {c.name} | {c.makespan:.3f} | {c.best_makespan:.3f} | "
                     f"{'-' if c.deadline is None else f'{c.deadline:.3f}'} | "
                     f"{c.fail_time:.3f} | {c.machine} | {c.fix_time:.3f} |")
    return "\n".join(lines) + "\n"


# --- Table 3: a battery drop, bail-outs to the dock or to every charging station ---------------

BAILOUT_METHODS = ("B", "R", "dock", "stations")
#: LPG-td with more restarts than its default: with tight deadlines it otherwise gives up
#: after a few seconds (Kairos does not find even the first plans of these tasks in 30 s)
TABLE3_PLANNER = ("lpg", {"extra_args": ["-restarts", "200"]})


def table3_planner():
    name, settings = TABLE3_PLANNER
    return make_planner(name, **settings)


@dataclass(frozen=True)
class BatteryCase:
    """One office-delivery case (paper 001, Table 3): robot r0 delivers, r1 waits at the
    machine to help load; r0's battery drops to 0 right after its first goto is dispatched,
    so it must recharge before it can drive again (bail-outs are driven by the low-level
    controller and cost no modelled battery)."""

    name: str
    problem_file: str
    positions: Tuple[Tuple[str, float, float], ...]
    stations: Tuple[str, ...]
    deadlines: Tuple[Tuple[str, float], ...]
    dock: str = "wp0"


def battery_cases(folder: Path, count: int = 14, seed: int = 0, planner=None,
                  time_limit: float = 30.0, locations: int = 6, stations: int = 3,
                  slack: Tuple[float, float] = (30.0, 120.0)) -> List[BatteryCase]:
    """``count`` cases with 4 or 5 deliveries, each due ``slack`` (uniform) after the time the
    fault-free first plan delivers it; the dock ``wp0`` and ``stations - 1`` other waypoints
    are charging stations. Layouts whose deadline task the planner cannot solve are skipped."""
    planner = planner if planner is not None else table3_planner()
    folder.mkdir(parents=True, exist_ok=True)
    cases: List[BatteryCase] = []
    k = 0
    while len(cases) < count and k < 4 * count:
        rng = np.random.default_rng([seed, 3, k])
        problem = generate(seed + 1000 + k, robots=2, machines=1, locations=locations,
                           orders=4 + k % 2, name=f"office_{k:02d}")
        others = sorted(str(w) for w in rng.choice(problem.waypoints[1:], size=stations - 1,
                                                   replace=False))
        problem = replace(problem, charging_stations=("wp0", *others))
        k += 1
        free = folder / f"{problem.name}_free.pddl"
        free.write_text(_helper_at_machine(problem.to_pddl(), problem.machines[0]))
        result = plan_task(load_task(DOMAIN_FILE, free), planner=planner,
                           time_limit=time_limit)
        if not result.solved:
            continue
        delivered = {s.args[1]: s.end for s in result.plan.steps if s.action == "wait_unload"}
        deadlines = {w: round(delivered[w] + float(rng.uniform(*slack)), 3)
                     for w in problem.destinations}
        timed = problem.with_deadlines(deadlines, name=problem.name)
        path = folder / f"{timed.name}.pddl"
        path.write_text(_helper_at_machine(timed.to_pddl(), problem.machines[0]))
        if not plan_task(load_task(DOMAIN_FILE, path), planner=planner,
                         time_limit=time_limit).solved:
            continue
        cases.append(BatteryCase(timed.name, str(path), tuple(
            (w, round(x, 4), round(y, 4)) for w, (x, y) in sorted(problem.positions.items())),
            tuple(problem.charging_stations), tuple(sorted(deadlines.items()))))
    return cases


def _helper_at_machine(text: str, machine: str) -> str:
    return text.replace("(robot_at r1 wp0)", f"(robot_at r1 {machine})")


def run_battery_case(case: BatteryCase, method: str, planner=None,
                     time_limit: float = 30.0) -> Dict[str, object]:
    """Executes ``case`` with ``B`` (wait), ``R`` (situated, no bail-outs), ``dock`` or
    ``stations`` (situated with bail-outs to those targets); one result row."""
    planner = planner if planner is not None else table3_planner()
    positions = {w: (x, y) for w, x, y in case.positions}
    if method in ("B", "R"):
        repairer = SituatedReplanRepairer(planner, time_limit, wait_for_executing=method == "B")
    elif method in ("dock", "stations"):
        targets = [case.dock] if method == "dock" else list(case.stations)
        repairer = BailoutReplanRepairer(GotoBailouts(positions, targets), planner, time_limit)
    else:
        raise ValueError(f"method must be one of {BAILOUT_METHODS}, got {method!r}")
    env = DispatchEnv([(case.name, str(DOMAIN_FILE), case.problem_file)], stochastic=None,
                      planner=planner, plan_time_limit=time_limit, repairer=repairer,
                      max_nodes=2000, max_steps=20000)
    policy = PlanOrderPolicy(env)
    obs, info = env.reset(seed=0)
    ex = env.executor
    battery = ex.task.fluent_index["(battery r0)"]
    trigger = None
    interrupts: List[str] = []
    t0 = time.perf_counter()
    while True:
        action = policy.act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
        if trigger is None and action < env.WAIT:
            a = ex.task.actions[int(ex.graph.actions[action])]
            if a.schema == "goto_waypoint" and a.args[0] == "r0":
                trigger = ex.now
                ex.inject(values=[(battery, 0.0)])
                obs, _, terminated, truncated, info = env.step(env.REPAIR)
                interrupts = [b.name for b in ex._interrupts]
                if terminated or truncated:
                    break
    solved = bool(info["success"]) and trigger is not None
    return {"name": case.name, "method": method, "solved": solved,
            "gat": round(info["gat"] - trigger, 3) if solved else None,
            "trigger": trigger, "bailouts": interrupts, "replans": info["replans"],
            "planner_time": round(env.unwrapped.timings()["repair_time"], 3),
            "failure_reason": "" if solved else env.failure_reason or "",
            "wall_time": round(time.perf_counter() - t0, 3)}


def run_battery_sweep(cases: Iterable[BatteryCase], out: Path,
                      methods: Sequence[str] = BAILOUT_METHODS, planner=None,
                      time_limit: float = 30.0, progress=None) -> List[dict]:
    """Table 3: every (case, method) not yet in ``out``; returns all rows."""
    return sweep(run_battery_case, cases, out, methods, progress, planner=planner,
                 time_limit=time_limit)


def bailout_table(rows: List[dict], methods: Sequence[str] = BAILOUT_METHODS,
                  compare: Sequence[str] = ("dock", "stations")) -> str:
    """Markdown in the spirit of paper 001's Table 3: GAT from the battery drop per problem
    and method ("-": not solved), solved counts, and the average GAT over the problems that
    all of ``compare`` solve."""
    by = {(r["name"], r["method"]): r for r in rows}
    names = sorted({r["name"] for r in rows})
    lines = ["| Problem | " + " | ".join(methods) + " |", "|" + "---|" * (len(methods) + 1)]
    for name in names:
        cells = []
        for m in methods:
            r = by.get((name, m))
            cells.append(f"{r['gat']:.1f}" if r and r["solved"] else "-")
        lines.append(f"| {name.split('_')[1]} | " + " | ".join(cells) + " |")
    solved = [sum(bool(by.get((n, m), {}).get("solved")) for n in names) for m in methods]
    lines.append("| SOLVED | " + " | ".join(map(str, solved)) + " |")
    both = [n for n in names if all(by.get((n, m), {}).get("solved") for m in compare)]
    avg = [f"{np.mean([by[(n, m)]['gat'] for n in both]):.1f}" if both and m in compare
           else "" for m in methods]
    lines.append(f"| Avg. GAT ({len(both)} solved by {' & '.join(compare)}) | "
                 + " | ".join(avg) + " |")
    return "\n".join(lines) + "\n"


def situated_command(*, out: Union[str, Path] = "results/situated",
                     tables: Sequence[str] = ("1", "2", "3"), robots: Sequence[int] = (2, 3, 4),
                     instances: int = 10, problems: int = 14, seed: int = 0,
                     planner: str = "kairos", time_limit: float = 30.0,
                     deadline_factor: Optional[float] = None) -> int:
    """``planexec situated``: the sweeps of paper 001's ``tables`` (resuming the runs already
    in ``out``), written to ``out/tables_1_2.md`` and ``out/table_3.md`` and printed.
    ``deadline_factor``: Tables 1/2 in the variant whose deadlines bind (see
    :func:`fault_cases`), written to ``out/tables_1_2_x<100 F>.md``."""
    out = Path(out)
    text = ""
    if "1" in tables or "2" in tables:
        cases = fault_cases(out / "tasks", robots=robots, instances=instances, seed=seed,
                            planner=planner, time_limit=time_limit,
                            deadline_factor=deadline_factor)
        rows = run_sweep(cases, out / "fault_runs.jsonl", planner=planner,
                         time_limit=time_limit,
                         progress=lambda todo: tqdm(todo, desc="failure cases"))
        plans = (f"first plans and replans: {planner}" if deadline_factor is None else
                 f"first plans: {BEST_PLANNER}, replans: {planner}")
        rule = (f"at {DEADLINE_FACTOR:g} x the first plan's makespan" if deadline_factor is None
                else f"at {deadline_factor:g} x the best known makespan")
        for number, deadlines in ((1, False), (2, True)):
            title = (f"Table {number}: GAT from the failure, "
                     f"{f'deadlines {rule}' if deadlines else 'no deadlines'} ({plans})")
            text += f"### {title}\n\n" + gat_table(rows, deadlines, robots)
            text += "\n"
        text += makespan_table(cases) + "\n"
        suffix = "" if deadline_factor is None else f"_x{round(deadline_factor * 100)}"
        (out / f"tables_1_2{suffix}.md").write_text(text)
    if "3" in tables:
        cases = battery_cases(out / "office", count=problems, seed=seed, time_limit=time_limit)
        rows = run_battery_sweep(cases, out / "battery_runs.jsonl", time_limit=time_limit,
                                 progress=lambda todo: tqdm(todo, desc="battery cases"))
        table = ("### Table 3: GAT from the battery drop, waiting (B), situated (R), "
                 "bail-outs to the dock or to every station\n\n" + bailout_table(rows))
        (out / "table_3.md").write_text(table)
        text += table
    print(text)
    return 0
