"""Paired statistics (training/stats.py), their columns in Table 4a and the leaderboard page,
against values worked out by hand."""

import csv
import math

import numpy as np
import pytest

from planexec_env.cli import main
from training.leaderboard import board, leaderboard, newest_rows, parse_tier
from training.results import NAMES, ResultsStore
from training.stats import (Comparison, compare, coverage_interval, mcnemar_exact, pair,
                            paired_bootstrap, reference, verdict)
from training.tables import TIE_NOTE, build_cells, markdown, write_tables

Z2 = 1.959963984540054 ** 2  # 3.841458820694124

# --- McNemar ----------------------------------------------------------------------------


def test_mcnemar_exact_by_hand():
    # b=1, c=9: 2 * (C(10,0) + C(10,1)) / 2^10 = 2 * 11 / 1024
    assert mcnemar_exact(1, 9) == 22 / 1024 == 0.021484375
    # b=0, c=5: 2 * C(5,0) / 2^5
    assert mcnemar_exact(0, 5) == 2 / 32 == 0.0625
    # b=2, c=8: 2 * (1 + 10 + 45) / 1024
    assert mcnemar_exact(2, 8) == 112 / 1024
    # b=0, c=6: 2 / 64, the smallest c that is significant with b=0
    assert mcnemar_exact(0, 6) == 0.03125
    # b == c: 2 * P[X <= n/2] > 1, capped at 1
    assert mcnemar_exact(3, 3) == mcnemar_exact(1, 1) == mcnemar_exact(40, 40) == 1.0
    assert mcnemar_exact(0, 0) == 1.0  # no discordant pair
    for b in range(8):
        for c in range(8):
            assert mcnemar_exact(b, c) == mcnemar_exact(c, b)
    assert mcnemar_exact(0, 1000) == 2.0 ** -999  # big counts: exact integers, no overflow
    with pytest.raises(ValueError):
        mcnemar_exact(-1, 3)


# --- Wilson -----------------------------------------------------------------------------


def test_wilson_interval_by_hand():
    # 0/10: p = 0, so centre = (z^2/20) / (1 + z^2/10) and half = (z * z/20) / (1 + z^2/10)
    # are equal: low = 0, high = (z^2/10) / (1 + z^2/10) = z^2 / (10 + z^2) = 0.27753
    assert coverage_interval(0, 10) == (0.0, pytest.approx(Z2 / (10 + Z2)))
    assert Z2 / (10 + Z2) == pytest.approx(0.27753, abs=1e-5)
    # 10/10 mirrors it: low = 1 - 0.27753 = 10 / (10 + z^2) = 0.72247, high = 1
    assert coverage_interval(10, 10) == (pytest.approx(10 / (10 + Z2)), 1.0)
    assert 10 / (10 + Z2) == pytest.approx(0.72247, abs=1e-5)
    # 5/10: centre = 0.5 exactly; half = z * sqrt(0.25/10 + z^2/400) / (1 + z^2/10)
    #   = 1.96 * sqrt(0.025 + 0.0096036) / 1.3841459 = 1.96 * 0.1860205 / 1.3841459 = 0.26341
    low, high = coverage_interval(5, 10)
    assert low == pytest.approx(0.5 - 0.26341, abs=1e-5) and high == pytest.approx(0.76341,
                                                                                    abs=1e-5)
    assert all(math.isnan(v) for v in coverage_interval(0, 0))
    with pytest.raises(ValueError):
        coverage_interval(3, 2)


# --- bootstrap --------------------------------------------------------------------------


def test_bootstrap_of_constant_differences_is_that_constant():
    assert paired_bootstrap([0.1] * 7) == (0.1, 0.1, 0.1)
    assert paired_bootstrap([-3.0]) == (-3.0, -3.0, -3.0)
    assert all(math.isnan(v) for v in paired_bootstrap([]))


def test_bootstrap_is_seeded_and_contains_the_mean():
    diffs = np.random.default_rng(1).normal(0.5, 2.0, size=40)
    a = paired_bootstrap(diffs, resamples=2000, seed=0)
    assert a == paired_bootstrap(list(diffs), resamples=2000, seed=0)  # reproducible
    assert a != paired_bootstrap(diffs, resamples=2000, seed=1)       # the seed is used
    mean, low, high = a
    assert mean == pytest.approx(float(np.mean(diffs)))
    assert low < mean < high
    # {4, 5, 6}: all three resampled as 4 has probability 1/27 = 3.7% > 2.5%, so the 2.5%
    # quantile of the resample means is 4 (and the 97.5% one 6)
    assert paired_bootstrap([4.0, 5.0, 6.0]) == (5.0, 4.0, 6.0)


