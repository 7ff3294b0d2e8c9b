"""The results file of an evaluation sweep: one SQLite row per finished episode.

A row is written (and committed) as its episode ends, keyed by (config hash, task, policy,
run), so a sweep that is killed loses at most the episodes that were running and, restarted
with the same configuration, runs only the keys it has no row for.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Set, Tuple, Union

COLUMNS: Tuple[Tuple[str, str], ...] = (
    ("config_hash", "TEXT NOT NULL"),
    ("task", "TEXT NOT NULL"),
    ("policy", "TEXT NOT NULL"),
    ("run", "INTEGER NOT NULL"),
    ("seed", "INTEGER NOT NULL"),
    ("orders", "INTEGER"),
    ("deadlines", "INTEGER"),
    ("success", "INTEGER NOT NULL"),
    ("replans", "INTEGER NOT NULL"),
    ("replan_causes", "TEXT"),        # JSON: replans by trigger (see DispatchEnv's info)
    ("actions_executed", "INTEGER NOT NULL"),
    ("failures", "INTEGER NOT NULL"),
    ("gat", "REAL"),
    ("steps", "INTEGER NOT NULL"),
    ("failure_reason", "TEXT"),
    ("clock_limited", "INTEGER"),  # calls that ended on a wall-clock safety net (0: reproducible)
    ("planner_limited", "INTEGER"),  # 1: ended on a repair whose planner's last effort bound hit
    ("repair_effort_level", "INTEGER"),  # the highest rung of the repair planner's ladder used
    ("planner_time", "REAL"),     # the repairer's compute time over the episode, seconds
    ("policy_time", "REAL"),      # the policy's decision time over the episode, seconds
    ("wall_time", "REAL"),
    ("versions", "TEXT"),
    ("finished_at", "TEXT"),
)
NAMES = tuple(name for name, _ in COLUMNS)
KEY = ("config_hash", "task", "policy", "run")


def results_file(path: Union[str, Path]) -> Path:
    """A results.sqlite, or the directory holding one; ValueError naming a missing one."""
    path = Path(path)
    file = path / "results.sqlite" if path.is_dir() else path
    if not file.is_file():
        raise ValueError(f"{file}: no such results file")
    return file
# what depends on the machine's speed, not on the episode: left out when comparing runs
TIMING = ("planner_time", "policy_time", "wall_time", "finished_at")

Key = Tuple[str, str, str, int]


class ResultsStore:
    """An SQLite results file (created on first use). Also a context manager."""

    def __init__(self, path: Union[str, Path]):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(str(self.path), timeout=60.0)
        self._db.execute("PRAGMA journal_mode=WAL")
        columns = ", ".join(f"{name} {kind}" for name, kind in COLUMNS)
        self._db.execute(f"CREATE TABLE IF NOT EXISTS episodes ({columns}, "
                         f"PRIMARY KEY ({', '.join(KEY)}))")
        self._db.execute("CREATE TABLE IF NOT EXISTS configs (config_hash TEXT PRIMARY KEY, "
                         "config TEXT NOT NULL)")
        present = {r[1] for r in self._db.execute("PRAGMA table_info(episodes)")}
        for name, kind in COLUMNS:  # a results file of older code: its rows get NULL there
            if name not in present:
                self._db.execute(f"ALTER TABLE episodes ADD COLUMN {name} {kind}")
        self._db.commit()

    def __enter__(self) -> "ResultsStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._db.close()

    def save_config(self, config_hash: str, config_json: str) -> None:
        self._db.execute("INSERT OR IGNORE INTO configs VALUES (?, ?)",
                         (config_hash, config_json))
        self._db.commit()

    def done_keys(self, config_hash: str) -> Set[Key]:
        cursor = self._db.execute("SELECT config_hash, task, policy, run FROM episodes "
                                  "WHERE config_hash = ?", (config_hash,))
        return {tuple(r) for r in cursor}  # type: ignore[misc]

    def add(self, row: Dict[str, object]) -> bool:
        """Store one episode's row; False (and nothing written) if its key is already there."""
        missing = [n for n in NAMES if n not in row]
        if missing:
            raise ValueError(f"results row lacks field(s) {', '.join(missing)}")
        cursor = self._db.execute(
            f"INSERT OR IGNORE INTO episodes ({', '.join(NAMES)}) "
            f"VALUES ({', '.join('?' * len(NAMES))})", [row[n] for n in NAMES])
        self._db.commit()
        return cursor.rowcount == 1

    def rows(self, config_hash: Optional[str] = None) -> List[Dict[str, object]]:
        query = f"SELECT {', '.join(NAMES)} FROM episodes"
        args: Iterable = ()
        if config_hash is not None:
            query += " WHERE config_hash = ?"
            args = (config_hash,)
        query += " ORDER BY task, policy, run"
        return [dict(zip(NAMES, r)) for r in self._db.execute(query, tuple(args))]

    def config_hashes(self) -> List[str]:
        return [r[0] for r in self._db.execute(
            "SELECT DISTINCT config_hash FROM episodes ORDER BY config_hash")]

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0])
