"""The shipped paper suite: 30 deadline-free tasks and 9 with deadlines (see make_suite)."""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional, Tuple

from . import DOMAIN_FILE, SUITE_DIR
from ...task import load_task


@dataclass(frozen=True)
class SuiteEntry:
    name: str
    problem_file: str
    deadlines: bool
    params: dict = field(default_factory=dict)
    deadline: Optional[float] = None

    @property
    def orders(self) -> int:
        return int(self.params["orders"])

    def task(self):
        return load_task(DOMAIN_FILE, self.problem_file)


def load_suite(name: Optional[str] = "paper") -> List[SuiteEntry]:
    """The entries of a suite, in manifest order (the manifest is read once per process); an
    unknown name (None included) is a ValueError."""
    if name != "paper":
        raise ValueError(f"unknown suite {name!r}; the shipped suite is 'paper'")
    return list(_entries(str(SUITE_DIR / "manifest.json")))


@functools.lru_cache(maxsize=4)
def _entries(manifest_file: str) -> Tuple[SuiteEntry, ...]:
    manifest = json.loads(Path(manifest_file).read_text())
    return tuple(SuiteEntry(t["name"], str(SUITE_DIR / t["file"]), t["deadlines"], t["params"],
                            t.get("deadline")) for t in manifest["tasks"])