def test_bootstrap_width_matches_the_normal_theory_for_a_large_sample():
    sd, n = 3.0, 2000
    diffs = np.random.default_rng(7).normal(1.0, sd, size=n)
    _, low, high = paired_bootstrap(diffs)
    expected = 2 * 1.96 * sd / math.sqrt(n)  # 0.263
    assert high - low == pytest.approx(expected, rel=0.1)


# --- pairing ----------------------------------------------------------------------------

def _row(task, policy, run, success, gat=None, orders=2, deadlines=0, config="new",
         finished="2026-02-01T00:00:00+00:00", replans=0, actions=10):
    row = {name: None for name in NAMES}
    row.update(config_hash=config, task=task, policy=policy, run=run, seed=run, orders=orders,
               deadlines=deadlines, success=int(success), replans=replans,
               actions_executed=actions, failures=0, gat=gat if success else None, steps=10,
               failure_reason="" if success else "deadline passed", replan_causes="{}",
               finished_at=finished)
    return row


PAIR_ROWS = [
    _row("t1", "ro", 0, True, 10.0), _row("t1", "new", 0, True, 8.0),    # both: -2
    _row("t1", "ro", 1, True, 20.0), _row("t1", "new", 1, False),        # c: RO only
    _row("t2", "ro", 0, False), _row("t2", "new", 0, True, 25.0),        # b: new only
    _row("t2", "ro", 1, True, 30.0), _row("t2", "new", 1, True, 33.0),   # both: +3
    _row("t3", "ro", 0, True, 40.0), _row("t3", "new", 0, True, 40.0),   # both: 0
    _row("t3", "ro", 1, True, 50.0),                                      # no pair
    _row("t3", "rp", 1, True, 1.0),                                       # another policy
]


def test_pair_by_hand():
    p = pair(PAIR_ROWS, "new", "ro")
    assert (p.n, p.b, p.c, p.diffs) == (5, 1, 1, (-2.0, 3.0, 0.0))
    assert p.p == 1.0  # 2 * P[X <= 1; 2, 1/2] = 2 * 3/4, capped
    swapped = pair(PAIR_ROWS, "ro", "new")
    assert (swapped.n, swapped.b, swapped.c, swapped.diffs) == (5, 1, 1, (2.0, -3.0, 0.0))
    k = compare(PAIR_ROWS, "new", "ro")
    assert (k.pairs, k.b, k.c, k.both_solved, k.gat_diff) == (5, 1, 1, 3, pytest.approx(1 / 3))
    assert k.gat_diff_low < k.gat_diff < k.gat_diff_high and k.verdict == "tie"
    with pytest.raises(ValueError, match="two rows of policy 'ro'"):
        pair(PAIR_ROWS + [_row("t1", "ro", 0, True, 1.0, config="old")], "new", "ro")


def _comparison(b, c, low, high):
    return Comparison("ro", b + c, b, c, mcnemar_exact(b, c), 1, (low + high) / 2, low, high)


def test_verdict_by_coverage_then_gat():
    assert verdict(_comparison(6, 0, 1.0, 2.0)) == "better"  # p = 0.031: coverage decides
    assert verdict(_comparison(0, 6, -2.0, -1.0)) == "worse"
    assert verdict(_comparison(0, 5, 1.0, 2.0)) == "worse"   # p = 0.0625: GAT decides
    assert verdict(_comparison(1, 1, -2.0, -0.5)) == "better"
    assert verdict(_comparison(1, 1, -0.5, 0.5)) == "tie"
    assert verdict(_comparison(0, 0, math.nan, math.nan)) == "tie"
    assert reference(["rp", "ro"]) == "ro" and reference(["rp", "learned"]) == "rp"


# --- Table 4a's paired columns ----------------------------------------------------------

# df2 (task a, 2 orders): RO solves 6 of 6 runs at GAT 100, RP none: b=0, c=6, p = 2/64.
# df3 (task b, 3 orders): both solve 3 of 3, RP's GAT 104, 105, 106 against RO's 100.
TABLE_ROWS = ([_row("a", "ro", r, True, 100.0) for r in range(6)] +
              [_row("a", "rp", r, False) for r in range(6)] +
              [_row("b", "ro", r, True, 100.0, orders=3) for r in range(3)] +
              [_row("b", "rp", r, True, 104.0 + r, orders=3) for r in range(3)])


