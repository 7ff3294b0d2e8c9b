"""The ``planexec`` command line.

    planexec plan DOMAIN PROBLEM [--planner best|portfolio|kairos|lpg] [--time-limit S]
    planexec suite                     # plans and validates every task of the paper suite
    planexec eval [--policies ro,rp] [--runs N | --full] [--workers K] [--backend local|ray]
                  [--out DIR]          # the sweep into DIR/results.sqlite, then Table 4a
    planexec table DIR_OR_FILE         # Table 4a again from a results file
    planexec leaderboard TIER=RESULTS [TIER=RESULTS ...] [--out PAGE]
                                       # the policies of each results file ranked, vs RO
    planexec dataset [--policy ro] [--suite paper] [--episodes N] [--seed S] [--out DIR]
                     [--dataset-id ID]  # a Minari dataset of eval's episodes, masks included
    planexec train [--timesteps N] [--n-envs K] [--vec-env V] [--multi-agent] [--out DIR]
                   [--policy mlp|graph] [--bc-episodes N]
                                       # MaskablePPO on generated tasks; eval with
                                       # planexec eval --policies ro,rp,learned:DIR

Bad input is reported in one line on stderr with exit code 2, never a traceback.

This module only parses and checks the arguments and turns bad input into that exit; each
command's work is one function of the module that owns it (``planning.commands``, and
``training.evaluate``, ``dataset``, ``tables``, ``leaderboard``, ``train``, ``situated``,
``macro_experiments``, ``tree_experiments``), imported when the command runs.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from typing import Callable, List, NoReturn, Optional, Sequence, Tuple

from .errors import PlanexecError


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line (no usage text), exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _int_at_least(least: int) -> Callable[[str], int]:
    expected = "a positive integer" if least == 1 else f"an integer >= {least}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = least - 1
        if value < least:
            raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}")
        return value
    return parse


def _finite_float(positive: bool) -> Callable[[str], float]:
    expected = "a finite number > 0" if positive else "a finite number"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or positive and value <= 0:
            raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}")
        return value
    return parse


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)
_positive_float = _finite_float(positive=True)
_any_float = _finite_float(positive=False)


def _names(text: str) -> Tuple[str, ...]:
    """A comma-separated list with at least one name."""
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"must list at least one name, got {text!r}")
    return names


def _positive_ints(text: str) -> List[int]:
    try:
        return [_positive_int(n) for n in _names(text)]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"must be comma-separated positive integers, "
                                         f"got {text!r}") from None


def _subset_of(choices: Sequence[str]) -> Callable[[str], Tuple[str, ...]]:
    def parse(text: str) -> Tuple[str, ...]:
        names = _names(text)
        unknown = [n for n in names if n not in choices]
        if unknown:
            raise argparse.ArgumentTypeError(f"unknown {', '.join(unknown)}; choose from "
                                             f"{','.join(choices)}")
        return names
    return parse


# --- the commands: each calls the one function that does its work, imported on use so that
# ``planexec --help`` imports none of them

def _plan(args) -> int:
    from .planning.commands import plan_command

    return plan_command(args.domain, args.problem, planner=args.planner,
                        time_limit=args.time_limit, use_cache=not args.no_cache)


def _suite(args) -> int:
    from .planning.commands import suite_command

    return suite_command(planner=args.planner, time_limit=args.time_limit,
                         use_cache=not args.no_cache)


def _eval(args) -> int:
    from training.evaluate import eval_command

    return eval_command(out=args.out, suite=args.suite, split=args.split,
                        policies=args.policies,
                        runs=10 if args.full else args.runs, seed=args.seed, tasks=args.tasks,
                        planner=args.planner, initial_planner=args.initial_planner,
                        time_limit=args.time_limit, stochastic=args.stochastic,
                        ro_max_seconds=args.ro_max_seconds,
                        ro_max_expansions=args.ro_max_expansions, workers=args.workers,
                        backend=args.backend, address=args.address,
                        progress=not args.no_progress)


def _dataset(args) -> int:
    from training.dataset import dataset_command

    return dataset_command(policy=args.policy, suite=args.suite, split=args.split,
                           episodes=args.episodes, seed=args.seed, tasks=args.tasks,
                           dataset_id=args.dataset_id, out=args.out,
                           stochastic=args.stochastic, planner=args.planner,
                           initial_planner=args.initial_planner, time_limit=args.time_limit,
                           progress=not args.no_progress)


def _train(args) -> int:
    from training.train import train_command

    return train_command(env=args.env, algo=args.algo, out=args.out, timesteps=args.timesteps,
                         seed=args.seed, n_envs=args.n_envs, vec_env=args.vec_env,
                         multi_agent=args.multi_agent, pool_size=args.pool_size,
                         eval_freq=args.eval_freq, reward_time=args.reward_time,
                         policy=args.policy,
                         bc_episodes=args.bc_episodes, progress=not args.no_progress)


def _table(args) -> int:
    from training.tables import table_command

    return table_command(args.results, config=args.config, out=args.out)


def _leaderboard(args) -> int:
    from training.leaderboard import leaderboard_command

    return leaderboard_command([f"{name}={path}" for name, path in args.tiers], out=args.out)


def _tier(text: str) -> Tuple[str, str]:
    """``TIER=RESULTS``: a label and a results file (or the directory holding it)."""
    name, sep, path = text.partition("=")
    if not sep or not name.strip() or not path.strip():
        raise argparse.ArgumentTypeError(f"must be TIER=RESULTS (e.g. "
                                         f"paper=results/paper/results.sqlite), got {text!r}")
    return (name.strip(), path.strip())


def _situated(args) -> int:
    from training.situated import situated_command

    return situated_command(out=args.out, tables=args.tables, robots=args.robots,
                            instances=args.instances, problems=args.problems, seed=args.seed,
                            planner=args.planner, time_limit=args.time_limit,
                            deadline_factor=args.deadline_factor)


def _macro_repair(args) -> int:
    from training.macro_experiments import macro_repair_command

    return macro_repair_command(out=args.out, domains=args.domains, instances=args.instances,
                                cases=args.cases, seed=args.seed, time_limit=args.time_limit)


def _repair_tree(args) -> int:
    from training.tree_experiments import repair_tree_command

    return repair_tree_command(out=args.out, fit=args.fit, ship=args.ship, tables=args.tables,
                               latency=args.latency, planner=args.planner, seed=args.seed,
                               time_limit=args.time_limit)


def _add_episode_world_flags(parser: argparse.ArgumentParser) -> None:
    """The flags that fix the world of ``eval``'s episodes, shared by ``eval`` and ``dataset``
    (which records the same episodes): the stochastic model and the two planners."""
    parser.add_argument("--stochastic", default="default", metavar="TOML",
                        help="the world's stochastic model (default: the suite's "
                             "stochastic.toml)")
    parser.add_argument("--planner", choices=["portfolio", "best", "kairos", "lpg"],
                        default="portfolio",
                        help="the repair planner (default: LPG-td, then Kairos)")
    parser.add_argument("--initial-planner",
                        choices=["reference", "best", "portfolio", "kairos", "lpg"],
                        default="reference",
                        help="each task's initial plan: reference (the shipped suites' best "
                             "known plans; best elsewhere) or a planner")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="planexec", description=(
        "Robust execution of PDDL2.1 temporal plans as RL environments."))
    sub = parser.add_subparsers(dest="command", required=True)
    plan = sub.add_parser("plan", help="plan a task and validate the plan")
    plan.add_argument("domain")
    plan.add_argument("problem")
    suite = sub.add_parser("suite", help="plan and validate every task of the paper suite")
    for p in (plan, suite):
        p.add_argument("--planner", choices=["best", "portfolio", "kairos", "lpg"],
                       default="best", help="default: the envs' initial-plan planner")
        p.add_argument("--time-limit", type=_positive_float, default=30.0, metavar="S",
                       help="wall-clock safety net (answers are bounded by search effort)")
        p.add_argument("--no-cache", action="store_true", help="bypass the plan cache")
    plan.set_defaults(run=_plan)
    suite.set_defaults(run=_suite)

    ev = sub.add_parser("eval", help="run policies on a suite into a results file, then "
                                     "print paper 000's Table 4a")
    ev.add_argument("--suite", default="paper", metavar="paper|hard|DIR",
                    help="the paper suite (39 tasks), the hard tier, or a folder of problem "
                         "files (in DIR/domain.pddl, else the Robot Delivery domain)")
    ev.add_argument("--split", choices=["test", "train"], default=None,
                    help="the hard tier's split (default: test, shipped; train: made from "
                         "seeds)")
    ev.add_argument("--policies", type=_names, default=("ro", "rp"),
                    help="comma-separated baselines (ro, rp, ...), learned (the shipped "
                         "shared policy), learned_single, learned:DIR (default ro,rp)")
    ev.add_argument("--runs", type=_positive_int, default=3, help="runs per task and policy")
    ev.add_argument("--full", action="store_true", help="the paper's 10 runs per task")
    ev.add_argument("--tasks", type=_names,
                    help="comma-separated task names (default: the whole suite)")
    ev.add_argument("--seed", type=_non_negative_int, default=0)
    ev.add_argument("--workers", type=_non_negative_int, default=1,
                    help="worker processes (Ray: 0 for one per CPU of the cluster)")
    ev.add_argument("--backend", choices=["local", "ray"], default="local")
    ev.add_argument("--address", help="Ray cluster address (default: a local Ray)")
    ev.add_argument("--out", default="results/paper", metavar="DIR")
    _add_episode_world_flags(ev)
    ev.add_argument("--time-limit", type=_positive_float, default=30.0, metavar="S",
                    help="the planners' wall-clock safety net for the initial plan and every "
                         "replan (their answers are bounded by search effort; a call that "
                         "reaches it is counted in the clock_limited column)")
    ev.add_argument("--ro-max-seconds", type=_positive_float, default=None, metavar="S",
                    help="RO's wall-clock safety net per decision (default: the policy's, 60 "
                         "s; its search is bounded by expansions)")
    ev.add_argument("--ro-max-expansions", type=_positive_int, default=None, metavar="N",
                    help="RO's effort bound per decision in search nodes expanded (default: "
                         "the policy's, 20,000; the hard tier's tables use 2,000)")
    ev.add_argument("--no-progress", action="store_true")
    ev.set_defaults(run=_eval)

    ds = sub.add_parser("dataset", help="a Minari dataset of a policy's episodes on a suite "
                                        "(eval's episodes; masks and infos recorded)")
    ds.add_argument("--policy", default="ro",
                    help="a baseline (ro, rp, ...), learned_single or learned:DIR of a "
                         "single-agent model (default ro)")
    ds.add_argument("--suite", default="paper", metavar="paper|hard|DIR",
                    help="the paper suite (39 tasks), the hard tier, or a folder of problem "
                         "files")
    ds.add_argument("--split", choices=["test", "train"], default=None,
                    help="the hard tier's split (default: test)")
    ds.add_argument("--tasks", type=_names,
                    help="comma-separated task names (default: the whole suite)")
    ds.add_argument("--episodes", type=_positive_int, default=39,
                    help="episodes: the suite's tasks in order, run after run (default 39)")
    ds.add_argument("--seed", type=_non_negative_int, default=0,
                    help="the episodes' seeds are eval's for (seed, task, run)")
    ds.add_argument("--out", metavar="DIR", default=None,
                    help="the datasets folder (MINARI_DATASETS_PATH layout; default: Minari's "
                         "own, MINARI_DATASETS_PATH or ~/.minari/datasets)")
    ds.add_argument("--dataset-id", default=None, metavar="ID",
                    help="the Minari id (default planexec/delivery-SUITE/POLICY-v0)")
    _add_episode_world_flags(ds)
    ds.add_argument("--time-limit", type=_positive_float, default=30.0, metavar="S",
                    help="the planners' wall-clock safety net")
    ds.add_argument("--no-progress", action="store_true")
    ds.set_defaults(run=_dataset)

    tr = sub.add_parser("train", help="train a learned dispatcher (MaskablePPO)")
    tr.add_argument("--env", default="planexec/Delivery-v0")
    tr.add_argument("--algo", default="maskable-ppo")
    tr.add_argument("--timesteps", type=_positive_int, default=50_000)
    tr.add_argument("--seed", type=_non_negative_int, default=0)
    tr.add_argument("--n-envs", type=_positive_int, default=1)
    tr.add_argument("--vec-env", choices=("auto", "subproc", "dummy"), default="auto",
                    help="subproc: a process per env; dummy: every env in this process, one "
                         "batched forward pass (auto: subproc when --n-envs > 1)")
    tr.add_argument("--multi-agent", action="store_true",
                    help="one parameter-shared policy for every robot (DispatchParallelEnv)")
    tr.add_argument("--pool-size", type=_positive_int, default=48,
                    help="generated training tasks")
    tr.add_argument("--eval-freq", type=_positive_int, default=10_000, metavar="STEPS")
    tr.add_argument("--reward-time", type=_any_float, default=None, metavar="R",
                    help="reward per simulated time unit, negated (default RewardConfig.time)")
    tr.add_argument("--policy", choices=("mlp", "graph"), default="mlp",
                    help="mlp: MultiInputPolicy; graph: policies.graph_policy.PlanGraphPolicy")
    tr.add_argument("--bc-episodes", type=_non_negative_int, default=0, metavar="N",
                    help="first clone RO from N of its episodes on the training pool "
                         "(training/imitation.py), then fine-tune with PPO")
    tr.add_argument("--out", default="runs/maskable_ppo", metavar="DIR")
    tr.add_argument("--no-progress", action="store_true")
    tr.set_defaults(run=_train)

    si = sub.add_parser("situated", help="paper 001's Tables 1 and 2: situated replanning (R) "
                                         "vs waiting (B) after a machine failure")
    si.add_argument("--robots", type=_positive_ints, default=[2, 3, 4],
                    help="fleet sizes (default 2,3,4)")
    si.add_argument("--tables", type=_subset_of(("1", "2", "3")), default=("1", "2", "3"),
                    help="which of paper 001's tables (1,2,3)")
    si.add_argument("--instances", type=_positive_int, default=10, help="Tables 1/2: instances")
    si.add_argument("--problems", type=_positive_int, default=14, help="Table 3: problems")
    si.add_argument("--seed", type=_non_negative_int, default=0)
    si.add_argument("--planner", choices=["kairos", "lpg"], default="kairos")
    si.add_argument("--time-limit", type=_positive_float, default=30.0, metavar="S",
                    help="seconds per planner call (Table 3 uses LPG-td, see README)")
    si.add_argument("--deadline-factor", type=_positive_float, default=None, metavar="F",
                    help="Tables 1/2 with binding deadlines: every delivery due at F (>= 1) x "
                         "the instance's best known makespan, first plans from the 'best' "
                         "planner (default: the deadlines at 1.5 x the first plan's makespan)")
    si.add_argument("--out", default="results/situated")
    si.set_defaults(run=_situated)

    mr = sub.add_parser("macro-repair", help="paper 002's Table 1 and Figure 2: CLMA, SPMA, "
                                             "LPG-ADAPT, replanning on ZenoTravel repair cases")
    mr.add_argument("--domains", type=_names,
                    default=("zenotravel", "driverlog", "satellite", "rovers", "depots"))
    mr.add_argument("--instances", type=_positive_int, default=10, help="instances per domain")
    mr.add_argument("--cases", type=_positive_int, default=3, help="perturbations per instance")
    mr.add_argument("--seed", type=_non_negative_int, default=0)
    mr.add_argument("--time-limit", type=_positive_float, default=30.0, metavar="S")
    mr.add_argument("--out", default="results/macro_repair")
    mr.set_defaults(run=_macro_repair)

    rt = sub.add_parser("repair-tree", help="paper 003's Tables 2-4: repairing structures and "
                                            "their repairs vs LPG-ADAPT and LAMA")
    rt.add_argument("--fit", action="store_true",
                    help="first fit the estimation model on this machine (training trees)")
    rt.add_argument("--ship", action="store_true",
                    help="with --fit: also overwrite the model shipped with the package")
    rt.add_argument("--tables", type=_subset_of(("2", "3")), default=("2", "3"),
                    help="2 (trees) and/or 3 (repairs, Tables 3-4)")
    rt.add_argument("--latency", type=_positive_float, default=1.0, metavar="S",
                    help="the agent's latency: the first tree's time limit (paper: 1 s)")
    rt.add_argument("--planner", choices=["lama", "lpg"], default="lama",
                    help="the planning service that makes the plans")
    rt.add_argument("--seed", type=_non_negative_int, default=0)
    rt.add_argument("--time-limit", type=_positive_float, default=30.0, metavar="S",
                    help="seconds per LPG-ADAPT / LAMA call")
    rt.add_argument("--out", default="results/repair_tree")
    rt.set_defaults(run=_repair_tree)

    table = sub.add_parser("table", help="Table 4a from a results file")
    table.add_argument("results", help="a results.sqlite, or the directory holding it")
    table.add_argument("--config", help="the configuration hash, when the file has several")
    table.add_argument("--out", metavar="DIR", help="where to write the tables (default: "
                                                    "beside the results file)")
    table.set_defaults(run=_table)

    lb = sub.add_parser("leaderboard", help="rank the policies of results files (tiers) on a "
                                            "markdown page, each paired with RO")
    lb.add_argument("tiers", nargs="+", type=_tier, metavar="TIER=RESULTS",
                    help="a tier label and its results.sqlite (or the directory holding it); "
                         "each file's newest configuration is used")
    lb.add_argument("--out", default="docs/leaderboard.md", metavar="PAGE",
                    help="the markdown page to write (default docs/leaderboard.md)")
    lb.set_defaults(run=_leaderboard)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    warnings.filterwarnings("ignore", message="pkg_resources is deprecated")
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (PlanexecError, ValueError) as e:
        print(f"planexec: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
