"""Same seed, same record: episodes are a function of (code, task, model, seed, settings).

Two processes at once, each with its own empty cache, beside a busy loop per core, play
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
KEYS = [("delivery_00", "ro", 0), ("delivery_00", "rp", 0)]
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


def _start() -> subprocess.Popen:
    env = dict(os.environ, PLANEXEC_CACHE_DIR=tempfile.mkdtemp(prefix="planexec-det-"),
               PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-c", PLAY, json.dumps(KEYS),
                             json.dumps(NOT_COMPARED)], env=env, cwd=str(ROOT),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _rows(process: subprocess.Popen):
    out, err = process.communicate(timeout=900)
    assert process.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])


def test_two_processes_one_under_load_give_the_same_records():
    # both at once, beside a busy loop per core: each runs under the other's load as well
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(os.cpu_count() or 2)]
    try:
        first, second = _start(), _start()
        quiet, loaded = _rows(first), _rows(second)
    finally:
        for hog in hogs:
            hog.kill()
    assert len(quiet) == len(KEYS)
    for a, b in zip(quiet, loaded):
        assert a == b, (a, b)
        assert a["clock_limited"] == 0, a  # nothing ended on a wall-clock safety net
    # the episodes did something worth comparing: repairs happened in the stochastic world
    assert sum(r["replans"] for r in quiet if r["policy"] == "rp") > 0
