"""How RO's advantage over RP depends on the exogenous events (paper 000, Table 4a).

Runs the paper suite with RO and RP under variants of the delivery stochastic model that
differ only in the two machine event rates, and prints replans per successful run by cause
for each. Results go to benchmarks/results/sensitivity/<variant>/results.sqlite (resumable).

    python benchmarks/table4a_sensitivity.py [--runs 2] [--workers 2]
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from planexec_env.domains.delivery import STOCHASTIC_FILE  # noqa: E402
from training.evaluate import EvalConfig, run_sweep  # noqa: E402
from training.results import ResultsStore  # noqa: E402
from training.tables import CAUSES, GROUPS, build_cells  # noqa: E402

# (name, machine_turns_on rate, machine_turns_off rate)
VARIANTS = (
    ("slow events", 0.002, 0.004),
    ("default", 0.01, 0.004),
    ("machines rarely stop", 0.01, 0.0005),
    ("machines never start alone", 0.0, 0.004),
)


def variant_model(on: float, off: float, folder: Path) -> Path:
    """stochastic.toml with the two rates (and the sensing prior/half-life they imply)."""
    text = STOCHASTIC_FILE.read_text()
    rates = iter((on, off))
    text = re.sub(r"^rate = [0-9.]+", lambda m: f"rate = {next(rates)}", text, flags=re.M)
    total = on + off
    prior = on / total if total else 0.0
    half_life = math.log(2) / total if total else 1e9
    text = re.sub(r"^prior = [0-9.]+", f"prior = {prior:.4f}", text, flags=re.M)
    text = re.sub(r"^half_life = [0-9.]+", f"half_life = {half_life:.2f}", text, flags=re.M)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "stochastic.toml"
    path.write_text(text)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    out = ROOT / "benchmarks" / "results" / "sensitivity"
    titles = {g: t for g, t, _ in GROUPS}
    lines = ["| events (on / off per time unit) | tasks | RO replans | RP replans | "
             "RO coverage | RP coverage | " + " | ".join(f"RO {t} / RP" for _, t in CAUSES)
             + " |", "|---|---|---:|---:|---:|---:|" + "---:|" * len(CAUSES)]
    for name, on, off in VARIANTS:
        folder = out / name.replace(" ", "_")
        model = variant_model(on, off, folder)
        config = EvalConfig(runs=args.runs, stochastic=str(model))
        summary = run_sweep(config, folder / "results.sqlite", workers=args.workers,
                            progress=False)
        with ResultsStore(folder / "results.sqlite") as store:
            rows = [r for r in store.rows(summary.config_hash) if r["run"] < args.runs]
        cells = {(c.group, c.policy): c for c in build_cells(rows, ("ro", "rp"))}
        for group, _, _ in GROUPS:
            ro, rp = cells.get((group, "ro")), cells.get((group, "rp"))
            if ro is None or rp is None:
                continue
            causes = " | ".join(f"{dict(ro.causes)[k]:.2f} / {dict(rp.causes)[k]:.2f}"
                                for k, _ in CAUSES)
            lines.append(f"| {name} ({on:g} / {off:g}) | {titles[group]} | {ro.replans:.2f} | "
                         f"{rp.replans:.2f} | {ro.coverage:.0%} | {rp.coverage:.0%} | "
                         f"{causes} |")
        print(f"{name}: {summary.ran} episodes run, {summary.already_done} stored, "
              f"{summary.seconds:.0f} s", file=sys.stderr)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
