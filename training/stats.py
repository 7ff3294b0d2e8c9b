"""Paired statistics for comparing two dispatchers on the same episodes.

Every policy of a sweep plays each (task, run) with the same seed (``evaluate.episode_seed``),
so two policies' episodes come in pairs and are compared as pairs:

- coverage by the exact McNemar test on the discordant pairs (:func:`mcnemar_exact`), with a
  Wilson score interval for each policy's own coverage (:func:`coverage_interval`);
- goal achievement time (GAT) by the mean of the paired differences on the episodes that
  both policies solved, with a percentile bootstrap interval of fixed seed
  (:func:`paired_bootstrap`), so that a table built twice from the same rows is the same.

:func:`pair` turns results rows (``training.results``) into those numbers and
:func:`compare` adds the bootstrap; :func:`verdict` calls a comparison better, worse or a tie.
Pure ``math`` and ``numpy``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Iterable, Mapping, Sequence, Tuple

import numpy as np

Z95 = 1.959963984540054  # the standard normal's 97.5% quantile
ALPHA = 0.05              # the level at which a difference stops being a tie
RESAMPLES = 10_000
_CHUNK = 2_000_000        # bootstrap indices drawn at a time (16 MB)


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value from the discordant counts.

    ``b``: pairs where A succeeded and B failed; ``c``: the reverse. Under the null each
    discordant pair goes either way with probability 1/2, so the p-value is
    ``min(1, 2 * P[X <= min(b, c)])`` for ``X ~ Binomial(b + c, 1/2)``, computed exactly with
    integers; 1.0 when there is no discordant pair.
    """
    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be >= 0, got b={b}, c={c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1))
    return min(1.0, 2 * tail / 2 ** n)  # int / int: correctly rounded, no overflow


def coverage_interval(successes: int, n: int) -> Tuple[float, float]:
    """The 95% Wilson score interval of a proportion ``successes / n``; NaNs when ``n == 0``.

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0/n or n/n:
    its bounds are exactly 0 at 0/n and exactly 1 at n/n.
    """
    if not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    z2 = Z95 ** 2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def paired_bootstrap(diffs: Iterable[float], resamples: int = RESAMPLES, seed: int = 0,
                     level: float = 0.95) -> Tuple[float, float, float]:
    """The mean of paired differences and its percentile bootstrap interval.

    Returns ``(mean, low, high)``: the sample mean and the ``(1 - level) / 2`` and
    ``(1 + level) / 2`` quantiles of the means of ``resamples`` resamples with replacement,
    drawn by ``numpy.random.default_rng(seed)`` (fixed, so deterministic). NaNs for no
    differences; ``(d, d, d)`` when every difference is ``d`` (the resamples' means are
    then all ``d``, up to rounding).
    """
    x = np.asarray(list(diffs), dtype=float)
    if resamples < 1 or not 0 < level < 1:
        raise ValueError(f"need resamples >= 1 and 0 < level < 1, got {resamples}, {level}")
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    if np.all(x == x[0]):
        d = float(x[0])
        return (d, d, d)
    rng = np.random.default_rng(seed)
    means = np.empty(resamples)
    per = max(1, _CHUNK // x.size)
    for start in range(0, resamples, per):
        stop = min(resamples, start + per)
        means[start:stop] = x[rng.integers(0, x.size, size=(stop - start, x.size))].mean(axis=1)
    low, high = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return (float(x.mean()), float(low), float(high))


@dataclass(frozen=True)
class Paired:
    """``policy`` against ``baseline`` on the (task, run) keys both played.

    ``b``: pairs ``policy`` solved and ``baseline`` did not; ``c``: the reverse; ``p``: the
    exact McNemar p-value; ``diffs``: GAT of ``policy`` minus GAT of ``baseline`` on the
    pairs both solved, in (task, run) order (negative: ``policy`` reached the goals sooner).
    """

    policy: str
    baseline: str
    n: int
    b: int
    c: int
    p: float
    diffs: Tuple[float, ...]


@dataclass(frozen=True)
class Comparison:
    """A :class:`Paired` with the bootstrap of its GAT differences: what tables print."""

    baseline: str
    pairs: int
    b: int
    c: int
    p: float
    both_solved: int
    gat_diff: float
    gat_diff_low: float
    gat_diff_high: float

    @property
    def verdict(self) -> str:
        return verdict(self)


def _index(rows: Iterable[Mapping[str, object]], policy: str) -> Dict[Tuple[str, int], Mapping]:
    out: Dict[Tuple[str, int], Mapping] = {}
    for r in rows:
        if r["policy"] != policy:
            continue
        key = (str(r["task"]), int(r["run"]))  # type: ignore[call-overload]
        if key in out:
            raise ValueError(f"two rows of policy {policy!r} for task {key[0]!r}, run {key[1]} "
                             f"(rows of several configurations?)")
        out[key] = r
    return out


def pair(rows: Iterable[Mapping[str, object]], policy: str, baseline: str) -> Paired:
    """Pair ``policy``'s and ``baseline``'s rows by (task, run); keys that only one of them
    played are left out. GAT differences need a GAT on both sides (a solved episode has one).
    ValueError if a policy has two rows for a key."""
    rows = list(rows)
    mine, theirs = _index(rows, policy), _index(rows, baseline)
    keys = sorted(mine.keys() & theirs.keys())
    b = c = 0
    diffs = []
    for key in keys:
        a_ok, b_ok = bool(mine[key]["success"]), bool(theirs[key]["success"])
        b += a_ok and not b_ok
        c += b_ok and not a_ok
        ga, gb = mine[key].get("gat"), theirs[key].get("gat")
        if a_ok and b_ok and ga is not None and gb is not None:
            diffs.append(float(ga) - float(gb))
    return Paired(policy, baseline, len(keys), b, c, mcnemar_exact(b, c), tuple(diffs))


def compare(rows: Iterable[Mapping[str, object]], policy: str, baseline: str,
            resamples: int = RESAMPLES, seed: int = 0) -> Comparison:
    """:func:`pair` and the bootstrap of its GAT differences (fixed ``seed``)."""
    paired = pair(rows, policy, baseline)
    mean, low, high = paired_bootstrap(paired.diffs, resamples=resamples, seed=seed)
    return Comparison(baseline, paired.n, paired.b, paired.c, paired.p, len(paired.diffs),
                      mean, low, high)


def verdict(comparison: Comparison, alpha: float = ALPHA) -> str:
    """"better", "worse" or "tie" for the policy against the baseline: by coverage when the
    McNemar p-value is below ``alpha`` (more pairs won than lost: better), else by GAT when
    its bootstrap interval excludes 0 (lower GAT is better), else a tie."""
    if comparison.p < alpha:
        return "better" if comparison.b > comparison.c else "worse"
    low, high = comparison.gat_diff_low, comparison.gat_diff_high
    if not (math.isnan(low) or math.isnan(high)):
        if high < 0:
            return "better"
        if low > 0:
            return "worse"
    return "tie"


def reference(policies: Sequence[str], preferred: str = "ro") -> str:
    """The policy the others are compared with: ``preferred`` if present, else the first."""
    if not policies:
        raise ValueError("no policies to compare")
    return preferred if preferred in policies else policies[0]
