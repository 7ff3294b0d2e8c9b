"""Paper 000, Figures 4b/4c: adaptable-POP build, full order enumeration and the
max-probability decision on 160 generated delivery problems whose plans reach 128 nodes.

    python benchmarks/orders.py [--problems 160] [--enum-seconds 2] [--decision-seconds 2]
                                [--repeat 3] [--out benchmarks/results]

Problems: seed i, 2..5 robots, 3..5 machines, 1..11 orders (growing with i), planned by
LPG-td (compact plans; the plan cache makes reruns cheap). For each: nodes, valid orders
(Algorithm 1, stopped after ``--enum-seconds``: then a lower bound; 0 skips the enumeration),
the time to build the adaptable POP (PlanGraph + causal edges removed + compiled for
extraction), the time to enumerate, and the time of the max-probability decision
(best-first) from the initial state with exact beliefs and with noisy ones (every machine
believed on with probability 0.3), with skipping (Algorithm 1) and without (RO's dispatcher:
predecessors first), each the median of ``--repeat`` cold runs (the landmark cache emptied)
and stopped after ``--decision-seconds``. Writes orders.csv and two PNG plots; prints a table
by plan size with median / p95 / max decision times, and how many decisions finished within
100 ms and within RO's 20,000-expansion bound.
"""

from __future__ import annotations

import argparse
import csv
import math
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore")


RO_EXPANSIONS = 20000  # MaxProbabilityPolicy's effort bound per decision


def timed(fn, repeat=1, reset=None):
    """(value, seconds): the median time of ``repeat`` runs, ``reset()`` before each."""
    times = []
    value = None
    for _ in range(repeat):
        if reset is not None:
            reset()
        began = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - began)
    return value, statistics.median(times)


def percentile(values, q: float) -> float:
    """The ``q`` quantile by the nearest rank."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q * len(ordered)) - 1))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=160)
    parser.add_argument("--enum-seconds", type=float, default=2.0)
    parser.add_argument("--decision-seconds", type=float, default=2.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()

    from planexec_env.domains.delivery import DOMAIN_FILE, generate
    from planexec_env.planning import plan_task
    from planexec_env.plans import OrderProblem, OrderState, best_order, build_plan_graph
    from planexec_env.plans import generate_plans
    from planexec_env.task import load_task

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="planexec-orders-"))
    rows = []
    warm = True  # the first decision loads numba's compiled kernels: untimed
    for i in range(args.problems):
        orders = 1 + i * 11 // args.problems
        problem = generate(i, robots=2 + i % 4, machines=3 + i % 3,
                           locations=max(orders, 4 + i % 5), orders=orders,
                           name=f"orders_{i:03d}")
        path = tmp / f"{problem.name}.pddl"
        path.write_text(problem.to_pddl())
        task = load_task(DOMAIN_FILE, path)
        result = plan_task(task, "lpg", time_limit=60)
        if not result.solved:
            print(f"{problem.name}: {result.status.value} {result.reason}")
            continue

        def build():
            graph = build_plan_graph(task, result.plan)
            return OrderProblem.from_graph(graph.adaptable())
        pop, t_build = timed(build)
        exact = OrderState.deterministic(task.init_bits(), task.num_props, task.init_values)
        rho = exact.rho.copy()
        for name, index in task.prop_index.items():
            if name.startswith("(machine_on "):
                rho[index] = 0.3
        noisy = OrderState(exact.props, rho, exact.values)
        if args.enum_seconds > 0:
            enum, t_enum = timed(lambda: generate_plans(pop, exact,
                                                        max_seconds=args.enum_seconds))
        else:
            enum, t_enum = None, 0.0
        if warm:
            best_order(pop, noisy, max_seconds=args.decision_seconds)
            warm = False
        row = dict(problem=problem.name, nodes=pop.num_nodes,
                   orders=enum.count if enum else -1, complete=bool(enum and enum.complete),
                   build_ms=t_build * 1e3, enumerate_s=t_enum)
        for label, state, skip in (("decision", exact, True), ("noisy", noisy, True),
                                   ("ro", exact, False), ("ro_noisy", noisy, False)):
            best, seconds = timed(
                lambda: best_order(pop, state, skip=skip, max_seconds=args.decision_seconds),
                repeat=args.repeat, reset=getattr(pop, "landmark_cache", {}).clear)
            row.update({f"{label}_ms": seconds * 1e3, f"{label}_expanded": best.expanded,
                        f"{label}_complete": best.complete,
                        f"{label}_q": None if best.order is None else best.order.q})
        row["found"] = row["decision_q"] is not None
        rows.append(row)
        print(f"{problem.name}: {pop.num_nodes:3d} nodes, {row['orders']:7d} orders"
              f"{'' if row['complete'] else '+'}, build {t_build * 1e3:6.1f} ms, decision "
              f"{row['decision_ms']:6.2f} ms, noisy {row['noisy_ms']:6.2f} ms, RO "
              f"{row['ro_ms']:6.2f} ms, RO noisy {row['ro_noisy_ms']:6.2f} ms", flush=True)

    with open(out / "orders.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot(rows, out, enumerated=args.enum_seconds > 0)

    print()
    print(f"# orders benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()}, {len(rows)} problems, enumeration stopped "
          f"after {args.enum_seconds:g} s, decisions: median of {args.repeat} cold runs")
    print()
    print("| nodes | problems | valid orders median (complete) | build ms median | "
          "enumerate s max |")
    print("|---|---|---|---|---|")
    for lo, hi, b in buckets(rows):
        complete = sum(r["complete"] for r in b)
        print(f"| {lo}-{hi} | {len(b)} | {statistics.median(r['orders'] for r in b):.0f} "
              f"({complete}/{len(b)}) | {statistics.median(r['build_ms'] for r in b):.1f} | "
              f"{max(r['enumerate_s'] for r in b):.2f} |")
    print()
    print("Decision ms, median / p95 / max (finished within 100 ms and "
          f"{RO_EXPANSIONS} expansions):")
    print()
    labels = (("decision", "exact"), ("noisy", "noisy"), ("ro", "RO exact"),
              ("ro_noisy", "RO noisy"))
    print("| nodes | " + " | ".join(name for _, name in labels) + " |")
    print("|---|" + "---|" * len(labels))
    for lo, hi, b in buckets(rows):
        print(f"| {lo}-{hi} | " + " | ".join(decision_cell(b, label) for label, _ in labels)
              + " |")
    for label, name in labels:
        print(f"\n{name}: {sum(fast(r, label) for r in rows)}/{len(rows)} decided within "
              f"100 ms and {RO_EXPANSIONS} expansions, "
              f"{sum(r[label + '_complete'] for r in rows)}/{len(rows)} finished")
    print(f"\nall problems: decision found an order in {sum(r['found'] for r in rows)}/"
          f"{len(rows)}; max nodes {max(r['nodes'] for r in rows)}")


def buckets(rows):
    """(lo, hi, rows) by plan size."""
    for lo, hi in ((1, 32), (33, 64), (65, 96), (97, 129)):
        b = [r for r in rows if lo <= r["nodes"] <= hi]
        if b:
            yield lo, hi, b


def fast(row, label: str) -> bool:
    """Finished within 100 ms and RO's expansion bound."""
    return (row[label + "_complete"] and row[label + "_ms"] <= 100.0
            and row[label + "_expanded"] <= RO_EXPANSIONS)


