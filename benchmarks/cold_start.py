"""A newcomer's first minute: import, make, reset and 3 RO steps of Delivery-v0 from empty caches.

    python benchmarks/cold_start.py [--repeat 3] [--warm]

Each repeat runs in a fresh process on a fresh copy of the packages (``planexec_env`` and
``baselines`` copied without ``__pycache__``, so neither Python's bytecode nor numba's kernel
cache is there, as in a fresh clone) with an empty ``PLANEXEC_CACHE_DIR``:

    import gymnasium as gym, planexec_env
    env = gym.make("planexec/Delivery-v0"); obs, info = env.reset(seed=0)
    policy = baselines.make("ro", env.unwrapped)   # then 3 steps with policy.act

``--warm`` adds the same run again in the last copy with its caches kept (what every later
start costs). The machine's load average is printed before and after (the 2 cores are
shared: a busy neighbour slows every phase).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planexec_env", "baselines")

CHILD = """
import json, sys, time
t0 = time.perf_counter()
import gymnasium as gym, planexec_env
t1 = time.perf_counter()
env = gym.make("planexec/Delivery-v0")
t2 = time.perf_counter()
obs, info = env.reset(seed=0)
t3 = time.perf_counter()
import baselines
policy = baselines.make("ro", env.unwrapped)
t4 = time.perf_counter()
steps = []
for _ in range(3):
    began = time.perf_counter()
    obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
    steps.append(time.perf_counter() - began)
t5 = time.perf_counter()
assert planexec_env.__file__.startswith(sys.argv[1]), planexec_env.__file__
print(json.dumps({"import": t1 - t0, "make": t2 - t1, "reset": t3 - t2,
                  "baselines.make": t4 - t3, "first step": steps[0],
                  "steps 2-3": steps[1] + steps[2], "total": t5 - t0}))
"""

PHASES = ("import", "make", "reset", "baselines.make", "first step", "steps 2-3", "total")


def fresh_copy(folder: Path) -> None:
    """The packages as a fresh clone has them: no bytecode, no numba cache files."""
    for name in PACKAGES:
        shutil.copytree(ROOT / name, folder / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.pyc"))


def run(folder: Path, cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    env.update(PYTHONPATH=str(folder), PLANEXEC_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", CHILD, str(folder)], cwd=folder, env=env,
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def load() -> str:
    return " / ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--warm", action="store_true", help="also a run with warm caches")
    args = parser.parse_args()
    load_before = load()
    runs = []
    warm = None
    with tempfile.TemporaryDirectory(prefix="planexec-cold-") as top:
        for k in range(args.repeat):
            folder, cache = Path(top) / f"clone{k}", Path(top) / f"cache{k}"
            fresh_copy(folder)
            runs.append(run(folder, cache))
        if args.warm:
            warm = run(folder, cache)
    print(f"# cold start of Delivery-v0, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"{os.cpu_count()} cores, python {platform.python_version()}; load average "
          f"(1/5/15 min) {load_before} before, {load()} after")
    print()
    head = "| phase | " + " | ".join(f"cold run {k + 1}" for k in range(len(runs)))
    head += " | cold median |" + (" warm |" if warm else "")
    print(head)
    print("|---" * (len(runs) + 2 + bool(warm)) + "|")
    for phase in PHASES:
        cells = [f"{r[phase]:.2f} s" for r in runs]
        row = f"| {phase} | " + " | ".join(cells)
        row += f" | {statistics.median(r[phase] for r in runs):.2f} s |"
        if warm:
            row += f" {warm[phase]:.2f} s |"
        print(row)


if __name__ == "__main__":
    main()
