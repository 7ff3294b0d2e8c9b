"""Numeric ZenoTravel (IPC 2002): a seeded problem generator and the repair-case perturbation
of paper 002's experiments.

The generator follows the shape of the IPC 2002 numeric instances (our own code; the IPC
generator is not on PyPI): ``cities`` cities with integer distances 100-1000 (symmetric),
``planes`` aircraft with capacity 3000-10000, slow burn 1-5, fast burn 2-3 times that, a zoom
limit 2-8 and a random initial fuel; ``people`` people in random cities, each with a random
destination (the goal), and some aircraft with a destination too.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..common import pddl_number as _num

DOMAIN_FILE = Path(__file__).parent / "domain.pddl"


@dataclass(frozen=True)
class Plane:
    city: str
    fuel: float
    capacity: float
    slow_burn: float
    fast_burn: float
    zoom_limit: int


@dataclass(frozen=True)
class ZenoProblem:
    """A generated problem; ``goals`` map people (and some planes) to their destination."""

    name: str
    cities: Tuple[str, ...]
    distances: Dict[Tuple[str, str], int]
    planes: Dict[str, Plane]
    people: Dict[str, str]
    goals: Dict[str, str]
    changes: Tuple[str, ...] = field(default=())   # what a perturbation changed

    def to_pddl(self) -> str:
        lines = [f"(define (problem {self.name})", "  (:domain zenotravel)", "  (:objects",
                 f"    {' '.join(self.planes)} - aircraft",
                 f"    {' '.join(self.people)} - person",
                 f"    {' '.join(self.cities)} - city)", "  (:init"]
        for a, p in self.planes.items():
            lines.append(f"    (located {a} {p.city}) (= (fuel {a}) {_num(p.fuel)})"
                         f" (= (capacity {a}) {_num(p.capacity)})"
                         f" (= (slow-burn {a}) {_num(p.slow_burn)})"
                         f" (= (fast-burn {a}) {_num(p.fast_burn)})"
                         f" (= (onboard {a}) 0) (= (zoom-limit {a}) {p.zoom_limit})")
        for person, city in self.people.items():
            lines.append(f"    (located {person} {city})")
        for (c1, c2), d in sorted(self.distances.items()):
            lines.append(f"    (= (distance {c1} {c2}) {d})")
        lines.append("    (= (total-fuel-used) 0))")
        goals = " ".join(f"(located {x} {c})" for x, c in sorted(self.goals.items()))
        lines.append(f"  (:goal (and {goals}))")
        lines.append("  (:metric minimize (total-fuel-used)))")
        return "\n".join(lines) + "\n"


def generate(seed: int, cities: int = 6, planes: int = 2, people: int = 5,
             name: Optional[str] = None) -> ZenoProblem:
    """A random problem, the same for the same arguments."""
    if cities < 2 or planes < 1 or people < 1:
        raise ValueError("need at least 2 cities, 1 plane and 1 person")
    rng = np.random.default_rng([seed, cities, planes, people])
    city_names = tuple(f"city{k}" for k in range(cities))
    distances = {}
    for i, a in enumerate(city_names):
        for b in city_names[i + 1:]:
            d = int(rng.integers(100, 1001))
            distances[(a, b)] = distances[(b, a)] = d
    plane_map = {}
    for k in range(planes):
        capacity = float(rng.integers(3000, 10001))
        slow = float(rng.integers(1, 6))
        plane_map[f"plane{k}"] = Plane(str(rng.choice(city_names)),
                                       float(rng.integers(0, int(capacity) + 1)), capacity,
                                       slow, float(slow * rng.integers(2, 4)),
                                       int(rng.integers(2, 9)))
    person_map = {f"person{k}": str(rng.choice(city_names)) for k in range(people)}
    goals = {p: str(rng.choice(city_names)) for p in person_map}
    for a in plane_map:
        if rng.random() < 0.5:
            goals[a] = str(rng.choice(city_names))
    return ZenoProblem(name or f"zeno_s{seed}_c{cities}_p{planes}_n{people}", city_names,
                       distances, plane_map, person_map, goals)


def perturb(problem: ZenoProblem, rng: np.random.Generator, max_facts: int = 3,
            max_goals: int = 3, name: Optional[str] = None) -> ZenoProblem:
    """A repair case (paper 002): 1..``max_facts`` changes to the initial state (a person or
    an aircraft somewhere else, an aircraft's fuel cut to 0-50% of its capacity) and
    0..``max_goals`` changes to the goal (a person's destination changed, or a new goal)."""
    planes = dict(problem.planes)
    people = dict(problem.people)
    goals = dict(problem.goals)
    changes: List[str] = []
    for _ in range(int(rng.integers(1, max_facts + 1))):
        kind = rng.choice(["person", "plane", "fuel"])
        if kind == "person":
            p = str(rng.choice(list(people)))
            people[p] = str(rng.choice(problem.cities))
            changes.append(f"{p} at {people[p]}")
        elif kind == "plane":
            a = str(rng.choice(list(planes)))
            planes[a] = replace(planes[a], city=str(rng.choice(problem.cities)))
            changes.append(f"{a} at {planes[a].city}")
        else:
            a = str(rng.choice(list(planes)))
            fuel = float(np.floor(rng.uniform(0.0, 0.5) * planes[a].capacity))
            planes[a] = replace(planes[a], fuel=fuel)
            changes.append(f"{a} fuel {fuel:g}")
    for _ in range(int(rng.integers(0, max_goals + 1))):
        p = str(rng.choice(list(people)))
        goals[p] = str(rng.choice(problem.cities))
        changes.append(f"goal {p} at {goals[p]}")
    return replace(problem, planes=planes, people=people, goals=goals,
                   name=name or f"{problem.name}_perturbed", changes=tuple(changes))