def decision_cell(b, label: str) -> str:
    ms = [r[label + "_ms"] for r in b]
    return (f"{statistics.median(ms):.2f} / {percentile(ms, 0.95):.2f} / {max(ms):.2f} "
            f"({sum(fast(r, label) for r in b)}/{len(b)})")


def plot(rows, out: Path, enumerated: bool = True) -> None:
    """Figure 4b (times vs plan size) and, with the enumeration, 4c (vs valid orders)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nodes = np.array([r["nodes"] for r in rows])
    fig, ax = plt.subplots(figsize=(6, 4))
    if enumerated:
        ax.scatter(nodes, [r["enumerate_s"] for r in rows], s=10,
                   label="enumerate all orders (s)")
    ax.scatter(nodes, [r["decision_ms"] / 1e3 for r in rows], s=10,
               label="max-probability decision (s)")
    ax.scatter(nodes, [r["build_ms"] / 1e3 for r in rows], s=10, label="build adaptable POP (s)")
    ax.set_yscale("log")
    ax.set_xlabel("plan nodes")
    ax.set_ylabel("time (s)")
    ax.set_title("Time vs plan size (cf. paper 000, Fig. 4b)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "orders_time_vs_nodes.png", dpi=120)
    plt.close(fig)
    if not enumerated:
        return

    fig, ax = plt.subplots(figsize=(6, 4))
    complete = [r for r in rows if r["complete"] and r["orders"] > 0]
    partial = [r for r in rows if not r["complete"] and r["orders"] > 0]
    ax.scatter([r["orders"] for r in complete], [r["enumerate_s"] for r in complete], s=10,
               label="complete enumeration")
    ax.scatter([r["orders"] for r in partial], [r["enumerate_s"] for r in partial], s=10,
               marker="x", label="stopped at the time cap (lower bound)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("valid total orders")
    ax.set_ylabel("enumeration time (s)")
    ax.set_title("Time vs number of valid orders (cf. paper 000, Fig. 4c)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "orders_time_vs_orders.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
