"""A plan cache keyed by (task content hash, planner, settings), in memory and on disk.

Only definitive outcomes are stored (SOLVED, UNSOLVABLE): a timeout depends on the machine and
on the time limit, so it is retried. Entries are JSON data read by
:meth:`PlannerResult.from_json`, never code; a malformed one is ignored with a warning (the
planner runs again and the entry is rewritten).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Dict, Optional

from ..task.loader import cache_dir
from .result import PlannerResult, PlanStatus

_CACHEABLE = (PlanStatus.SOLVED, PlanStatus.UNSOLVABLE)


def cache_key(task_hash: str, planner: str, settings: Dict) -> str:
    blob = json.dumps([task_hash, planner, settings], sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


class PlanCache:
    """``get``/``put`` results by key; ``folder=None`` keeps them in memory only."""

    def __init__(self, folder: Optional[Path] = None):
        self.folder = Path(folder) if folder is not None else None
        self._memory: Dict[str, PlannerResult] = {}

    def get(self, key: str) -> Optional[PlannerResult]:
        if key in self._memory:
            return self._memory[key]
        if self.folder is None:
            return None
        path = self.folder / f"{key}.json"
        result = _read_entry(path)
        if result is not None:
            self._memory[key] = result
        return result

    def put(self, key: str, result: PlannerResult) -> None:
        if result.status not in _CACHEABLE or result.clock_limited:
            return

        self._memory[key] = replace(result, cached=True)
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{key}.json"
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(result.to_json()))
        os.replace(tmp, path)


def _read_entry(path: Path) -> Optional[PlannerResult]:
    """The result stored in ``path``; None when there is none, or (with a warning naming the
    file) when it is not a well-formed entry."""
    try:
        result = PlannerResult.from_json(json.loads(path.read_text()), cached=True)
        _check_entry(result)
        return result
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError) as e:
        warnings.warn(f"ignoring the plan cache entry {path}: {type(e).__name__}: {e}",
                      stacklevel=3)
        return None


def _check_entry(result: PlannerResult) -> None:
    """Raises ValueError unless ``result`` is a cacheable outcome with a well-typed plan."""
    if result.status not in _CACHEABLE or (result.plan is None) == result.solved:
        raise ValueError(f"a {result.status.value} entry with plan {result.plan!r:.40}")
    for step in result.plan or ():
        numbers = (step.start,) if step.duration is None else (step.start, step.duration)
        if not isinstance(step.action, str) or not all(isinstance(a, str) for a in step.args) \
                or not all(type(x) in (int, float) and math.isfinite(x) for x in numbers):
            raise ValueError(f"a malformed plan step {step!r:.60}")


_DEFAULT: Optional[PlanCache] = None


def default_cache() -> PlanCache:
    """The process-wide cache under ``cache_dir()/plans`` (``PLANEXEC_PLAN_CACHE=0``: memory)."""
    global _DEFAULT
    if _DEFAULT is None:
        on_disk = os.environ.get("PLANEXEC_PLAN_CACHE", "1") != "0"
        _DEFAULT = PlanCache(cache_dir() / "plans" if on_disk else None)
    return _DEFAULT
