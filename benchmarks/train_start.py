"""How long a warm `planexec train` takes until its first learning step, imports included.

    python benchmarks/train_start.py [--repeat 3]

Each repeat is a fresh process that runs `planexec train --timesteps 64 --n-envs 1` and stops
at the call of MaskablePPO.learn; the first (untimed) run warms the caches (the training pool,
its plans, the suite layout, the baselines' validation scores) under $PLANEXEC_CACHE_DIR.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import subprocess
import sys
import tempfile
import time

CHILD = """
import os, sys, time
t0 = time.perf_counter()
import sb3_contrib.ppo_mask.ppo_mask as ppo_mask
def learn(self, *args, **kwargs):
    print(time.perf_counter() - t0, flush=True)
    os._exit(0)
ppo_mask.MaskablePPO.learn = learn
from planexec_env.cli import main
sys.argv = ["planexec", "train", "--timesteps", "64", "--n-envs", "1", "--out", sys.argv[1],
            "--no-progress"]
main()
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as out:
        began = time.perf_counter()
        subprocess.run([sys.executable, "-c", CHILD, out], check=True, capture_output=True)
        warm_up = time.perf_counter() - began
        times = []
        for _ in range(args.repeat):
            run = subprocess.run([sys.executable, "-c", CHILD, out], check=True,
                                 capture_output=True, text=True)
            times.append(float(run.stdout.strip().splitlines()[-1]))
    print(f"# train start, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()}")
    print()
    print("| measure | value |")
    print("|---|---|")
    print(f"| first run (fills the caches it found empty), to its first learning step | "
          f"{warm_up:.1f} s |")
    print(f"| warm start to the first learning step, median of {args.repeat} | "
          f"{statistics.median(times):.2f} s (max {max(times):.2f}) |")


if __name__ == "__main__":
    main()
