"""Evaluation sweeps: every (task, policy, run) episode of a suite, into a results file.

    sweep = EvalConfig(policies=("ro", "rp"), runs=3)
    summary = run_sweep(sweep, "results/paper.sqlite", workers=2)

Each episode resets the Robot Delivery env on one suite task with a seed that depends on
(config seed, task, run) only, so both policies meet the same initial draw, and a re-run of
a key reproduces it. Rows go to :class:`~training.results.ResultsStore` as episodes end;
a sweep restarted with the same configuration skips the keys already stored. The
configuration hash covers the settings, the stochastic model and a digest of the code
(:func:`code_sha`), and leaves out the policy list, the number of runs and the worker count,
so a later ``--full`` sweep or another policy adds rows beside the old ones instead of
redoing them, while rows of other code never mix into a table.

Backends: ``local`` (this process with ``workers=1``, else a pool of spawned processes) and
``ray`` (one actor per worker on the cluster ``ray.init(address=...)`` connects to; a local
Ray when no address is given).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import math
import multiprocessing
import platform
import sys
import time
import warnings
import zlib
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy
from tqdm import tqdm

import baselines
from planexec_env.domains.delivery import DOMAIN_FILE, resolve_stochastic
from planexec_env.domains.delivery.suite import load_suite
from planexec_env.envs import make_delivery_env
from planexec_env.envs.delivery import REFERENCE, planner_of
from planexec_env.envs.dispatch import REPLAN_CAUSE_KEYS, REPLAN_CAUSES
from planexec_env.errors import StochasticModelError
from planexec_env.planning import PLANNERS, plan_task
from planexec_env.sim import StochasticModel
from planexec_env.task import sexpr
from policies import SHIPPED
from policies import load as load_policy
from policies.learned import model_file

from .results import ResultsStore
from .tables import terminal, write_tables

EpisodeKey = Tuple[str, str, int]  # (task, policy, run)


@dataclass(frozen=True)
class EvalConfig:
    """What a sweep runs. ``policy_options`` maps a policy name to its keyword arguments
    (for example ``{"ro": {"max_seconds": 2.0}}``); ``tasks`` restricts the suite to those
    names (None: all of it)."""

    suite: str = "paper"        # "paper", "hard" or a folder of problem files
    split: Optional[str] = None  # the hard tier's "test" (None: the default) or "train"
    policies: Tuple[str, ...] = ("ro", "rp")
    runs: int = 10
    seed: int = 0
    tasks: Optional[Tuple[str, ...]] = None
    stochastic: str = "default"
    planner: str = "portfolio"  # the repair planner; the initial plan: initial_planner
    initial_planner: str = "reference"  # a shipped suite's reference plans, else "best"
    plan_time_limit: float = 30.0  # the planners' wall-clock safety net (see DispatchEnv)
    max_steps: int = 2000
    time_limit: float = 5000.0
    policy_options: Dict[str, Dict[str, object]] = field(default_factory=dict)

    def hashed_part(self) -> Dict[str, object]:
        """Everything that changes an episode's outcome (not: policies, runs)."""
        part = asdict(self)
        part.pop("policies")
        part.pop("runs")
        part["tasks"] = list(self.tasks) if self.tasks else None
        part["stochastic_sha"] = _file_sha(self._stochastic_path())
        part["suite_sha"] = suite_sha(self.entries())
        part["planexec"] = planexec_version()
        part["code_sha"] = code_sha()
        return part

    def config_hash(self) -> str:
        text = json.dumps(self.hashed_part(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def _stochastic_path(self) -> Optional[Path]:
        path = resolve_stochastic(self.stochastic, self.suite)
        return Path(path) if path else None

    def entries(self):
        entries = load_suite(self.suite, self.split)
        if self.tasks:
            known = {e.name for e in entries}
            unknown = [t for t in self.tasks if t not in known]
            if unknown:
                raise ValueError(f"suite {self.suite!r} has no task(s) {', '.join(unknown)}")
            entries = [e for e in entries if e.name in set(self.tasks)]
        return entries

    def keys(self) -> List[EpisodeKey]:
        """Every episode, run-major so that a partial sweep covers all tasks evenly."""
        names = [e.name for e in self.entries()]
        return [(task, policy, run) for run in range(self.runs) for task in names
                for policy in self.policies]


def _file_sha(path: Optional[Path]) -> Optional[str]:
    if path is None:
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def suite_sha(entries) -> str:
    """A digest of a suite's files (problems, domains, reference plans): a folder's tasks
    edited between two sweeps never mix into one table."""
    digest = hashlib.sha256()
    for e in entries:
        for path in (e.domain_file, e.problem_file, e.plan_file):
            if path:
                digest.update(Path(path).read_bytes())
    return digest.hexdigest()[:16]


SOURCES = (".py", ".pddl", ".plan", ".toml", ".json", ".zip")  # what code_sha digests


def code_sha() -> str:
    """A digest of the packages' sources and data (code, domains, stochastic models, suite,
    shipped weights): results of other code never mix into a table."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for package in ("planexec_env", "baselines", "policies", "training"):
        for path in sorted((root / package).rglob("*")):
            if path.suffix in SOURCES and path.is_file():
                digest.update(str(path.relative_to(root)).encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def planexec_version() -> str:
    try:
        return importlib.metadata.version("planexec")
    except Exception:  # running from a checkout that is not installed
        return "unknown"


def versions() -> str:
    return json.dumps({"planexec": planexec_version(), "python": platform.python_version(),
                       "numpy": numpy.__version__}, sort_keys=True)


def episode_seed(seed: int, task: str, run: int) -> int:
    """The env seed of an episode: the same for every policy (common random numbers)."""
    return zlib.crc32(f"{seed}:{task}:{run}".encode()) & 0x7FFFFFFF


LEARNED = "learned:"


def is_learned(name: str) -> bool:
    """Whether ``name`` is a learned policy: ``learned`` (the shipped pretrained model,
    ``policies.PRETRAINED``), ``learned_single`` (its single-agent version) or
    ``learned:PATH``."""
    return name in SHIPPED or name.startswith(LEARNED)


def learned_path(name: str) -> str:
    """The run folder or model file of a learned policy's name."""
    if name in SHIPPED:
        return str(SHIPPED[name])
    return name[len(LEARNED):]


def make_policy(name: str, env, options: Optional[Dict[str, object]] = None):
    """A policy by its name in the sweep: a baseline of :mod:`baselines`, ``learned`` (the
    shipped pretrained model) or ``learned:PATH`` (a run folder or model file saved by
    ``planexec train``)."""
    if is_learned(name):
        return _learned(name).bind(env)
    return baselines.make(name, env, **(options or {}))


_LOADED: Dict[str, object] = {}


def _learned(name: str):
    if name not in _LOADED:
        _LOADED[name] = load_policy(learned_path(name))
    return _LOADED[name]


def holds(layout: Dict[str, object], needed: Dict[str, object]) -> bool:
    """Whether a model's ``layout`` (its ``env_kwargs``) holds the tasks an env of layout
    ``needed`` (``layout_kwargs()``) was sized for: as many node slots, propositions,
    fluents, deadlines, robots and edge rows or more, and the same action schemas. A model
    runs in its own layout when it holds them (as it was trained), else in ``needed`` with
    its weights resized (``LearnedPolicy.fit``: a plan-graph model's weights do not depend on
    the layout)."""
    sizes = ("max_nodes", "max_props", "max_fluents", "max_deadlines", "robots", "max_edges")
    if any(k not in layout for k in sizes) or \
            list(layout.get("schemas", ())) != list(needed["schemas"]):
        return False
    return all(int(layout[k]) >= int(needed[k]) for k in sizes)  # type: ignore[call-overload]


def _dispatch_env(env):
    """The DispatchEnv of a Delivery env or of a DispatchParallelEnv."""
    env = getattr(env, "unwrapped", env)
    return getattr(env, "dispatch_env", env)


def check_policy_name(name: str) -> None:
    """Raises ValueError for a name :func:`make_policy` cannot build."""
    if is_learned(name):
        model = model_file(learned_path(name))
        if not model.exists():
            raise ValueError(f"policy {name!r}: {model}: no such model file")
    elif name not in baselines.BASELINES:
        raise ValueError(f"unknown policy {name!r}; choose from "
                         f"{', '.join(sorted(baselines.BASELINES))}, {', '.join(SHIPPED)} or "
                         f"learned:PATH")


@dataclass
class Episode:
    """What :func:`play_episode` saw: the last info (the team's, for a parallel env), and
    what the env says beside it (``info`` holds numbers only)."""

    steps: int
    policy_seconds: float
    info: dict
    truncated: bool
    invalid: int  # steps (agent steps, in a parallel env) whose action the mask did not allow
    planner_seconds: float = 0.0  # the repairer's wall-clock time (env.timings())
    failure_reason: Optional[str] = None  # the env's failure_reason at the episode's end


def play_episode(policy, env, task: str, seed: int) -> Episode:
    """One episode of ``policy`` on ``task``: a DispatchEnv policy (``act``), or a shared
    multi-agent model on a DispatchParallelEnv (``multi_agent`` and ``act_parallel``)."""
    steps, thinking, invalid = 0, 0.0, 0
    policy.reset()
    if getattr(policy, "multi_agent", False):
        observations, infos = env.reset(seed=seed, options={"task": task})
        info, truncs = next(iter(infos.values())), {}
        while env.agents:
            t0 = time.perf_counter()
            actions = policy.act_parallel(observations)
            thinking += time.perf_counter() - t0
            observations, _, _, truncs, infos = env.step(actions)
            info = next(iter(infos.values()))
            invalid += sum(bool(i.get("invalid_action")) for i in infos.values())
            steps += 1
        return Episode(steps, thinking, info, bool(truncs and all(truncs.values())), invalid,
                       env.unwrapped.timings()["repair_time"], env.unwrapped.failure_reason)
    obs, info = env.reset(seed=seed, options={"task": task})
    while True:
        t0 = time.perf_counter()
        action = policy.act(obs, info)
        thinking += time.perf_counter() - t0
        obs, _, terminated, truncated, info = env.step(action)
        invalid += bool(info["invalid_action"])
        steps += 1
        if terminated or truncated:
            return Episode(steps, thinking, info, truncated, invalid,
                           env.unwrapped.timings()["repair_time"], env.unwrapped.failure_reason)


def causes_text(info: dict) -> str:
    """A row's ``replan_causes``: JSON of the causes that happened, from the info's flat
    ``replan_causes_<cause>`` keys (all four, zeros included; rows keep the ones with a
    count), e.g. ``{"action_failed": 2}``."""
    counts = {cause: int(info[key])
              for cause, key in zip(REPLAN_CAUSES, REPLAN_CAUSE_KEYS)}
    return json.dumps({k: v for k, v in counts.items() if v}, sort_keys=True)


class EpisodeRunner:
    """Runs episodes of one configuration; one per worker process (the env is reused)."""

    def __init__(self, config: EvalConfig):
        self.config = config
        self.config_hash = config.config_hash()
        self.entries = {e.name: e for e in config.entries()}
        self._envs: Dict[str, object] = {}
        self._policies: Dict[str, Tuple[object, object]] = {}
        self._versions = versions()

    def _env_for(self, name: str):
        """The env a baseline runs in: its repairer and env settings (baselines.spec)."""
        if is_learned(name):  # the layout and settings the model was trained with
            spec = baselines.BaselineSpec(name, None, env_kwargs=_learned(name).env_kwargs)
        else:
            spec = baselines.spec(name)
        parallel = is_learned(name) and _learned(name).multi_agent
        key = json.dumps([spec.repairer.__qualname__ if spec.repairer else None,
                          spec.env_kwargs, parallel], sort_keys=True, default=str)
        if key not in self._envs:
            c = self.config
            kwargs = dict(stochastic=c.stochastic, planner=c.planner,
                          initial_planner=c.initial_planner,
                          plan_time_limit=c.plan_time_limit, max_steps=c.max_steps,
                          time_limit=c.time_limit)
            if not is_learned(name):  # a model's settings come with its make_env
                kwargs.update(spec.env_kwargs)
            if spec.repairer is not None:
                kwargs["repairer"] = spec.repairer(planner=c.planner,
                                                   time_limit=c.plan_time_limit)
            # only the tasks of the sweep are compiled and planned
            if is_learned(name):  # its kind of env: parallel for a multi-agent model
                model = _learned(name)
                env = model.make_env(suite=c.suite, task=c.tasks or None, split=c.split,
                                     layout=False, **kwargs)
                if holds(model.env_kwargs, _dispatch_env(env).layout_kwargs()):
                    env = model.make_env(suite=c.suite, task=c.tasks or None, split=c.split,
                                         **kwargs)
                self._envs[key] = env
            else:
                self._envs[key] = make_delivery_env(c.suite, task=c.tasks or None,
                                                    split=c.split, **kwargs)
        return self._envs[key]

    def policy(self, name: str):
        """(policy, env) for a policy name; a multi-agent model gets the parallel env."""
        if name not in self._policies:
            env = self._env_for(name)
            if is_learned(name):  # its own layout, else resized onto the suite's
                policy = _learned(name).fit(env)
            else:
                policy = make_policy(name, env, self.config.policy_options.get(name))
            self._policies[name] = (policy, env)
        return self._policies[name]

    def run(self, key: EpisodeKey) -> Dict[str, object]:
        task, name, run = key
        policy, env = self.policy(name)
        seed = episode_seed(self.config.seed, task, run)
        began = time.perf_counter()
        episode = play_episode(policy, env, task, seed)
        info, truncated = episode.info, episode.truncated
        entry = self.entries[task]
        return {"config_hash": self.config_hash, "task": task, "policy": name, "run": run,
                "seed": seed, "orders": entry.params.get("orders"),
                "deadlines": int(entry.deadlines), "success": int(bool(info["success"])),
                "replans": int(info["replans"]),
                "replan_causes": causes_text(info),
                "actions_executed": int(info["actions_executed"]),
                "failures": int(info["failures"]),
                "gat": info["gat"] if math.isfinite(info["gat"]) else None,
                "steps": episode.steps,
                "failure_reason": episode.failure_reason or (
                    "" if info["success"] else "truncated" if truncated else ""),
                "clock_limited": int(info["clock_limited"]),
                "planner_limited": int(info.get("planner_limited", 0)),
                "repair_effort_level": int(info.get("repair_effort_level", 0)),
                "planner_time": float(episode.planner_seconds),
                "policy_time": episode.policy_seconds,
                "wall_time": time.perf_counter() - began, "versions": self._versions,
                "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds")}


# --- workers ------------------------------------------------------------------------------

_RUNNER: Optional[EpisodeRunner] = None


def _init_worker(config: EvalConfig) -> None:
    global _RUNNER
    warnings.filterwarnings("ignore", message="pkg_resources is deprecated")
    _RUNNER = EpisodeRunner(config)


def _init_pool_worker(config: EvalConfig) -> None:
    """A pool worker (or the sweep's own process with one worker): one torch thread for a
    learned policy (its single-sample forward gains nothing from a second one, which the other
    workers need; with one worker, torch's default threads made an episode cost 0.9-1.8 s
    instead of 0.16 s)."""
    if any(is_learned(p) for p in config.policies):
        import torch  # only for a learned policy: a sweep of RO/RP never loads torch (2.5 s)

        torch.set_num_threads(1)
    _init_worker(config)


def _run_in_worker(key: EpisodeKey):
    """(key, row, None) or (key, None, error text): an episode that raised is not stored, so
    the next resume retries it."""
    try:
        return key, _RUNNER.run(key), None
    except Exception as e:  # reported by the parent, the sweep goes on
        return key, None, f"{type(e).__name__}: {e}"


def _plan_initial(name: str) -> str:
    """In a worker: the initial plan of one suite task, into the on-disk plan cache (the
    workers then share the planning of the suite instead of each planning all of it)."""
    config = _RUNNER.config
    entry = _RUNNER.entries[name]
    if config.initial_planner == REFERENCE and entry.plan_file:
        return name  # shipped: nothing to plan
    plan_task(entry.task(), planner_of(config.initial_planner), config.plan_time_limit)
    return name


def _local(config: EvalConfig, keys: Sequence[EpisodeKey], workers: int) -> Iterator:
    if workers <= 1:
        _init_pool_worker(config)  # one torch thread here too: 0.16 s an episode, not 0.9-1.8
        for key in keys:
            yield _run_in_worker(key)
        return

    context = multiprocessing.get_context("spawn")
    with context.Pool(workers, initializer=_init_pool_worker, initargs=(config,)) as pool:
        for _ in pool.imap_unordered(_plan_initial, [e.name for e in config.entries()]):
            pass
        yield from pool.imap_unordered(_run_in_worker, keys, chunksize=1)


def _ray(config: EvalConfig, keys: Sequence[EpisodeKey], workers: int,
         address: Optional[str]) -> Iterator:
    try:  # Ray is optional (planexec[ray])
        import ray
        from ray.util import ActorPool
    except ImportError:
        raise RuntimeError("--backend ray needs Ray: pip install 'planexec[ray]'") from None
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)

    @ray.remote(num_cpus=1)
    class Worker:
        def __init__(self, cfg):
            _init_worker(cfg)

        def run(self, key):
            return _run_in_worker(key)

    count = max(1, workers or int(ray.cluster_resources().get("CPU", 1)))
    pool = ActorPool([Worker.remote(config) for _ in range(count)])
    yield from pool.map_unordered(lambda actor, key: actor.run.remote(key), list(keys))


