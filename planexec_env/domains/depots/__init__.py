"""Numeric Depots (IPC 2002): a seeded generator and paper 002's perturbations.

Our own generator in the shape of the IPC 2002 numeric instances: ``depots`` depots and
``distributors`` distributors, each with a hoist and a pallet (plus ``extra_pallets`` more
at random places), ``trucks`` trucks at random places with load limits 100-400, ``crates``
crates of weight 10-100 stacked in random towers on the pallets. The goal stacks a random
subset of the crates in new towers (every surface holds at most one crate).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

DOMAIN_FILE = Path(__file__).parent / "domain.pddl"


@dataclass(frozen=True)
class DepotsProblem:
    name: str
    places: Tuple[str, ...]                  # depots first, then distributors
    depots: int
    pallets: Dict[str, str]                  # pallet -> place
    trucks: Dict[str, Tuple[str, float]]     # truck -> (place, load limit)
    stacks: Dict[str, str]                   # crate -> the surface it is on
    weights: Dict[str, float]
    goals: Dict[str, str]                    # crate -> surface it must be on
    changes: Tuple[str, ...] = field(default=())

    def place_of(self, surface: str) -> str:
        while surface in self.stacks:
            surface = self.stacks[surface]
        return self.pallets[surface]

    def to_pddl(self) -> str:
        crates = list(self.stacks)
        lines = [f"(define (problem {self.name})", "  (:domain depot)", "  (:objects",
                 f"    {' '.join(self.places[:self.depots])} - depot",
                 f"    {' '.join(self.places[self.depots:])} - distributor",
                 f"    {' '.join(self.trucks)} - truck",
                 f"    {' '.join(self.pallets)} - pallet",
                 f"    {' '.join(f'hoist{k}' for k in range(len(self.places)))} - hoist",
                 f"    {' '.join(crates)} - crate)", "  (:init", "    (= (fuel-cost) 0)"]
        for k, place in enumerate(self.places):
            lines.append(f"    (at hoist{k} {place}) (available hoist{k})")
        for t, (place, limit) in self.trucks.items():
            lines.append(f"    (at {t} {place}) (= (current_load {t}) 0)"
                         f" (= (load_limit {t}) {int(limit)})")
        below = set(self.stacks.values())
        for p, place in self.pallets.items():
            lines.append(f"    (at {p} {place})" + ("" if p in below else f" (clear {p})"))
        for c, under in self.stacks.items():
            lines.append(f"    (at {c} {self.place_of(c)}) (on {c} {under})"
                         f" (= (weight {c}) {int(self.weights[c])})"
                         + ("" if c in below else f" (clear {c})"))
        lines.append("  )")
        goals = " ".join(f"(on {c} {s})" for c, s in sorted(self.goals.items()))
        lines.append(f"  (:goal (and {goals}))")
        lines.append("  (:metric minimize (fuel-cost)))")
        return "\n".join(lines) + "\n"


def _towers(rng, crates: List[str], bases: List[str]) -> Dict[str, str]:
    """Crates stacked in random towers on the bases: crate -> the surface under it."""
    top = {b: b for b in bases}
    out = {}
    for c in crates:
        b = str(rng.choice(bases))
        out[c] = top[b]
        top[b] = c
    return out


def generate(seed: int, depots: int = 1, distributors: int = 2, trucks: int = 2,
             crates: int = 4, extra_pallets: int = 0, name: Optional[str] = None
             ) -> DepotsProblem:
    """A random problem, the same for the same arguments."""
    if depots + distributors < 1 or trucks < 1 or crates < 1:
        raise ValueError("need a place, a truck and a crate")
    rng = np.random.default_rng([seed, depots, distributors, trucks, crates, extra_pallets])
    places = tuple([f"depot{k}" for k in range(depots)]
                   + [f"distributor{k}" for k in range(distributors)])
    pallets = {f"pallet{k}": places[k] for k in range(len(places))}
    for k in range(extra_pallets):
        pallets[f"pallet{len(places) + k}"] = str(rng.choice(places))
    truck_map = {f"truck{k}": (str(rng.choice(places)), float(rng.integers(100, 401)))
                 for k in range(trucks)}
    names = [f"crate{k}" for k in range(crates)]
    stacks = _towers(rng, names, list(pallets))
    weights = {c: float(rng.integers(10, 101)) for c in names}
    chosen = [str(c) for c in rng.permutation(names)[:max(1, (2 * crates) // 3)]]
    goals = _towers(rng, chosen, list(pallets))
    return DepotsProblem(name or f"depots_s{seed}_p{len(places)}_c{crates}", places, depots,
                         pallets, truck_map, stacks, weights, goals)


def perturb(problem: DepotsProblem, rng: np.random.Generator, max_facts: int = 3,
            max_goals: int = 3, name: Optional[str] = None) -> DepotsProblem:
    """A repair case (paper 002): 1..``max_facts`` changes to the initial state (a truck
    elsewhere, its load limit cut to 50-80%, a crate 50-100% heavier) and 0..``max_goals``
    to the goal (a goal dropped, or a crate that no goal stacks on aimed at a pallet that no
    goal uses)."""
    trucks, weights, goals = dict(problem.trucks), dict(problem.weights), dict(problem.goals)
    changes: List[str] = []
    for _ in range(int(rng.integers(1, max_facts + 1))):
        kind = rng.choice(["truck", "limit", "weight"])
        if kind == "truck":
            t = str(rng.choice(list(trucks)))
            trucks[t] = (str(rng.choice(problem.places)), trucks[t][1])
            changes.append(f"{t} at {trucks[t][0]}")
        elif kind == "limit":
            t = str(rng.choice(list(trucks)))
            trucks[t] = (trucks[t][0], float(np.floor(trucks[t][1] * rng.uniform(0.5, 0.8))))
            changes.append(f"{t} limit {trucks[t][1]:g}")
        else:
            c = str(rng.choice(list(weights)))
            weights[c] = float(np.floor(weights[c] * rng.uniform(1.5, 2.0)))
            changes.append(f"{c} weight {weights[c]:g}")
    for _ in range(int(rng.integers(0, max_goals + 1))):
        used = set(goals.values())
        free_pallets = [p for p in problem.pallets if p not in used]
        movable = [c for c in problem.stacks if c not in used and c not in goals]
        if goals and (rng.random() < 0.5 or not (free_pallets and movable)):
            c = str(rng.choice(sorted(goals)))
            del goals[c]
            changes.append(f"goal dropped for {c}")
        elif free_pallets and movable:
            c, p = str(rng.choice(movable)), str(rng.choice(free_pallets))
            goals[c] = p
            changes.append(f"goal {c} on {p}")
    if not goals:  # keep a goal: an empty one is no repair task
        c = next(iter(problem.goals))
        goals[c] = problem.goals[c]
    return replace(problem, trucks=trucks, weights=weights, goals=goals,
                   name=name or f"{problem.name}_perturbed", changes=tuple(changes))
