"""Running an external planner binary on PDDL text under a hard wall-clock limit.

The planner gets the domain and problem as ``d.pddl`` and ``p.pddl`` in a fresh temporary
directory (its working directory, where it writes its plan files). It runs in its own
session, so that at the limit, and after it exits, the whole process group is killed: a
driver's translator or search child is never left running.
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, List

#: seconds past the planner's own time limit before it is killed
GRACE_SECONDS = 2.0


@dataclass(frozen=True)
class TaskFiles:
    """The temporary directory of one call and the task files in it."""

    folder: str
    domain: str
    problem: str

    def path(self, name: str) -> str:
        return os.path.join(self.folder, name)


@contextmanager
def task_files(domain_text: str, problem_text: str, prefix: str) -> Iterator[TaskFiles]:
    """Writes the task into a temporary directory that is removed afterwards."""
    with tempfile.TemporaryDirectory(prefix=prefix) as folder:
        files = TaskFiles(folder, os.path.join(folder, "d.pddl"), os.path.join(folder, "p.pddl"))
        Path(files.domain).write_text(domain_text)
        Path(files.problem).write_text(problem_text)
        yield files


@dataclass(frozen=True)
class Completed:
    """How a planner process ended: ``timed_out`` when it was killed at the limit (then
    ``returncode`` is the kill's and the output is what it printed until then)."""

    returncode: int
    stdout: str
    stderr: str
    elapsed: float
    timed_out: bool


def _kill_group(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def run_killable(cmd: List[str], cwd: str, time_limit: float) -> Completed:
    """Runs ``cmd`` in ``cwd``; kills its process group ``GRACE_SECONDS`` after
    ``time_limit``, and once it has exited (whatever it left behind)."""
    began = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    timed_out = False
    try:
        stdout, stderr = proc.communicate(timeout=time_limit + GRACE_SECONDS)
    except subprocess.TimeoutExpired:
        timed_out = True
        _kill_group(proc.pid)
        stdout, stderr = proc.communicate()
    finally:
        _kill_group(proc.pid)
    return Completed(proc.returncode, stdout or "", stderr or "", time.perf_counter() - began,
                     timed_out)
