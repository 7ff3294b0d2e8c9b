"""A plan cache keyed by (task content hash, planner, settings), in memory and on disk.

Only definitive outcomes are stored (SOLVED, UNSOLVABLE): a timeout depends on the machine and
on the time limit, so it is retried.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Dict, Optional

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
        try:
            result = PlannerResult.from_json(json.loads(path.read_text()), cached=True)
        except (OSError, ValueError, KeyError, TypeError):
            return None
        self._memory[key] = result
        return result

    def put(self, key: str, result: PlannerResult) -> None:
        if result.status not in _CACHEABLE:
            return
        from dataclasses import replace

        self._memory[key] = replace(result, cached=True)
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{key}.json"
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(result.to_json()))
        os.replace(tmp, path)


_DEFAULT: Optional[PlanCache] = None


def default_cache() -> PlanCache:
    """The process-wide cache under ``cache_dir()/plans`` (``PLANEXEC_PLAN_CACHE=0``: memory)."""
    global _DEFAULT
    if _DEFAULT is None:
        from ..task.loader import cache_dir

        on_disk = os.environ.get("PLANEXEC_PLAN_CACHE", "1") != "0"
        _DEFAULT = PlanCache(cache_dir() / "plans" if on_disk else None)
    return _DEFAULT