# --- the sweep ------------------------------------------------------------------------------

def check_config(config: EvalConfig) -> None:
    """Raises ValueError naming the first bad setting of ``config``: no or unknown
    policies, an unknown suite or task, non-positive limits, an unknown planner, or a
    stochastic model that does not load or validate for the suite's domain."""
    _check_policies(config.policies)
    _check_positive("runs", config.runs, integer=True)
    _check_positive("max_steps", config.max_steps, integer=True)
    _check_positive("plan_time_limit", config.plan_time_limit)
    _check_positive("time_limit", config.time_limit)
    if isinstance(config.seed, bool) or not isinstance(config.seed, int):
        raise ValueError(f"seed: must be an integer, got {config.seed!r}")
    _check_planner(config.planner)
    if config.initial_planner != REFERENCE:
        _check_planner(config.initial_planner)
    entries = config.entries()  # an unknown suite or task raises
    for domain in sorted({e.domain_file for e in entries}):
        check_stochastic(resolve_stochastic(config.stochastic, config.suite), domain)


def check_workers(workers: int, backend: str) -> None:
    """Workers >= 1 (0 with Ray: one per CPU of the cluster) on a known backend."""
    if backend not in ("local", "ray"):
        raise ValueError(f"unknown backend {backend!r}; choose local or ray")
    least = 0 if backend == "ray" else 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < least:
        raise ValueError(f"workers: must be an integer >= {least} with the {backend} "
                         f"backend, got {workers!r}")


