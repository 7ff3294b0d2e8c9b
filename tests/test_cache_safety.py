"""The on-disk caches hold data, never code: a planted or broken file is ignored with a
warning and recompiled, and a cached task decodes to exactly the task that was compiled."""

import dataclasses
import hashlib
import json
import math
import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE, SUITE_DIR
from planexec_env.planning import cache as plan_cache
from planexec_env.planning import PlanCache, PlannerResult, PlanStatus, PlanStep
from planexec_env.planning import TimeTriggeredPlan
from planexec_env.task import compile_files, load_task, loader, store
from planexec_env.task.model import Task, TimedLiteral

DATA = Path(__file__).parent / "data"
ROUND_TRIP = [
    (DOMAIN_FILE, RUNNING_EXAMPLE),
    (DOMAIN_FILE, SUITE_DIR / "delivery_00.pddl"),
    (DOMAIN_FILE, SUITE_DIR / "delivery_07.pddl"),  # the largest suite task
    (DOMAIN_FILE, SUITE_DIR / "delivery_deadline_00.pddl"),  # timed initial literals
    (DATA / "zeno_domain.pddl", DATA / "zeno_problem.pddl"),
]


@pytest.fixture(autouse=True)
def fresh_cache(tmp_path, monkeypatch):
    """Each test has its own cache folder. The task loader keeps no cache in memory; the plan
    cache's process-wide instance is dropped so that it is rebuilt under the new folder."""
    monkeypatch.setenv("PLANEXEC_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(plan_cache, "_DEFAULT", None)
    return tmp_path / "cache"


def assert_same(a, b, where="task"):
    """``a`` and ``b`` hold the same data: same types, tuples as tuples, arrays with the same
    dtype, shape and values, NaN where NaN is."""
    assert type(a) is type(b), f"{where}: {type(a).__name__} != {type(b).__name__}"
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):  # init=False fields too: bitsets, content_hash
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert (a.dtype, a.shape) == (b.dtype, b.shape), where
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), where
    else:
        assert a == b, where


def assert_same_task(decoded: Task, compiled: Task):
    assert_same(decoded, compiled)
    rebuilt = Task(**{f.name: getattr(decoded, f.name) for f in dataclasses.fields(Task)
                      if f.init})
    assert rebuilt.content_hash == compiled.content_hash  # the hash of the decoded data
    for name in ("prop_index", "fluent_index", "action_index", "goal_pos_bits",
                 "goal_neg_bits"):
        assert getattr(decoded, name) == getattr(compiled, name), name
    assert_same(decoded.snap_actions, compiled.snap_actions, "snap_actions")
    state = compiled.init_bits()
    assert [s.applicable(state, decoded.init_values) for s in decoded.snap_actions] == \
        [s.applicable(state, compiled.init_values) for s in compiled.snap_actions]


def task_files(folder: Path):
    return sorted((folder / "tasks").glob("*"))


def no_compile(*args, **kwargs):
    raise AssertionError("compiled again despite the cache")


@pytest.mark.parametrize("domain, problem", ROUND_TRIP, ids=lambda p: Path(p).stem)
def test_cached_task_equals_compiled(domain, problem, fresh_cache, monkeypatch):
    compiled = compile_files(domain, problem)
    load_task(domain, problem)
    (path,) = task_files(fresh_cache)
    assert path.suffix == ".json"
    monkeypatch.setattr(loader, "compile_files", no_compile)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cached = load_task(domain, problem)
    assert_same_task(cached, compiled)
    assert cached.init_values.flags.writeable and cached.init_props.flags.writeable


