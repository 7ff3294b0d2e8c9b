"""Paper 000, Figures 4b/4c: adaptable-POP build, full order enumeration and the
max-probability decision on 160 generated delivery problems whose plans reach 128 nodes.

    python benchmarks/orders.py [--problems 160] [--enum-seconds 2] [--out benchmarks/results]

Problems: seed i, 2..5 robots, 3..5 machines, 1..11 orders (growing with i), planned by
LPG-td (compact plans; the plan cache makes reruns cheap). For each: nodes, valid orders
(Algorithm 1, stopped after ``--enum-seconds``: then a lower bound), the time to build the
adaptable POP (PlanGraph + causal edges removed + compiled for extraction), the time to
enumerate, and the time of the max-probability decision (best-first) from the initial state
with exact beliefs and with noisy ones (every machine believed on with probability 0.3; stopped
after ``--enum-seconds``). Writes orders.csv and two PNG plots; prints a table by plan size.
"""

from __future__ import annotations

import argparse
import csv
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore")


def timed(fn, repeat=1):
    best = float("inf")
    value = None
    for _ in range(repeat):
        began = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - began)
    return value, best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=160)
    parser.add_argument("--enum-seconds", type=float, default=2.0)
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
        enum, t_enum = timed(lambda: generate_plans(pop, exact, max_seconds=args.enum_seconds))
        best, t_best = timed(lambda: best_order(pop, exact), repeat=3)
        best_noisy, t_noisy = timed(lambda: best_order(pop, noisy,
                                                       max_seconds=args.enum_seconds))
        rows.append(dict(problem=problem.name, nodes=pop.num_nodes, orders=enum.count,
                         complete=enum.complete, build_ms=t_build * 1e3,
                         enumerate_s=t_enum, decision_ms=t_best * 1e3,
                         decision_expanded=best.expanded, noisy_decision_ms=t_noisy * 1e3,
                         noisy_expanded=best_noisy.expanded,
                         noisy_complete=best_noisy.complete,
                         found=best.order is not None))
        print(f"{problem.name}: {pop.num_nodes:3d} nodes, {enum.count:7d} orders"
              f"{'' if enum.complete else '+'}, build {t_build * 1e3:6.1f} ms, decision "
              f"{t_best * 1e3:6.2f} ms, noisy {t_noisy * 1e3:6.2f} ms", flush=True)

    with open(out / "orders.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot(rows, out)

    print()
    print(f"# orders benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()}, {len(rows)} problems, enumeration stopped "
          f"after {args.enum_seconds:g} s")
    print()
    print("| nodes | problems | valid orders median (complete) | build ms median | "
          "enumerate s max | decision ms median / max | noisy decision ms median / max "
          "(finished) |")
    print("|---|---|---|---|---|---|---|")
    for lo, hi in ((1, 32), (33, 64), (65, 96), (97, 128)):
        b = [r for r in rows if lo <= r["nodes"] <= hi]
        if not b:
            continue
        complete = sum(r["complete"] for r in b)
        print(f"| {lo}-{hi} | {len(b)} | {statistics.median(r['orders'] for r in b):.0f} "
              f"({complete}/{len(b)}) | {statistics.median(r['build_ms'] for r in b):.1f} | "
              f"{max(r['enumerate_s'] for r in b):.2f} | "
              f"{statistics.median(r['decision_ms'] for r in b):.2f} / "
              f"{max(r['decision_ms'] for r in b):.2f} | "
              f"{statistics.median(r['noisy_decision_ms'] for r in b):.2f} / "
              f"{max(r['noisy_decision_ms'] for r in b):.2f} "
              f"({sum(r['noisy_complete'] for r in b)}/{len(b)}) |")
    print(f"\nall problems: decision found an order in {sum(r['found'] for r in rows)}/"
          f"{len(rows)}; max nodes {max(r['nodes'] for r in rows)}")


def plot(rows, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nodes = np.array([r["nodes"] for r in rows])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.scatter(nodes, [r["enumerate_s"] for r in rows], s=10, label="enumerate all orders (s)")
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

    fig, ax = plt.subplots(figsize=(6, 4))
    complete = [r for r in rows if r["complete"]]
    partial = [r for r in rows if not r["complete"]]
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