def check_stochastic(stochastic, domain_file: Union[str, Path] = DOMAIN_FILE) -> None:
    """Loads and validates an EvalConfig's ``stochastic`` for a domain's action schemas and
    predicates (default: Robot Delivery's); ValueError naming the file and the field."""
    schemas, predicates = domain_names(domain_file)
    try:
        StochasticModel.resolve(resolve_stochastic(stochastic), schemas, predicates)
    except StochasticModelError as e:
        raise ValueError(str(e)) from None


def domain_names(domain_file: Union[str, Path]) -> Tuple[List[str], List[str]]:
    """The action schema and predicate names a PDDL domain declares."""
    domain = sexpr.parse(Path(domain_file).read_text(), str(domain_file))
    schemas = sorted(action[1] for action in sexpr.actions(domain))
    return schemas, sorted(sexpr.predicates(domain))


def _check_policies(policies: Sequence[str]) -> None:
    if not policies:
        raise ValueError("policies: give at least one policy")
    repeated = sorted({p for p in policies if list(policies).count(p) > 1})
    if repeated:
        raise ValueError(f"policies: {', '.join(repeated)} listed more than once")
    for name in policies:
        check_policy_name(name)


def _check_positive(name: str, value, integer: bool = False) -> None:
    kinds = (int,) if integer else (int, float)
    if (isinstance(value, bool) or not isinstance(value, kinds) or not value > 0
            or not math.isfinite(value)):
        kind = "a positive integer" if integer else "a finite number > 0"
        raise ValueError(f"{name}: must be {kind}, got {value!r}")


