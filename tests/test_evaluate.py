"""The evaluation runner (SQLite rows, resume after SIGKILL) and Table 4a's construction."""

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from training.evaluate import EvalConfig, causes_text, episode_seed, run_sweep
from training.results import NAMES, TIMING, ResultsStore
from training.tables import PAPER, build_cells, markdown, wilson, write_tables

TASKS = ("delivery_00", "delivery_01", "delivery_deadline_00")


def comparable(rows):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def test_sweep_writes_a_row_per_episode_and_skips_them_on_rerun(tmp_path):
    config = EvalConfig(tasks=TASKS[:2], runs=2, policies=("ro", "rp"))
    path = tmp_path / "results.sqlite"
    first = run_sweep(config, path, progress=False)
    assert (first.total, first.already_done, first.ran, first.errors) == (8, 0, 8, [])
    with ResultsStore(path) as store:
        rows = store.rows()
    assert len(rows) == 8
    assert {(r["task"], r["policy"], r["run"]) for r in rows} == {
        (t, p, r) for t in TASKS[:2] for p in ("ro", "rp") for r in range(2)}
    for r in rows:
        assert r["seed"] == episode_seed(0, r["task"], r["run"])  # same seed for both policies
        assert r["success"] in (0, 1) and r["actions_executed"] > 0
        assert (r["gat"] is not None) == bool(r["success"])
        assert r["success"] or r["failure_reason"]
    again = run_sweep(config, path, progress=False)
    assert (again.already_done, again.ran) == (8, 0)
    # more runs reuse the stored ones: only the new run index is played
    more = run_sweep(EvalConfig(tasks=TASKS[:2], runs=3, policies=("ro", "rp")), path,
                     progress=False)
    assert (more.already_done, more.ran) == (8, 4)


def test_a_rows_replan_causes_are_the_infos_flat_counts_that_happened():
    info = {"replan_causes_action_failed": 2, "replan_causes_temporal_violation": 0,
            "replan_causes_precondition_false": 0, "replan_causes_no_trigger": 1,
            "replans": 3}
    assert causes_text(info) == '{"action_failed": 2, "no_trigger": 1}'
    assert causes_text(dict(info, replan_causes_action_failed=0,
                            replan_causes_no_trigger=0)) == "{}"


def test_config_hash_ignores_policies_and_runs_but_not_the_seed():
    a = EvalConfig(runs=1, policies=("ro",))
    assert a.config_hash() == EvalConfig(runs=10, policies=("ro", "rp")).config_hash()
    assert a.config_hash() != EvalConfig(seed=1).config_hash()
    assert a.config_hash() != EvalConfig(policy_options={"ro": {"max_seconds": 1.0}}
                                         ).config_hash()


def test_unknown_task_is_a_clear_error():
    with pytest.raises(ValueError, match="no task"):
        EvalConfig(tasks=("delivery_99",)).keys()


def _eval_command(out):
    return [sys.executable, "-m", "planexec_env.cli", "eval", "--tasks", ",".join(TASKS),
            "--runs", "2", "--out", str(out), "--no-progress",
            "--time-limit", "60"]  # generous: repairs must not depend on the CPU's load


def _rows(path):
    if not path.exists():
        return 0
    try:
        with sqlite3.connect(str(path), timeout=1.0) as db:
            return db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    except sqlite3.OperationalError:  # the table is not created yet
        return 0


