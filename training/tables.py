"""Paper 000's Table 4a from a results file, beside the paper's own numbers, and its plots.

Layout (as in the paper): deadline-free tasks with 2 and with 3 orders, and tasks with
deadlines; per policy, coverage (share of runs that delivered every order), the average
number of replans over the successful runs and the average number of actions executed over
the successful runs (the paper's caption says "across successful tasks" for replans; we use
the same runs for actions so that the two averages describe the same episodes).

Beside the paper's columns, every table compares each policy with a reference (RO when it was
run, else the first policy) on the episodes both played (same task, run and so seed), per
group and over all tasks: coverage with its Wilson interval, the exact McNemar p-value of the
paired successes and the mean paired GAT difference on the episodes both solved, with a
fixed-seed bootstrap interval (``training.stats``).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple, Union

from .results import ResultsStore, results_file
from .stats import Z95, Comparison, compare, coverage_interval, reference

GROUPS: Tuple[Tuple[str, str, Optional[int]], ...] = (
    ("df2", "Deadline-free, 2 orders", 2),
    ("df3", "Deadline-free, 3 orders", 3),
    ("df4", "Deadline-free, 4+ orders", 4),  # the hard tier and folders (not in the paper)
    ("dl", "With deadlines", None),
)
# Table 4a of paper 000: (coverage, average replans, average actions executed)
PAPER: Dict[Tuple[str, str], Tuple[float, float, float]] = {
    ("df2", "ro"): (0.98, 0.9, 12.5), ("df3", "ro"): (0.94, 0.9, 17.2),
    ("df2", "rp"): (0.98, 1.6, 13.7), ("df3", "rp"): (0.97, 2.0, 19.3),
    ("dl", "ro"): (0.91, 0.7, 17.3), ("dl", "rp"): (0.97, 2.9, 19.6),
}
ALL = ("all", "All tasks")  # the overall rows of write_tables (build_cells(overall=True))
TITLES: Dict[str, str] = {**{g: t for g, t, _ in GROUPS}, ALL[0]: ALL[1]}
TIE_NOTE = ("A difference whose McNemar p >= 0.05 (coverage) or whose bootstrap interval "
            "contains 0 (GAT) is a tie.")


@dataclass(frozen=True)
class Cell:
    """One (group, policy) of the table, with 95% intervals."""

    group: str
    policy: str
    runs: int
    successes: int
    coverage: float
    coverage_ci: Tuple[float, float]
    replans: float
    replans_ci: float          # half-width
    actions: float
    actions_ci: float
    gat: float
    paper: Optional[Tuple[float, float, float]]
    causes: Tuple[Tuple[str, float], ...] = ()  # replans per successful run, by trigger
    comparison: Optional[Comparison] = None  # paired with the reference policy (not its own)


CAUSES = (("action_failed", "action failed"), ("precondition_false", "condition false"),
          ("temporal_violation", "temporal violation"), ("no_trigger", "no valid order"))


def _causes(rows: Sequence[dict]) -> Tuple[Tuple[str, float], ...]:
    totals: Dict[str, int] = {}
    for r in rows:
        for cause, count in json.loads(r.get("replan_causes") or "{}").items():
            totals[cause] = totals.get(cause, 0) + count
    return tuple((c, totals.get(c, 0) / len(rows) if rows else math.nan) for c, _ in CAUSES)


def label(policy: str) -> str:
    """How a policy is named in tables: RO, RP, the shipped model (ours: not in the papers),
    or the run folder of a learned model."""
    if policy == "learned":
        return "learned (ours)"
    if policy == "learned_single":
        return "learned single-agent (ours)"
    if policy.startswith("learned:"):
        path = policy[len("learned:"):].rstrip("/")
        if path.endswith(".zip"):
            path = path.rsplit("/", 1)[0]
        return "learned " + path.rsplit("/", 1)[-1]
    return policy.upper()


def group_of(row: dict) -> str:
    if row["deadlines"]:
        return "dl"
    orders = int(row["orders"] or 0)
    return "df2" if orders <= 2 else "df3" if orders == 3 else "df4"


wilson = coverage_interval  # the 95% Wilson score interval (training.stats), by its old name


def mean_ci(values: Sequence[float]) -> Tuple[float, float]:
    """Mean and the half-width of its normal-approximation 95% interval."""
    n = len(values)
    if n == 0:
        return (math.nan, math.nan)
    mean = sum(values) / n
    if n == 1:
        return (mean, math.nan)
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return (mean, Z95 * math.sqrt(var / n))


def build_cells(rows: Iterable[dict], policies: Optional[Sequence[str]] = None,
                overall: bool = False, paper: bool = True) -> List[Cell]:
    """The table's cells, group by group (then, with ``overall``, group "all" over every
    task), in the order of ``policies`` (default: sorted). Each cell of a policy other than
    the reference (``stats.reference``: RO if present, else the first policy) has its
    ``comparison`` with the reference on the same group's episodes; ``paper``: paper 000's
    numbers beside the groups (for the paper suite only)."""
    rows = list(rows)
    by: Dict[Tuple[str, str], List[dict]] = {}
    for row in rows:
        by.setdefault((group_of(row), row["policy"]), []).append(row)
        if overall:
            by.setdefault((ALL[0], row["policy"]), []).append(row)
    names = list(policies) if policies else sorted({p for _, p in by})
    present = [n for n in names if any(p == n for _, p in by)]
    ref = reference(present) if present else ""
    cells = []
    for group in [g for g, _, _ in GROUPS] + ([ALL[0]] if overall else []):
        for policy in names:
            runs = by.get((group, policy), [])
            if not runs:
                continue
            comparison = (compare(runs + by.get((group, ref), []), policy, ref)
                          if policy != ref else None)
            ok = [r for r in runs if r["success"]]
            replans = mean_ci([r["replans"] for r in ok])
            actions = mean_ci([r["actions_executed"] for r in ok])
            gats = [r["gat"] for r in ok if r["gat"] is not None]
            cells.append(Cell(group, policy, len(runs), len(ok), len(ok) / len(runs),
                              wilson(len(ok), len(runs)), replans[0], replans[1], actions[0],
                              actions[1], sum(gats) / len(gats) if gats else math.nan,
                              PAPER.get((group, policy)) if paper else None, _causes(ok),
                              comparison))
    return cells


def _fmt(value: Optional[float], kind: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.0%}" if kind == "coverage" else f"{value:.1f}"


def _p(value: float) -> str:
    if math.isnan(value):
        return "-"
    return "<0.001" if value < 0.001 else f"{value:.3f}"


def _signed(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:+.1f}"


def coverage_text(c: Cell) -> str:
    """Coverage with its 95% interval, e.g. ``97% [93%, 99%]``."""
    lo, hi = c.coverage_ci
    return f"{_fmt(c.coverage, 'coverage')} [{_fmt(lo, 'coverage')}, {_fmt(hi, 'coverage')}]"


def gat_diff_text(comparison: Optional[Comparison]) -> str:
    """The mean paired GAT difference with its bootstrap interval, e.g. ``-1.2 [-2.0, -0.4]``."""
    if comparison is None or math.isnan(comparison.gat_diff):
        return "-"
    return (f"{_signed(comparison.gat_diff)} [{_signed(comparison.gat_diff_low)}, "
            f"{_signed(comparison.gat_diff_high)}]")


def paired_markdown(cells: Sequence[Cell]) -> str:
    """Each policy against the reference, per group and over all tasks."""
    ref = next((c.comparison.baseline for c in cells if c.comparison), None)
    if ref is None:
        return ""
    name = label(ref)
    lines = [f"| Tasks | Policy | Coverage (95% CI) | Pairs | Won / lost vs {name} | "
             f"McNemar p | GAT - {name}, both solved (95% CI) | Verdict |",
             "|---|---|---:|---:|---:|---:|---:|---|"]
    for c in cells:
        k = c.comparison
        paired = ("-", "-", "-", "-", "reference") if k is None else (
            str(k.pairs), f"{k.b} / {k.c}", _p(k.p), gat_diff_text(k), k.verdict)
        lines.append(f"| {TITLES[c.group]} | {label(c.policy)} | {coverage_text(c)} | " +
                     " | ".join(paired) + " |")
    lines.append("")
    lines.append(f"Paired with {name} on the episodes both played (same task and run, so the "
                 f"same seed): won / lost counts the pairs only one of the two solved, McNemar "
                 f"p is the exact two-sided test on them, and the GAT difference is the mean "
                 f"over the pairs both solved with a percentile bootstrap interval (10,000 "
                 f"resamples, seed 0; negative: sooner than {name}). {TIE_NOTE}")
    return "\n".join(lines)


def markdown(cells: Sequence[Cell]) -> str:
    """Table 4a's layout: ours, with the paper's value in parentheses; then each policy paired
    with the reference (``paired_markdown``) and the replans by cause."""
    lines = ["| Tasks | Policy | Runs | Coverage | Avg. replans | Avg. #actions | Avg. GAT |",
             "|---|---|---:|---:|---:|---:|---:|"]
    titles = TITLES
    for c in cells:
        paper = c.paper or (None, None, None)
        cov = f"{_fmt(c.coverage, 'coverage')} ({_fmt(paper[0], 'coverage')})"
        rep = f"{_fmt(c.replans, 'mean')} ({_fmt(paper[1], 'mean')})"
        act = f"{_fmt(c.actions, 'mean')} ({_fmt(paper[2], 'mean')})"
        lines.append(f"| {titles[c.group]} | {label(c.policy)} | {c.runs} | {cov} | {rep} | "
                     f"{act} | {_fmt(c.gat, 'mean')} |")
    lines.append("")
    lines.append("Ours (paper 000's Table 4a in parentheses). Replans, actions and GAT (goal "
                 "achievement time, simulated time units) are averaged over successful runs.")
    lines.append("")
    paired = paired_markdown(cells)
    if paired:
        lines.append(paired)
        lines.append("")
    lines.append(causes_markdown(cells))
    found = claims_markdown(cells)
    if found:
        lines += ["", found]
    return "\n".join(lines)


def claims(cells: Sequence[Cell], ro: str = "ro", rp: str = "rp") -> List[Tuple[str, str]]:
    """Paper 000's three claims on Table 4a, checked on ``cells``: ``(claim, verdict)`` with
    the numbers (an empty list without both RO and RP). A claim holds in a group when its
    inequality does; coverage is also tested by McNemar, the paper's claim being a
    difference, so one inside the noise is called a tie."""
    at = {(c.group, c.policy): c for c in cells}
    groups = [g for g, _, _ in GROUPS if (g, ro) in at and (g, rp) in at]
    if not groups:
        return []
    out = []
    for what, field_name in (("fewer replans with RO than RP", "replans"),
                             ("fewer actions executed with RO than RP", "actions")):
        parts, held = [], 0
        for g in groups:
            a, b = getattr(at[g, ro], field_name), getattr(at[g, rp], field_name)
            held += a < b
            parts.append(f"{g} {a:.2f} vs {b:.2f}")
        verdict = "holds" if held == len(groups) else f"holds in {held} of {len(groups)} groups"
        out.append((what, f"{verdict} ({'; '.join(parts)})"))
    if ("dl", ro) in at and ("dl", rp) in at:
        a, b = at["dl", ro], at["dl", rp]
        cmp = b.comparison
        p = f", McNemar p = {_p(cmp.p)}" if cmp is not None else ""
        if b.coverage > a.coverage and cmp is not None and cmp.p < 0.05:
            verdict = "holds"
        elif b.coverage > a.coverage:
            verdict = "higher, but a tie within the noise"
        else:
            verdict = "does not hold"
        out.append(("RP's coverage higher than RO's with deadlines",
                    f"{verdict} (RP {b.coverage:.0%} vs RO {a.coverage:.0%}{p})"))
    return out


def claims_markdown(cells: Sequence[Cell]) -> str:
    found = claims(cells)
    if not found:
        return ""
    lines = ["| Paper 000's claim | Here |", "|---|---|"]
    lines += [f"| {what} | {verdict} |" for what, verdict in found]
    return "\n".join(lines)


def causes_markdown(cells: Sequence[Cell]) -> str:
    """Replans per successful run by the trigger active at the REPAIR."""
    titles = TITLES
    lines = ["| Tasks | Policy | " + " | ".join(title for _, title in CAUSES) + " |",
             "|---|---|" + "---:|" * len(CAUSES)]
    for c in cells:
        values = dict(c.causes)
        lines.append(f"| {titles[c.group]} | {label(c.policy)} | " +
                     " | ".join(_fmt(values.get(k, math.nan), "mean") for k, _ in CAUSES) +
                     " |")
    lines.append("")
    lines.append("Replans per successful run by the trigger active when REPAIR came (\"no "
                 "valid order\": RO found no order to follow without a trigger, e.g. a "
                 "machine seen off after its switch_on).")
    return "\n".join(lines)


def terminal(cells: Sequence[Cell]) -> str:
    titles = TITLES
    w = max([10] + [len(label(c.policy)) for c in cells])
    head = (f"{'tasks':<24} {'policy':<{w}} {'runs':>4}  {'coverage':>15}  {'replans':>11}  "
            f"{'actions':>13}  {'GAT':>7}")
    out = [head, "-" * len(head)]
    for c in cells:
        paper = c.paper or (None, None, None)
        out.append(f"{titles[c.group]:<24} {label(c.policy):<{w}} {c.runs:>4}  "
                   f"{_fmt(c.coverage, 'coverage'):>6} ({_fmt(paper[0], 'coverage'):>5})  "
                   f"{_fmt(c.replans, 'mean'):>4} ({_fmt(paper[1], 'mean'):>4})  "
                   f"{_fmt(c.actions, 'mean'):>5} ({_fmt(paper[2], 'mean'):>5})  "
                   f"{_fmt(c.gat, 'mean'):>7}")
    out.append("ours (paper 000, Table 4a); replans/actions/GAT over successful runs")
    out.append("")
    out.append(f"{'replans by cause':<{25 + w}} " + " ".join(f"{t:>18}" for _, t in CAUSES))
    for c in cells:
        values = dict(c.causes)
        out.append(f"{titles[c.group]:<24} {label(c.policy):<{w}} " +
                   " ".join(f"{_fmt(values.get(k, math.nan), 'mean'):>18}" for k, _ in CAUSES))
    ref = next((c.comparison.baseline for c in cells if c.comparison), None)
    if ref is not None:
        out.append("")
        out.append(f"{'paired vs ' + label(ref):<{25 + w}} {'coverage [95% CI]':>18} "
                   f"{'pairs':>5} {'won/lost':>9} {'McNemar p':>9}  {'GAT diff [95% CI]':<22} "
                   f"verdict")
        for c in cells:
            k = c.comparison
            if k is None:
                continue
            out.append(f"{titles[c.group]:<24} {label(c.policy):<{w}} {coverage_text(c):>18} "
                       f"{k.pairs:>5} {f'{k.b}/{k.c}':>9} {_p(k.p):>9}  "
                       f"{gat_diff_text(k):<22} {k.verdict}")
        out.append(TIE_NOTE)
    found = claims(cells)
    if found:
        out.append("")
        out += [f"paper 000's claim: {what}: {verdict}" for what, verdict in found]
    return "\n".join(out)


# the CSV's paired columns: empty on the reference's own rows
PAIRED = ("vs", "pairs", "b", "c", "mcnemar_p", "both_solved", "gat_diff", "gat_diff_low",
          "gat_diff_high", "verdict")


def write_csv(cells: Sequence[Cell], path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["group", "policy", "runs", "successes", "coverage", "coverage_lo",
                         "coverage_hi", "replans", "replans_ci", "actions", "actions_ci",
                         "gat", "paper_coverage", "paper_replans", "paper_actions", *PAIRED])
        for c in cells:
            paper = c.paper or ("", "", "")
            k = c.comparison
            paired = ("",) * len(PAIRED) if k is None else (
                k.baseline, k.pairs, k.b, k.c, f"{k.p:.6g}", k.both_solved,
                f"{k.gat_diff:.4f}", f"{k.gat_diff_low:.4f}", f"{k.gat_diff_high:.4f}", k.verdict)
            writer.writerow([c.group, c.policy, c.runs, c.successes, f"{c.coverage:.4f}",
                             f"{c.coverage_ci[0]:.4f}", f"{c.coverage_ci[1]:.4f}",
                             f"{c.replans:.4f}", f"{c.replans_ci:.4f}", f"{c.actions:.4f}",
                             f"{c.actions_ci:.4f}", f"{c.gat:.4f}", *paper, *paired])


def plot(cells: Sequence[Cell], path: Path) -> None:
    """Coverage, replans and actions per policy and task group, with 95% intervals, beside
    the paper's values (hollow markers)."""
    import matplotlib  # with numpy, for the figure only: the module loads without either

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    groups = [g for g, _, _ in GROUPS if any(c.group == g for c in cells)]
    policies = sorted({c.policy for c in cells})
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    width = 0.8 / max(1, len(policies))
    for ax, metric, title in zip(axes, ("coverage", "replans", "actions"),
                                 ("Coverage", "Avg. replans (successful runs)",
                                  "Avg. actions executed (successful runs)")):
        for k, policy in enumerate(policies):
            xs, ys, errs, paper_y = [], [], [], []
            for i, g in enumerate(groups):
                cell = next((c for c in cells if c.group == g and c.policy == policy), None)
                if cell is None:
                    continue
                xs.append(i + (k - (len(policies) - 1) / 2) * width)
                if metric == "coverage":
                    ys.append(cell.coverage)
                    errs.append((max(0.0, cell.coverage - cell.coverage_ci[0]),
                                 max(0.0, cell.coverage_ci[1] - cell.coverage)))
                else:
                    ys.append(getattr(cell, metric))
                    half = getattr(cell, metric + "_ci")
                    errs.append((0.0, 0.0) if math.isnan(half) else (half, half))
                index = ("coverage", "replans", "actions").index(metric)
                paper_y.append(cell.paper[index] if cell.paper else math.nan)
            bars = ax.bar(xs, ys, width, yerr=np.array(errs).T if errs else None, capsize=3,
                          label=label(policy))
            ax.scatter(xs, paper_y, marker="D", facecolors="none",
                       edgecolors=bars.patches[0].get_facecolor() if bars.patches else "k",
                       zorder=3, s=40, linewidths=1.5)
        ax.set_xticks(range(len(groups)))
        ax.set_xticklabels([{"df2": "no deadline\n2 orders", "df3": "no deadline\n3 orders",
                             "df4": "no deadline\n4+ orders", "dl": "deadlines"}[g]
                            for g in groups])
        ax.set_title(title, fontsize=10)
        if metric == "coverage":
            ax.set_ylim(0, 1.05)
    axes[0].legend(loc="lower left", fontsize=8, title="bars: ours\n◇: paper", title_fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_tables(rows: Sequence[dict], out_dir: Path,
                 policies: Optional[Sequence[str]] = None, paper: bool = True) -> List[Cell]:
    """table4a.md, table4a.csv and table4a.png in ``out_dir``; returns the cells (each group,
    then "all" over every task)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cells = build_cells(rows, policies, overall=True, paper=paper)
    (out_dir / "table4a.md").write_text(markdown(cells) + "\n")
    write_csv(cells, out_dir / "table4a.csv")
    if cells:
        plot(cells, out_dir / "table4a.png")
    return cells


def table_command(results: Union[str, Path], *, config: Optional[str] = None,
                  out: Optional[Union[str, Path]] = None) -> int:
    """``planexec table``: Table 4a again from ``results`` (a results.sqlite or the directory
    holding it) for configuration ``config`` (needed when the file holds several), printed
    and written to ``out`` (default: beside the results file). ValueError for a missing or
    empty file."""
    results = results_file(results)
    with ResultsStore(results) as store:
        hashes = store.config_hashes()
        if not hashes:
            raise ValueError(f"{results}: no episodes yet")
        if config is None and len(hashes) > 1:
            raise ValueError(f"{results} holds {len(hashes)} configurations "
                             f"({', '.join(hashes)}); choose one with --config")
        rows = store.rows(config or hashes[0])
    print(terminal(write_tables(rows, Path(out) if out else results.parent)))
    return 0