def _check_planner(planner: str) -> None:
    if planner not in PLANNERS:
        raise ValueError(f"planner: unknown planner {planner!r}; choose one of "
                         f"{', '.join(sorted(PLANNERS))}")


@dataclass
class SweepSummary:
    config_hash: str
    total: int
    already_done: int
    ran: int
    errors: List[Tuple[EpisodeKey, str]]
    seconds: float


def run_sweep(config: EvalConfig, results: Union[str, Path], *, workers: int = 1,
              backend: str = "local", address: Optional[str] = None, progress: bool = True,
              on_row: Optional[Callable[[Dict[str, object]], None]] = None) -> SweepSummary:
    """Run every episode of ``config`` that ``results`` has no row for, storing each as it
    ends. Returns what was done; episodes that raised are listed in ``errors``. A bad
    configuration (:func:`check_config`) or worker count raises ValueError before any
    episode runs."""
    check_workers(workers, backend)
    check_config(config)
    began = time.perf_counter()
    digest = config.config_hash()
    keys = config.keys()
    with ResultsStore(results) as store:
        store.save_config(digest, json.dumps(config.hashed_part(), sort_keys=True,
                                             default=str))
        done = {k[1:] for k in store.done_keys(digest)}
        pending = [k for k in keys if k not in done]
        errors: List[Tuple[EpisodeKey, str]] = []
        if pending:
            stream = (_local(config, pending, workers) if backend == "local"
                      else _ray(config, pending, workers, address))
            bar = _progress(len(pending), progress)
            for key, row, error in stream:
                if error is not None:
                    errors.append((key, error))
                    print(f"planexec eval: episode {key} raised {error}", file=sys.stderr)
                else:
                    store.add(row)
                    if on_row is not None:
                        on_row(row)
                bar.update(1)
            bar.close()
    return SweepSummary(digest, len(keys), len(keys) - len(pending), len(pending) - len(errors),
                        errors, time.perf_counter() - began)


