"""env.step throughput beside PDDLGym (its Gymnasium port, pddlgymnasium) on STRIPS domains
both can load, with a uniformly random valid action in each.

    python benchmarks/pddlgym_compare.py [--steps 10000]

pddlgymnasium pins gymnasium 0.29, which conflicts with ours, so it runs in its own venv
(``benchmarks/.pddlgym-venv``, created with ``pip install pddlgymnasium`` on first use) and
reports its steps/s; planexec runs here on the same domain and problem files (problem 0 of
PDDLGym's ordering). Only ``env.step`` is timed on both sides, not action sampling or reset;
planexec's compiled kernels are loaded by untimed steps first. A planexec step dispatches a plan
node (or WAIT); a PDDLGym step applies a ground operator.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore")

DOMAINS = ["gripper", "depot", "blocks_operator_actions"]
VENV = Path(__file__).parent / ".pddlgym-venv"

CHILD = r"""
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import pddlgymnasium
name, steps = sys.argv[1], int(sys.argv[2])
env = pddlgymnasium.make("PDDLEnv" + name.capitalize() + "-v0")
env.fix_problem_index(0)
obs, info = env.reset(seed=0)
env.action_space.seed(0)
problem = info["problem_file"]
done_steps, spent = 0, 0.0
while done_steps < steps:
    obs, info = env.reset()
    for _ in range(50):
        action = env.action_space.sample(obs)
        began = time.perf_counter()
        obs, reward, done, truncated, info = env.step(action)
        spent += time.perf_counter() - began
        done_steps += 1
        if done:
            break
domain = env.domain.domain_fname if hasattr(env.domain, "domain_fname") else None
print(json.dumps({"problem": problem, "domain": domain, "steps": done_steps,
                  "rate": done_steps / spent}))
"""


def ensure_venv() -> Path:
    python = VENV / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", "pddlgymnasium"], check=True)
    return python


def warm_up(env, rng, steps: int = 200) -> None:
    """Untimed steps first: the compiled kernels load from numba's on-disk cache (or compile,
    on a fresh checkout) at their first call."""
    env.reset(seed=10**6)
    for _ in range(steps):
        mask = env.action_masks()
        _, _, terminated, truncated, _ = env.step(int(rng.choice(np.flatnonzero(
            mask[:env.REPAIR]))))
        if terminated or truncated:
            env.reset()


def ours(domain: str, problem: str, steps: int) -> float:
    from planexec_env.envs import make_dispatch_env

    env = make_dispatch_env(domain, problem)
    rng = np.random.default_rng(0)
    warm_up(env, rng)
    done_steps, spent, episode = 0, 0.0, 0
    while done_steps < steps:
        env.reset(seed=episode)
        episode += 1
        for _ in range(50):
            mask = env.action_masks()
            valid = np.flatnonzero(mask[:env.REPAIR])  # WAIT is masked when nothing is ahead
            action = int(rng.choice(valid)) if len(valid) else env.REPAIR
            began = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(action)
            spent += time.perf_counter() - began
            done_steps += 1
            if terminated or truncated:
                break
    return done_steps / spent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10000)
    args = parser.parse_args()
    python = ensure_venv()
    rows = []
    for name in DOMAINS:
        out = subprocess.run([str(python), "-c", CHILD, name, str(args.steps)],
                             capture_output=True, text=True, check=True)
        theirs = json.loads(out.stdout.strip().splitlines()[-1])
        problem = Path(theirs["problem"])
        domain = problem.parent.parent / f"{name}.pddl"
        rate = ours(str(domain), str(problem), args.steps)
        rows.append((name, problem.name, theirs["rate"], rate))
    print(f"# planexec vs pddlgymnasium, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()}, {args.steps} steps each")
    print()
    print("| domain | problem | pddlgymnasium steps/s | planexec steps/s | ratio |")
    print("|---|---|---|---|---|")
    for name, problem, theirs, mine in rows:
        print(f"| {name} | {problem} | {theirs:,.0f} | {mine:,.0f} | {mine / theirs:.2f}x |")


if __name__ == "__main__":
    main()