def test_non_finite_floats_round_trip(example_task):
    odd = dataclasses.replace(
        example_task, init_values=np.array([math.nan, -math.inf]),
        static_values=(math.inf, -math.inf, math.nan) + example_task.static_values[3:],
        tils=example_task.tils + (TimedLiteral(math.inf, 0, True),),
        metric=("minimize", ("+", ("c", math.inf), ("f", 0))))
    data = store.encode_task(odd)
    json.loads(data, parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    assert_same_task(store.decode_task(data), odd)


@pytest.mark.parametrize("value", [[1, 2], np.float64(1.0), np.array([object()]), {1, 2},
                                   np.arange(3, dtype=np.int16)],
                         ids=["list", "np.float64", "object array", "set", "int16 array"])
def test_encoder_refuses_what_the_decoder_would_not_build(example_task, value):
    with pytest.raises(TypeError, match="cannot store"):
        store.encode_task(dataclasses.replace(example_task, metric=value))


class _Marker:
    """Unpickling this creates the file ``path``: what a planted cache file could do."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _planted_pickle(marker: Path) -> bytes:
    return pickle.dumps(_Marker(marker))


PLANTED = {
    "pickle": lambda valid, marker: _planted_pickle(marker),
    "unknown class": lambda valid, marker: valid.replace(
        b'"$obj":["NumericEffect"', b'"$obj":["subprocess.Popen"', 1),
    "unknown tag": lambda valid, marker: valid.replace(
        b'{"$index":[]}', b'{"$reduce":["os.system",["touch ' + str(marker).encode() + b'"]]}',
        1),
    "object array": lambda valid, marker: valid.replace(
        b'"$ndarray":["|b1"', b'"$ndarray":["|O"', 1),
    "wrong version": lambda valid, marker: valid.replace(
        b'"version":%d' % store.FORMAT_VERSION, b'"version":%d' % (store.FORMAT_VERSION + 1)),
    "changed schema": lambda valid, marker: valid.replace(b'"pre_pos"', b'"pre_pos2"', 1),
    "truncated": lambda valid, marker: valid[: len(valid) // 2],
    "empty": lambda valid, marker: b"",
    "not utf-8": lambda valid, marker: b"\xff\xfe\x00garbage" * 10,
    "NaN literal": lambda valid, marker: valid.replace(b"1000.0", b"NaN", 1),
    "extra field": lambda valid, marker: valid.replace(
        b'"$obj":["NumericEffect",[', b'"$obj":["NumericEffect",[{"$index":[]},', 1),
    "wrong field type": lambda valid, marker: valid.replace(b'{"$index":[]}', b'"oops"', 1),
    "deep nesting": lambda valid, marker: b"[" * 100_000 + b"]" * 100_000,
}


@pytest.mark.parametrize("kind", sorted(PLANTED))
def test_planted_or_broken_file_is_ignored_and_recompiled(kind, fresh_cache, tmp_path,
                                                          monkeypatch):
    compiled = compile_files(DOMAIN_FILE, RUNNING_EXAMPLE)
    load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    (path,) = task_files(fresh_cache)
    valid = path.read_bytes()
    marker = tmp_path / "marker"
    planted = PLANTED[kind](valid, marker)
    assert planted != valid
    path.write_bytes(planted)
    compiles = []
    real_compile = loader.compile_files
    monkeypatch.setattr(loader, "compile_files",
                        lambda *a, **k: compiles.append(a) or real_compile(*a, **k))

    with pytest.warns(UserWarning, match=f"ignoring the cached task .*{path.name}"):
        task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    assert not marker.exists()
    assert len(compiles) == 1
    assert_same_task(task, compiled)
    assert path.read_bytes() == valid  # rewritten
    assert task_files(fresh_cache) == [path]  # no temporary file left behind


def test_the_planted_pickle_would_run_code(tmp_path):
    """The payload of the test above does act when unpickled: the test is not vacuous."""
    marker = tmp_path / "ran"
    pickle.loads(_planted_pickle(marker)).close()
    assert marker.exists()


def test_old_pickle_cache_files_are_never_read(fresh_cache, tmp_path):
    domain_text, problem_text = DOMAIN_FILE.read_text(), RUNNING_EXAMPLE.read_text()
    old_key = hashlib.sha256(b"".join(
        part.encode() + b"\0" for part in ("2", domain_text, problem_text, ""))).hexdigest()
    marker = tmp_path / "marker"
    (fresh_cache / "tasks").mkdir(parents=True)
    (fresh_cache / "tasks" / f"{old_key}.pkl").write_bytes(_planted_pickle(marker))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        task = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    assert not marker.exists()
    assert task.content_hash == compile_files(DOMAIN_FILE, RUNNING_EXAMPLE).content_hash
    for module in (loader, store):
        source = Path(module.__file__).read_text()
        assert "import pickle" not in source and "np.load" not in source


# --- the plan cache ------------------------------------------------------------------------

def _result() -> PlannerResult:
    plan = TimeTriggeredPlan((PlanStep(0.0, "goto_waypoint", ("r0", "wp1", "m0"), 14.0),
                              PlanStep(14.0, "localise", ("r0", "m0"), 1.0)))
    return PlannerResult(PlanStatus.SOLVED, plan, "kairos", 0.5, settings={"epsilon": 0.001})


def test_plan_cache_round_trip(tmp_path):
    PlanCache(tmp_path).put("k", _result())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hit = PlanCache(tmp_path).get("k")
    assert hit.cached and hit.plan == _result().plan and hit.status is PlanStatus.SOLVED
    assert PlanCache(tmp_path).get("missing") is None


def _entry(**changes) -> bytes:
    data = _result().to_json()
    data.update(changes)
    return json.dumps(data).encode()


PLANTED_ENTRIES = {
    "pickle": lambda marker: _planted_pickle(marker),
    "truncated": lambda marker: _entry()[:40],
    "not an object": lambda marker: b"[1, 2, 3]",
    "unknown status": lambda marker: _entry(status="os.system"),
    "solved without a plan": lambda marker: _entry(plan=None),
    "timeout": lambda marker: _entry(status="timeout", plan=None),
    "bad step": lambda marker: _entry(plan=[[0.0, "goto", ["r0", 3], 1.0]]),
    "NaN start": lambda marker: _entry(plan=[[math.nan, "goto", ["r0"], 1.0]]),
    "deep nesting": lambda marker: b"[" * 100_000 + b"]" * 100_000,
}


@pytest.mark.parametrize("kind", sorted(PLANTED_ENTRIES))
def test_plan_cache_ignores_a_malformed_entry(kind, tmp_path):
    marker = tmp_path / "marker"
    folder = tmp_path / "plans"
    folder.mkdir()
    (folder / "k.json").write_bytes(PLANTED_ENTRIES[kind](marker))
    cache = PlanCache(folder)
    with pytest.warns(UserWarning, match="ignoring the plan cache entry .*k.json"):
        assert cache.get("k") is None
    assert not marker.exists()
    cache.put("k", _result())  # the planner's new answer replaces it
    assert PlanCache(folder).get("k").plan == _result().plan


def test_a_process_decodes_a_cached_task_once_until_its_file_changes(tmp_path, monkeypatch):
    from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE
    from planexec_env.task import load_task, loader

    monkeypatch.setenv("PLANEXEC_CACHE_DIR", str(tmp_path))
    first = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    reads = []
    real_read = loader.read_task
    monkeypatch.setattr(loader, "read_task", lambda p: reads.append(p) or real_read(p))
    assert load_task(DOMAIN_FILE, RUNNING_EXAMPLE) is first and not reads
    (cached,) = (tmp_path / "tasks").glob("*.json")
    cached.write_text(cached.read_text() + " ")  # another file now: read (and checked) again
    again = load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
    assert reads and again is not first and again.content_hash == first.content_hash