def test_table_csv_and_markdown_have_the_paired_columns(tmp_path):
    path = tmp_path / "results.sqlite"
    with ResultsStore(path) as store:
        for row in TABLE_ROWS:
            assert store.add(row)
        rows = store.rows()
    write_tables(rows, tmp_path, ["rp", "ro"])  # RO is the reference wherever it is listed
    with open(tmp_path / "table4a.csv") as f:
        got = {(r["group"], r["policy"]): r for r in csv.DictReader(f)}
    assert set(got) == {(g, p) for g in ("df2", "df3", "all") for p in ("ro", "rp")}
    assert all(got[g, "ro"]["vs"] == "" for g in ("df2", "df3", "all"))  # the reference
    want = {  # vs, pairs, b, c, McNemar p, both solved, GAT diff, its interval, verdict
        "df2": ("ro", "6", "0", "6", "0.03125", "0", "nan", "nan", "nan", "worse"),
        "df3": ("ro", "3", "0", "0", "1", "3", "5.0000", "4.0000", "6.0000", "worse"),
        "all": ("ro", "9", "0", "6", "0.03125", "3", "5.0000", "4.0000", "6.0000", "worse"),
    }
    for group, values in want.items():
        r = got[group, "rp"]
        assert tuple(r[k] for k in ("vs", "pairs", "b", "c", "mcnemar_p", "both_solved",
                                    "gat_diff", "gat_diff_low", "gat_diff_high",
                                    "verdict")) == values, group
    # the existing columns are kept: RP solved 3 of the 9 runs; Wilson 3/9 = [0.1206, 0.6458]
    assert (got["all", "rp"]["runs"], got["all", "rp"]["successes"]) == ("9", "3")
    assert (got["all", "rp"]["coverage_lo"], got["all", "rp"]["coverage_hi"]) == ("0.1206",
                                                                                  "0.6458")
    assert got["df3", "rp"]["paper_coverage"] == "0.97" and got["all", "rp"]["paper_coverage"] == ""

    text = (tmp_path / "table4a.md").read_text()
    # Wilson 0/6: high = z^2 / (6 + z^2) = 0.390; 3/3: low = 3 / (3 + z^2) = 0.438
    assert ("| Deadline-free, 2 orders | RP | 0% [0%, 39%] | 6 | 0 / 6 | 0.031 | - | worse |"
            in text)
    assert ("| Deadline-free, 3 orders | RP | 100% [44%, 100%] | 3 | 0 / 0 | 1.000 | "
            "+5.0 [+4.0, +6.0] | worse |" in text)
    assert "| All tasks | RP | 33% [12%, 65%] | 9 | 0 / 6 | 0.031 | +5.0 [+4.0, +6.0] | worse |" \
        in text
    assert "| All tasks | RO | 9 | 100% (-) |" in text  # Table 4a's own layout, an overall row
    assert TIE_NOTE in text and "McNemar p >= 0.05" in TIE_NOTE


def test_without_ro_the_first_policy_is_the_reference():
    rows = [{**r, "policy": {"ro": "b", "rp": "a"}[r["policy"]]} for r in TABLE_ROWS]
    cells = build_cells(rows, ["b", "a"])
    assert [c.comparison.baseline if c.comparison else None for c in cells] == \
        [None, "b", None, "b"]
    assert "Won / lost vs B" in markdown(cells)


# --- the leaderboard --------------------------------------------------------------------

def _tiers(tmp_path):
    paper = tmp_path / "paper.sqlite"
    with ResultsStore(paper) as store:
        for row in TABLE_ROWS:
            store.add(row)
        for row in TABLE_ROWS:  # "learned": RO's successes, 1 time unit sooner everywhere
            if row["policy"] == "ro":
                store.add({**row, "policy": "learned", "gat": row["gat"] - 1.0})
    hard = tmp_path / "hard"
    with ResultsStore(hard / "results.sqlite") as store:
        # the newest configuration: RO solves 2 of 4, RP 4 of 4 (b=2, c=0: p = 0.5); GAT
        # differences -1 and +1 on the pairs both solved: interval [-1, 1] holds 0, a tie
        for r, (ok, gat) in enumerate([(1, 50.0), (1, 60.0), (0, None), (0, None)]):
            store.add(_row("h", "ro", r, ok, gat, orders=3, deadlines=1))
        for r, gat in enumerate([49.0, 61.0, 70.0, 70.0]):
            store.add(_row("h", "rp", r, True, gat, orders=3, deadlines=1))
        # an older configuration with a greater hash: left out (its last episode is older)
        store.add(_row("h", "ro", 0, False, config="zzz", finished="2026-01-01T00:00:00+00:00"))
    return paper, hard


def test_newest_configuration_is_by_time_not_by_hash(tmp_path):
    _, hard = _tiers(tmp_path)
    config, rows = newest_rows(hard)
    assert config == "new" and len(rows) == 8


