"""Resumable experiment runs in a JSON-lines file: one row per (case, method), appended as
each run ends, so a killed sweep resumes where it stopped (paper 001's and 002's drivers)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable, Iterable, List, Optional, Sequence


def sweep(run, cases: Iterable, out: Path, methods: Sequence[str], progress=None,
          matches: Optional[Callable[[dict, Any], bool]] = None, **kwargs) -> List[dict]:
    """Runs ``run(case, method, **kwargs)`` for every (case, method) not yet in ``out`` (JSON
    lines, one row appended as each run ends); returns all rows. A ValueError (e.g. a plan
    too large for the env) becomes a failed row, not a crash. ``matches(row, case)``: whether
    a row with the case's name is really that case's (default: yes); rows that fail it are
    run again, and the newer row comes later in the file."""
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = read_rows(out)
    cases = list(cases)
    by_name = {c.name: c for c in cases}
    done = {(r["name"], r["method"]) for r in rows
            if matches is None or r["name"] not in by_name or matches(r, by_name[r["name"]])}
    todo = [(c, m) for c in cases for m in methods if (c.name, m) not in done]
    for case, method in (progress(todo) if progress else todo):
        try:
            row = run(case, method, **kwargs)
        except ValueError as e:
            row = {**asdict(case), "method": method, "solved": False, "gat": None,
                   "replans": 0, "planner_time": 0.0, "failure_reason": f"error: {e}",
                   "wall_time": 0.0}
        with out.open("a") as f:
            f.write(json.dumps(row) + "\n")
        rows.append(row)
    return rows


def read_rows(path: Path) -> List[dict]:
    """The rows of a results file; a last line cut short by a kill is dropped."""
    if not path.exists():
        return []
    lines = [line for line in path.read_text().splitlines() if line.strip()]
    rows = []
    for number, line in enumerate(lines, start=1):
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            if number != len(lines):
                raise ValueError(f"{path}, line {number}: not a JSON row") from None
    return rows