def _progress(total: int, enabled: bool):
    return tqdm(total=total, unit="episode", disable=not enabled, dynamic_ncols=True,
                file=sys.stderr)


# --- planexec eval --------------------------------------------------------------------------

def eval_command(*, out: Union[str, Path] = "results/paper", suite: str = "paper",
                 split: Optional[str] = None, policies: Sequence[str] = ("ro", "rp"),
                 runs: int = 3, seed: int = 0,
                 tasks: Optional[Sequence[str]] = None, planner: str = "portfolio",
                 initial_planner: str = REFERENCE, time_limit: float = 30.0,
                 stochastic: str = "default", ro_max_seconds: Optional[float] = None,
                 ro_max_expansions: Optional[int] = None, workers: int = 1,
                 backend: str = "local", address: Optional[str] = None,
                 progress: bool = True) -> int:
    """``planexec eval``: the sweep into ``out/results.sqlite`` (resuming what is there),
    then Table 4a of the sweep's rows for ``policies`` and ``runs``, printed and written to
    ``out/table4a.{md,csv,png}``. Returns 1 if an episode raised, else 0; a bad setting
    raises ValueError before any episode or file."""
    ro: Dict[str, object] = {}
    if ro_max_seconds is not None:
        ro["max_seconds"] = ro_max_seconds
    if ro_max_expansions is not None:
        ro["max_expansions"] = ro_max_expansions
    options = {"ro": ro} if ro else {}
    config = EvalConfig(suite=suite, split=split, policies=tuple(policies), runs=runs, seed=seed,
                        tasks=None if tasks is None else tuple(tasks), planner=planner,
                        initial_planner=initial_planner, plan_time_limit=time_limit,
                        stochastic=stochastic, policy_options=options)
    check_workers(workers, backend)
    check_config(config)  # before the sweep: policies, tasks, stochastic model
    out = Path(out)
    results = out / "results.sqlite"
    print(f"planexec eval: {len(config.keys())} episodes ({len(config.entries())} tasks x "
          f"{len(policies)} policies x {config.runs} runs), config {config.config_hash()}, "
          f"results in {results}", file=sys.stderr)
    summary = run_sweep(config, results, workers=workers, backend=backend, address=address,
                        progress=progress)
    print(f"planexec eval: {summary.ran} episodes run, {summary.already_done} already in the "
          f"results file, {len(summary.errors)} raised, {summary.seconds:.0f} s",
          file=sys.stderr)
    with ResultsStore(results) as store:
        rows = store.rows(summary.config_hash)
    names = {e.name for e in config.entries()}
    rows = [r for r in rows if r["policy"] in policies and r["run"] < config.runs and
            r["task"] in names]
    # the paper's numbers stand beside the paper suite's rows only
    cells = write_tables(rows, out, policies, paper=config.suite == "paper")
    print(terminal(cells))
    limited = sum(1 for r in rows if r.get("clock_limited"))
    print(f"clock-limited episodes: {limited} of {len(rows)} (a planner call or a decision met "
          f"its wall-clock safety net: not guaranteed to reproduce)")
    failed = [r for r in rows if not r["success"]]
    planner = sum(1 for r in failed if r.get("planner_limited"))
    print(f"failed episodes from a planner limit: {planner} of {len(failed)} (the repair "
          f"planner's last effort bound, not a proof that the goal is lost)")
    print(f"tables: {out / 'table4a.md'}, {out / 'table4a.csv'}, {out / 'table4a.png'}")
    return 1 if summary.errors else 0
