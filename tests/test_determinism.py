"""Same seed, same record: episodes are a function of (code, task, model, seed, settings).

Two processes, each with its own empty cache, one of them beside a busy loop per core, play
the same (task, policy, run) episodes of the evaluation sweep (stochastic world, repairs
included); their results rows are equal except for the wall-clock columns.
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# one task (one compile, one initial plan per process); both policies replan on these runs
KEYS = [("delivery_00", "ro", 0), ("delivery_00", "rp", 0), ("delivery_00", "ro", 1),
        ("delivery_00", "rp", 1)]
# the code digest is in the config hash; a developer editing files between the two runs
# changes it, and it says nothing about the episode
NOT_COMPARED = ("config_hash", "versions")

PLAY = """
import json, sys
from training.evaluate import EvalConfig, EpisodeRunner
from training.results import TIMING
keys = [tuple(k) for k in json.loads(sys.argv[1])]
NOT_COMPARED = tuple(json.loads(sys.argv[2]))
runner = EpisodeRunner(EvalConfig(tasks=tuple(sorted({k[0] for k in keys}))))
rows = []
for key in keys:
    row = runner.run(key)
    rows.append({k: v for k, v in row.items() if k not in TIMING + NOT_COMPARED})
print(json.dumps(rows, sort_keys=True))
"""


def _play(load: bool):
    env = dict(os.environ, PLANEXEC_CACHE_DIR=tempfile.mkdtemp(prefix="planexec-det-"),
               PYTHONPATH=str(ROOT))
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(os.cpu_count() or 2)] if load else []
    try:
        out = subprocess.run([sys.executable, "-c", PLAY, json.dumps(KEYS),
                              json.dumps(NOT_COMPARED)], env=env,
                             cwd=str(ROOT), capture_output=True, text=True, timeout=900)
    finally:
        for hog in hogs:
            hog.kill()
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_two_processes_one_under_load_give_the_same_records():
    quiet, loaded = _play(load=False), _play(load=True)
    assert len(quiet) == len(KEYS)
    for a, b in zip(quiet, loaded):
        assert a == b, (a, b)
        assert a["clock_limited"] == 0, a  # nothing ended on a wall-clock safety net
    # the episodes did something worth comparing: repairs happened in the stochastic world
    assert sum(r["replans"] for r in quiet if r["policy"] == "rp") > 0
