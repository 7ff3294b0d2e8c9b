"""Paper 003: repairing-structure build rate and repair search time on the paper suites.

    python benchmarks/repair_tree.py [--depths 4,6,8] [--length 3]

For every Mars and vehicle-routing problem of the paper's Table 2 (planned by LAMA, cached):
the tree of the first window of ``--length`` actions built at each depth (nodes, superset
states pruned, seconds, nodes per second), then every failure of the first window
(``training.tree_experiments.failure_cases``) repaired from the deepest tree: the search
time of each repair. Prints a table per domain and the medians; numbers go in the README.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--depths", default="4,6,8")
    parser.add_argument("--length", type=int, default=3)
    args = parser.parse_args()
    depths = [int(d) for d in args.depths.split(",")]

    from baselines.repair_tree import build_tree, multi_valued
    from planexec_env.task.sas import regressed_plan
    from training import tree_experiments as tx

    print(f"machine: {platform.processor() or platform.machine()}, python "
          f"{platform.python_version()}, {time.strftime('%Y-%m-%d')}")
    folder = Path(tempfile.mkdtemp(prefix="planexec-bench-tree-"))
    for domain in tx.DOMAINS:
        items = tx.instances(domain, folder, planner="lama")
        print(f"\n{domain}: first window of {args.length} actions")
        print("| problem | plan | vars | " + " | ".join(
            f"d={d} nodes | d={d} s | d={d} nodes/s" for d in depths) + " | repairs | "
            "median search ms | max ms |")
        print("|" + "---|" * (3 + 3 * len(depths) + 3))
        searches_all = []
        for item in items:
            mv = multi_valued(item.task)
            regressed = regressed_plan(mv, item.plan)
            length = min(args.length, len(item.plan))
            cells = [item.name, str(len(item.plan)), str(len(mv.variables))]
            tree = None
            for d in depths:
                tree = build_tree(mv, item.plan, 0, length, max(d, length + 1), regressed,
                                  time_cap=60.0)
                rate = tree.size / tree.build_time if tree.build_time else float("inf")
                cells += [str(tree.size), f"{tree.build_time:.3f}", f"{rate:,.0f}"]
            searches = []
            for case in tx.failure_cases(item, length):
                props = tx._apply(item.task, tx._state_before(item.task, item.plan,
                                                              case.position), case.change)
                state = mv.state(props)
                began = time.perf_counter()
                tree.repair(state, case.position)
                searches.append(1000 * (time.perf_counter() - began))
            searches_all += searches
            cells += [str(len(searches)),
                      f"{statistics.median(searches):.3f}" if searches else "",
                      f"{max(searches):.3f}" if searches else ""]
            print("| " + " | ".join(cells) + " |")
        if searches_all:
            print(f"\n{domain}: {len(searches_all)} repairs, median search "
                  f"{statistics.median(searches_all):.3f} ms, max {max(searches_all):.3f} ms")


if __name__ == "__main__":
    main()
