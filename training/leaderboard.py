"""A leaderboard of dispatchers: one markdown page ranking the policies of results files.

Each results file (``training.results``) is a tier with a label (``paper``, ``hard``, ...). Of
each file only the rows of its newest configuration are used: the config hash whose last
episode finished last (``finished_at``), so that a file that kept the rows of older code is
ranked on its current code. Per tier, one row per policy, sorted by coverage (descending),
then mean GAT on solved episodes (ascending), each policy paired with RO (``training.stats``)
and given a verdict: better / worse by the exact McNemar test on coverage (p < 0.05), else by
the bootstrap interval of the paired GAT difference excluding 0 (lower is better), else tie.

``planexec leaderboard TIER=RESULTS [...] --out PAGE`` calls :func:`leaderboard_command`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

from .results import ResultsStore, results_file
from .stats import Comparison, compare, coverage_interval, reference
from .tables import label

Tier = Tuple[str, Path]


@dataclass(frozen=True)
class Entry:
    """One policy of a tier: its episodes, their averages and its comparison with the
    reference (None for the reference itself)."""

    policy: str
    episodes: int
    successes: int
    coverage: float
    coverage_ci: Tuple[float, float]
    replans: float   # mean over solved episodes, as in Table 4a
    actions: float   # mean over solved episodes
    gat: float       # mean over solved episodes
    comparison: Optional[Comparison]

    @property
    def verdict(self) -> str:
        return "reference" if self.comparison is None else self.comparison.verdict


@dataclass(frozen=True)
class Board:
    """One tier: where its rows came from and its entries, best first."""

    tier: str
    source: str
    config_hash: str
    baseline: str
    entries: Tuple[Entry, ...]


def parse_tier(text: str) -> Tier:
    """``TIER=PATH`` as a (label, path); ValueError naming ``text`` when it is not one."""
    name, sep, path = text.partition("=")
    name, path = name.strip(), path.strip()
    if not sep or not name or not path:
        raise ValueError(f"{text!r} is not TIER=RESULTS (e.g. paper=results/paper/results.sqlite)")
    return (name, Path(path))


def newest_rows(path: Union[str, Path]) -> Tuple[str, List[dict]]:
    """The config hash of ``path`` whose last episode finished last (ties and rows without
    ``finished_at``: the greater hash) and its rows; ValueError for a file with no episodes."""
    file = results_file(path)
    with ResultsStore(file) as store:
        hashes = store.config_hashes()
        if not hashes:
            raise ValueError(f"{file}: no episodes yet")
        rows = store.rows()
    last: Dict[str, str] = {h: "" for h in hashes}
    for r in rows:
        when = str(r.get("finished_at") or "")
        last[str(r["config_hash"])] = max(last[str(r["config_hash"])], when)
    newest = max(hashes, key=lambda h: (last[h], h))
    return newest, [r for r in rows if r["config_hash"] == newest]


def _mean(values: Sequence[float]) -> float:
    return sum(values) / len(values) if values else math.nan


def _rank(entry: Entry) -> Tuple[float, float, str]:
    return (-entry.coverage, math.inf if math.isnan(entry.gat) else entry.gat, entry.policy)


def board(tier: str, rows: Sequence[dict], *, source: str = "", config_hash: str = "",
          baseline: str = "ro") -> Board:
    """The entries of one tier's rows: each policy against ``baseline`` (the first policy by
    name if ``baseline`` has no rows), sorted by coverage, then mean GAT."""
    by: Dict[str, List[dict]] = {}
    for r in rows:
        by.setdefault(str(r["policy"]), []).append(r)
    if not by:
        raise ValueError(f"tier {tier!r} has no episodes")
    ref = reference(sorted(by), baseline)
    entries = []
    for policy, mine in by.items():
        ok = [r for r in mine if r["success"]]
        gats = [float(r["gat"]) for r in ok if r["gat"] is not None]
        entries.append(Entry(
            policy, len(mine), len(ok), len(ok) / len(mine), coverage_interval(len(ok), len(mine)),
            _mean([float(r["replans"]) for r in ok]),
            _mean([float(r["actions_executed"]) for r in ok]), _mean(gats),
            None if policy == ref else compare(mine + by[ref], policy, ref)))
    return Board(tier, source, config_hash, ref, tuple(sorted(entries, key=_rank)))


def _num(value: float, digits: int = 1) -> str:
    return "-" if math.isnan(value) else f"{value:.{digits}f}"


def _pct(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:.0%}"


def _signed(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:+.1f}"


def _p(value: float) -> str:
    return "<0.001" if value < 0.001 else f"{value:.3f}"


def board_markdown(b: Board) -> str:
    """One tier's section: a heading, where the rows came from, the table."""
    name = label(b.baseline)
    lines = [f"## {b.tier}", ""]
    if b.source:
        lines.append(f"`{b.source}`, configuration `{b.config_hash}`, "
                     f"{sum(e.episodes for e in b.entries)} episodes.")
        lines.append("")
    lines += [f"| Policy | Episodes | Coverage (95% CI) | McNemar p vs {name} | Mean replans | "
              f"Mean actions | Mean GAT | GAT - {name}, paired (95% CI) | Verdict vs {name} |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for e in b.entries:
        k = e.comparison
        cov = f"{_pct(e.coverage)} [{_pct(e.coverage_ci[0])}, {_pct(e.coverage_ci[1])}]"
        p = "-" if k is None else _p(k.p)
        diff = "-" if k is None or math.isnan(k.gat_diff) else (
            f"{_signed(k.gat_diff)} [{_signed(k.gat_diff_low)}, {_signed(k.gat_diff_high)}]")
        lines.append(f"| {label(e.policy)} | {e.episodes} | {cov} | {p} | {_num(e.replans)} | "
                     f"{_num(e.actions)} | {_num(e.gat)} | {diff} | {e.verdict} |")
    return "\n".join(lines)


def page(boards: Sequence[Board], command: str = "") -> str:
    """The whole page: title, how it was made and how to read it, one section per tier."""
    how = f" with `{command}`" if command else ""
    lines = ["# Leaderboard", "",
             f"Generated{how} from the results files below (do not edit by hand); of each "
             f"file, the rows of its newest configuration. Per tier, one row per policy, "
             f"sorted by coverage, then mean GAT (goal achievement time, simulated time "
             f"units). Replans, actions and GAT are averaged over the solved episodes. Each "
             f"policy is paired with the reference (RO when it was run) on the episodes both "
             f"played (same task and run, so the same seed): the exact two-sided McNemar p "
             f"on their successes, and the mean GAT difference on the episodes both solved "
             f"with a percentile bootstrap interval (10,000 resamples, seed 0; negative: "
             f"sooner than the reference). The verdict is better or worse by coverage when "
             f"McNemar p < 0.05, else by GAT when its interval excludes 0 (lower is better), "
             f"else tie.", ""]
    for b in boards:
        lines.append(board_markdown(b))
        lines.append("")
    return "\n".join(lines)


def leaderboard(tiers: Sequence[Union[str, Tier]], out: Union[str, Path],
                baseline: str = "ro") -> List[Board]:
    """Write the page for ``tiers`` (``TIER=PATH`` strings or (label, path) pairs) to ``out``
    and return its boards. ValueError naming the bad tier: malformed, repeated label,
    missing or empty file."""
    parsed = [parse_tier(t) if isinstance(t, str) else (t[0], Path(t[1])) for t in tiers]
    if not parsed:
        raise ValueError("no tiers: give TIER=RESULTS, e.g. paper=results/paper/results.sqlite")
    seen = set()
    boards = []
    for name, path in parsed:
        if name in seen:
            raise ValueError(f"tier {name!r} given twice")
        seen.add(name)
        config, rows = newest_rows(path)
        boards.append(board(name, rows, source=str(path), config_hash=config,
                            baseline=baseline))
    command = "planexec leaderboard " + " ".join(f"{n}={p}" for n, p in parsed) + \
        f" --out {out}"
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page(boards, command))
    return boards


def leaderboard_command(tiers: Sequence[str], out: Union[str, Path]) -> int:
    """``planexec leaderboard``: the page written to ``out``, and printed."""
    leaderboard(tiers, out)
    print(Path(out).read_text(), end="")
    print(f"leaderboard: {out}")
    return 0