def test_killed_sweep_resumes_with_no_lost_and_no_duplicated_rows(tmp_path):
    reference = tmp_path / "reference"
    subprocess.run(_eval_command(reference), check=True, capture_output=True, timeout=600)
    with ResultsStore(reference / "results.sqlite") as store:
        expected = store.rows()
    assert len(expected) == len(TASKS) * 2 * 2

    resumed = tmp_path / "resumed"
    path = resumed / "results.sqlite"
    proc = subprocess.Popen(_eval_command(resumed), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 300
    while _rows(path) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its planner child, mid-sweep
    proc.wait()
    at_kill = _rows(path)
    assert 0 < at_kill < len(expected), "the kill must land mid-sweep"

    subprocess.run(_eval_command(resumed), check=True, capture_output=True, timeout=600)
    with ResultsStore(path) as store:
        got = store.rows()
    assert len(got) == len(expected)
    assert comparable(got) == comparable(expected)


# --- tables -----------------------------------------------------------------------------

def _row(task, policy, run, success, replans, actions, orders=2, deadlines=0, gat=100.0):
    row = {name: None for name in NAMES}
    row.update(config_hash="x", task=task, policy=policy, run=run, seed=run, orders=orders,
               deadlines=deadlines, success=success, replans=replans,
               actions_executed=actions, failures=0, gat=gat if success else None, steps=10,
               failure_reason="" if success else "deadline passed",
               replan_causes=json.dumps({"action_failed": replans}) if replans else "{}")
    return row


FIXTURE = [
    # deadline-free, 2 orders: RO 2/2 (replans 0, 2; actions 10, 14), RP 1/2 (3; 20)
    _row("a", "ro", 0, 1, 0, 10), _row("a", "ro", 1, 1, 2, 14),
    _row("a", "rp", 0, 1, 3, 20), _row("a", "rp", 1, 0, 5, 9),
    # deadline-free, 3 orders
    _row("b", "ro", 0, 1, 1, 30, orders=3), _row("b", "rp", 0, 1, 2, 33, orders=3),
    # deadlines (3 orders, but grouped as "with deadlines")
    _row("c", "ro", 0, 0, 0, 5, orders=3, deadlines=1),
    _row("c", "rp", 0, 1, 4, 40, orders=3, deadlines=1, gat=250.0),
]


def test_table_cells_from_a_fixture_results_file(tmp_path):
    path = tmp_path / "fixture.sqlite"
    with ResultsStore(path) as store:
        for row in FIXTURE:
            assert store.add(row)
        assert not store.add(FIXTURE[0])  # a key is stored once
        rows = store.rows()
    cells = {(c.group, c.policy): c for c in build_cells(rows)}
    assert set(cells) == {("df2", "ro"), ("df2", "rp"), ("df3", "ro"), ("df3", "rp"),
                          ("dl", "ro"), ("dl", "rp")}
    ro2, rp2 = cells["df2", "ro"], cells["df2", "rp"]
    assert (ro2.coverage, ro2.replans, ro2.actions) == (1.0, 1.0, 12.0)
    assert (rp2.coverage, rp2.replans, rp2.actions) == (0.5, 3.0, 20.0)  # failed run left out
    assert dict(ro2.causes) == {"action_failed": 1.0, "precondition_false": 0.0,
                                "temporal_violation": 0.0, "no_trigger": 0.0}
    assert cells["dl", "ro"].coverage == 0.0 and math.isnan(cells["dl", "ro"].replans)
    assert cells["dl", "rp"].gat == 250.0
    assert cells["df3", "rp"].paper == PAPER["df3", "rp"] == (0.97, 2.0, 19.3)

    text = markdown(build_cells(rows, ["ro", "rp"]))
    assert "| Deadline-free, 2 orders | RP | 2 | 50% (98%) | 3.0 (1.6) | 20.0 (13.7) |" in text
    assert "| With deadlines | RO | 1 | 0% (91%) | - (0.7) | - (17.3) |" in text

    write_tables(rows, tmp_path / "out")
    lines = (tmp_path / "out" / "table4a.csv").read_text().splitlines()
    assert lines[0].startswith("group,policy,runs,successes,coverage")
    assert lines[1].startswith("df2,ro,2,2,1.0000")
    assert (tmp_path / "out" / "table4a.png").stat().st_size > 10_000


def test_wilson_interval_matches_the_textbook_value():
    lo, hi = wilson(8, 10)  # Newcombe (1998): 8/10 -> 0.490 to 0.943
    assert round(lo, 3) == 0.490 and round(hi, 3) == 0.943
    assert wilson(0, 5)[0] == 0.0 and wilson(5, 5)[1] == 1.0


def test_cli_rejects_an_unknown_policy(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "planexec_env.cli", "eval", "--policies",
                           "ro,zz", "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "unknown policy 'zz'" in proc.stderr and "Traceback" not in proc.stderr


def test_cli_table_rebuilds_from_a_results_file(tmp_path):
    with ResultsStore(tmp_path / "results.sqlite") as store:
        for row in FIXTURE:
            store.add(row)
    proc = subprocess.run([sys.executable, "-m", "planexec_env.cli", "table", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "Deadline-free, 2 orders" in proc.stdout and "98%)" in proc.stdout
    assert (tmp_path / "table4a.md").exists()


def test_ray_backend_gives_the_rows_of_the_local_backend(tmp_path):
    ray = pytest.importorskip("ray")
    config = EvalConfig(tasks=TASKS[:1], runs=2, policies=("ro", "rp"))
    run_sweep(config, tmp_path / "local.sqlite", progress=False)
    try:
        summary = run_sweep(config, tmp_path / "ray.sqlite", backend="ray", workers=2,
                            progress=False)
    finally:
        ray.shutdown()
    assert (summary.ran, summary.errors) == (4, [])
    with ResultsStore(tmp_path / "local.sqlite") as a, ResultsStore(tmp_path / "ray.sqlite") as b:
        assert comparable(a.rows()) == comparable(b.rows())


def test_a_model_layout_holds_tasks_of_no_more_of_anything_and_the_same_schemas():
    from training.evaluate import holds

    model = {"max_nodes": 74, "max_props": 115, "max_fluents": 3, "max_deadlines": 3,
             "robots": 3, "max_edges": 216, "schemas": ["a", "b"], "repair_when": "needed"}
    paper = dict(model, max_nodes=66, max_props=100, max_edges=120)
    paper.pop("repair_when")
    assert holds(model, paper)
    assert holds(model, dict(paper, max_nodes=74))  # equal is enough
    assert not holds(model, dict(paper, max_nodes=75))
    assert not holds(model, dict(paper, robots=6))
    assert not holds(model, dict(paper, schemas=["a", "c"]))
    assert not holds({"schemas": ["a", "b"]}, paper)  # no layout recorded: resize


@pytest.mark.parametrize("suite, layout", [("paper", 74), ("hard", None)])
def test_the_shipped_model_acts_in_eval_on_both_tiers(suite, layout):
    """The paper tier fits the shipped model's own layout (74 node slots: it runs as trained);
    the hard tier's 4-6 robot plans do not, so it runs on the suite's layout with its weights
    resized, and plays an episode to its end."""
    from training.evaluate import EpisodeRunner, _dispatch_env

    runner = EpisodeRunner(EvalConfig(suite=suite, policies=("learned",), runs=1))
    _, env = runner.policy("learned")
    nodes = _dispatch_env(env).layout_kwargs()["max_nodes"]
    assert nodes == layout if layout else nodes > 74
    task = runner.config.keys()[0][0]
    row = runner.run((task, "learned", 0))
    assert row["steps"] > 0 and (row["success"] or row["failure_reason"])
