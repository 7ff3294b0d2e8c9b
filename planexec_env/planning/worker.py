"""A persistent child process that runs planner calls under a hard, killable time limit.

In-process planners (Kairos is a native extension) may ignore their own timeout or crash the
interpreter. Each call is therefore run in a child process (``python -m
planexec_env.planning.worker``, so no user ``__main__`` is re-imported); if the child does not
answer within the hard limit it is killed, and a fresh one is started on the next call, so the
caller never hangs. The child is reused between calls: its start-up is paid once. It dies
with its parent (a killed evaluation leaves no planner running).

Protocol: length-prefixed pickles on the child's stdin and on a private copy of its stdout;
the child's fd 1 is pointed at its stderr (a temporary file) so that native code printing to
stdout cannot corrupt the channel.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass
from typing import IO, Any, Optional, Tuple

_HEADER = struct.Struct("<Q")


@dataclass
class WorkerOutcome:
    kind: str  # "ok", "error" (the function raised), "timeout", "crash" (the child died)
    value: Any = None
    message: str = ""


def _write(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _read_exact(stream, n: int) -> bytes:
    chunks, left = [], n
    while left:
        chunk = stream.read(left)
        if not chunk:
            raise EOFError("worker closed its channel")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _read(stream):
    (size,) = _HEADER.unpack(_read_exact(stream, _HEADER.size))
    return pickle.loads(_read_exact(stream, size))


def _die_with_parent(parent: int) -> None:
    """Ends this worker when the process that started it dies (killed, crashed), so that a
    planner call that ignores its own limit does not outlive it. On Linux the kernel sends
    SIGKILL (``PR_SET_PDEATHSIG``); elsewhere, and in case the parent died first, a thread
    polls the parent id (it needs the GIL, which native planners may hold). Linux's signal
    follows the parent's thread that started the worker: a worker started from a thread that
    ends is restarted at the next call."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


def _serve() -> None:
    parent = int(os.environ.get("PLANEXEC_WORKER_PARENT", os.getppid()))
    _die_with_parent(parent)
    channel = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    requests = sys.stdin.buffer
    while True:
        try:
            module, function, args = _read(requests)
        except (EOFError, KeyboardInterrupt):
            return
        try:
            fn = getattr(importlib.import_module(module), function)
            reply = ("ok", fn(*args))
        except BaseException:  # report everything, keep serving
            reply = ("error", traceback.format_exc(limit=8))
        _write(channel, reply)


class WorkerProcess:
    """Calls ``module.function(*args)`` in a child process with a hard time limit."""

    def __init__(self) -> None:
        self._proc: Optional[subprocess.Popen] = None
        self._stderr: Optional[IO[bytes]] = None
        self._lock = threading.Lock()

    def _ensure(self) -> subprocess.Popen:
        """The running child, started if there is none."""
        if self._proc is not None and self._proc.poll() is None:
            return self._proc
        self.kill()
        self._stderr = tempfile.TemporaryFile()
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "planexec_env.planning.worker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=self._stderr, start_new_session=True,
            env=dict(os.environ, PLANEXEC_WORKER_PARENT=str(os.getpid())))
        return self._proc

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return ""
        self._stderr.seek(0, os.SEEK_END)
        size = self._stderr.tell()
        self._stderr.seek(max(0, size - 2000))
        return self._stderr.read().decode(errors="replace")

    def call(self, module: str, function: str, args: Tuple, hard_limit: float) -> WorkerOutcome:
        with self._lock:
            proc = self._ensure()
            assert proc.stdout is not None  # started with stdout=PIPE
            try:
                _write(proc.stdin, (module, function, args))
                ready, _, _ = select.select([proc.stdout], [], [], hard_limit)
                if not ready:
                    self.kill()
                    return WorkerOutcome("timeout", message=f"killed after {hard_limit:.1f} s")
                kind, value = _read(proc.stdout)
            except (EOFError, BrokenPipeError, OSError, pickle.UnpicklingError):
                code = self._proc.wait(timeout=5) if self._proc is not None else None
                tail = self._stderr_tail()
                self.kill()
                return WorkerOutcome("crash", message=f"planner process died (exit code "
                                                      f"{code})\n{tail}")
            if kind == "ok":
                return WorkerOutcome("ok", value)
            return WorkerOutcome("error", message=value)

    def kill(self) -> None:
        if self._proc is not None:
            if self._proc.poll() is None:
                try:
                    os.killpg(self._proc.pid, 9)
                except OSError:
                    self._proc.kill()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
            for stream in (self._proc.stdin, self._proc.stdout):
                try:
                    if stream is not None:  # (both are pipes)
                        stream.close()
                except OSError:
                    pass
        if self._stderr is not None:
            self._stderr.close()
        self._proc, self._stderr = None, None

    def __del__(self):
        try:
            self.kill()
        except Exception:
            pass


_WORKERS: dict = {}


def shared_worker(name: str) -> WorkerProcess:
    """One worker per planner name and per (parent) process."""
    key = (os.getpid(), name)  # a forked parent's worker is not ours
    if key not in _WORKERS:
        _WORKERS[key] = WorkerProcess()
    return _WORKERS[key]


if __name__ == "__main__":
    _serve()