def test_leaderboard_page_for_two_tiers(tmp_path):
    paper, hard = _tiers(tmp_path)
    out = tmp_path / "docs" / "leaderboard.md"
    boards = leaderboard([f"paper={paper}", ("hard", hard)], out)
    assert [[e.policy for e in b.entries] for b in boards] == [["learned", "ro", "rp"],
                                                               ["rp", "ro"]]
    text = out.read_text()
    assert text.startswith("# Leaderboard\n\nGenerated with `planexec leaderboard paper=")
    assert text.index("## paper") < text.index("## hard")
    # Wilson 9/9: low = 9 / (9 + z^2) = 0.701; learned's differences are all -1
    assert ("| learned (ours) | 9 | 100% [70%, 100%] | 1.000 | 0.0 | 10.0 | 99.0 | "
            "-1.0 [-1.0, -1.0] | better |") in text
    assert "| RO | 9 | 100% [70%, 100%] | - | 0.0 | 10.0 | 100.0 | - | reference |" in text
    assert ("| RP | 9 | 33% [12%, 65%] | 0.031 | 0.0 | 10.0 | 105.0 | +5.0 [+4.0, +6.0] | "
            "worse |") in text
    # hard: RP first by coverage; Wilson 4/4 low = 4 / (4 + z^2) = 0.510, 2/4 = [0.150, 0.850]
    assert ("| RP | 4 | 100% [51%, 100%] | 0.500 | 0.0 | 10.0 | 62.5 | +0.0 [-1.0, +1.0] | "
            "tie |") in text
    assert "| RO | 4 | 50% [15%, 85%] | - | 0.0 | 10.0 | 55.0 | - | reference |" in text
    assert "configuration `new`, 8 episodes" in text and "zzz" not in text


def test_leaderboard_sorts_ties_on_coverage_by_gat():
    rows = [_row("a", "x", 0, True, 5.0), _row("a", "ro", 0, True, 7.0),
            _row("a", "y", 0, False)]
    assert [e.policy for e in board("t", rows).entries] == ["x", "ro", "y"]


def test_leaderboard_rejects_bad_tiers(tmp_path):
    paper, _ = _tiers(tmp_path)
    with pytest.raises(ValueError, match="'paper' is not TIER=RESULTS"):
        parse_tier("paper")
    with pytest.raises(ValueError, match="'=x.sqlite' is not TIER=RESULTS"):
        parse_tier("=x.sqlite")
    with pytest.raises(ValueError, match="tier 'paper' given twice"):
        leaderboard([f"paper={paper}", f"paper={paper}"], tmp_path / "x.md")
    with pytest.raises(ValueError, match="nope.sqlite: no such results file"):
        leaderboard([f"paper={paper}", f"hard={tmp_path / 'nope.sqlite'}"], tmp_path / "x.md")
    assert not (tmp_path / "x.md").exists()  # nothing written on bad input


def test_cli_leaderboard_writes_the_page_and_names_bad_arguments(tmp_path, capsys):
    paper, hard = _tiers(tmp_path)
    out = tmp_path / "page.md"
    assert main(["leaderboard", f"paper={paper}", f"hard={hard}", "--out", str(out)]) == 0
    assert "| RP | 4 | 100% [51%, 100%] |" in out.read_text()
    assert f"leaderboard: {out}" in capsys.readouterr().out

    with pytest.raises(SystemExit) as e:
        main(["leaderboard", f"paper={paper}", "hard", "--out", str(out)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument TIER=RESULTS" in err and "got 'hard'" in err and "Traceback" not in err

    missing = tmp_path / "missing.sqlite"
    assert main(["leaderboard", f"hard={missing}", "--out", str(out)]) == 2
    assert f"planexec: error: {missing}: no such results file" in capsys.readouterr().err


def test_the_papers_claims_are_checked_against_the_numbers():
    from training.tables import build_cells, claims

    def row(task, policy, run, success, replans, actions, deadlines=0, orders=2):
        return {"task": task, "policy": policy, "run": run, "success": success,
                "replans": replans, "actions_executed": actions, "gat": 50.0 + replans,
                "orders": orders, "deadlines": deadlines, "replan_causes": "{}"}

    rows = []
    for run in range(10):
        # df2: RO replans less and executes fewer actions; dl: RP covers 10/10, RO 2/10
        rows.append(row("a", "ro", run, 1, 0, 10))
        rows.append(row("a", "rp", run, 1, 2, 12))
        rows.append(row("d", "ro", run, int(run < 2), 1, 14, deadlines=1, orders=3))
        rows.append(row("d", "rp", run, 1, 3, 13, deadlines=1, orders=3))
    found = dict(claims(build_cells(rows, ["ro", "rp"])))
    assert found["fewer replans with RO than RP"].startswith("holds (")
    # in dl RO executes 14 actions against RP's 13: the claim holds in one group of two
    assert found["fewer actions executed with RO than RP"].startswith("holds in 1 of 2")
    # 8 discordant pairs, all for RP: p = 2 / 2**8
    assert found["RP's coverage higher than RO's with deadlines"] == \
        "holds (RP 100% vs RO 20%, McNemar p = 0.008)"
