"""Vehicle routing (paper 003): IPC STRIPS Logistics and a seeded generator.

The paper's "vehicle routing domain adapted from the logistics domain of the IPC";
``domain.pddl`` is the typed IPC 2000 STRIPS Logistics domain with its six actions
(load_truck, unload_truck, drive_truck, load_airplane, unload_airplane, fly_airplane; names
with underscores), not otherwise changed: the paper does not say what its adaptation was.

The generator is ours, in the shape of the IPC instances: ``cities`` cities, each with
``locations_per_city`` places of which the first is its airport (``apt<c>``; the others are
``loc<c>_<k>``); ``trucks`` trucks, truck ``c`` in city ``c`` for ``c < cities`` (so every
city has one) and the rest in random cities, each at a random place of its city;
``airplanes`` airplanes at random airports; ``packages`` packages at random places. Goals:
every package at a random place other than its start.

:data:`PAPER_SIZES` are the 10 vehicle-routing problems of the paper's Table 2, read as
(trucks, cities, packages, airplanes); :func:`paper_suite` generates them as
``logistics_01`` .. ``logistics_10``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

DOMAIN_FILE = Path(__file__).parent / "domain.pddl"

#: Table 2 of paper 003, vehicle routing: (trucks, cities, packages, airplanes).
PAPER_SIZES: Tuple[Tuple[int, int, int, int], ...] = (
    (2, 2, 2, 1), (2, 2, 2, 1), (2, 2, 2, 1), (3, 3, 3, 1), (3, 3, 3, 1), (3, 3, 3, 1),
    (4, 4, 4, 1), (4, 4, 4, 1), (4, 4, 4, 1), (5, 5, 5, 2),
)


@dataclass(frozen=True)
class LogisticsProblem:
    name: str
    cities: Tuple[str, ...]
    places: Dict[str, str]          # place -> its city
    airports: Tuple[str, ...]       # one per city, in city order
    trucks: Dict[str, str]          # truck -> start place
    airplanes: Dict[str, str]       # airplane -> start airport
    packages: Dict[str, str]        # package -> start place
    goals: Dict[str, str]           # package -> goal place

    @property
    def goal_atoms(self) -> Tuple[str, ...]:
        return tuple(f"(at {p} {w})" for p, w in self.goals.items())

    def to_pddl(self) -> str:
        locations = [p for p in self.places if p not in self.airports]
        lines = [f"(define (problem {self.name})", "  (:domain logistics)", "  (:objects",
                 f"    {' '.join(self.cities)} - city",
                 f"    {' '.join(self.airports)} - airport"]
        if locations:
            lines.append(f"    {' '.join(locations)} - location")
        lines.append(f"    {' '.join(self.trucks)} - truck")
        if self.airplanes:
            lines.append(f"    {' '.join(self.airplanes)} - airplane")
        lines += [f"    {' '.join(self.packages)} - package)", "  (:init"]
        lines += [f"    (in-city {p} {c})" for p, c in self.places.items()]
        lines += [f"    (at {v} {w})" for v, w in self.trucks.items()]
        lines += [f"    (at {v} {w})" for v, w in self.airplanes.items()]
        lines += [f"    (at {p} {w})" for p, w in self.packages.items()]
        lines.append("  )")
        lines.append(f"  (:goal (and {' '.join(self.goal_atoms)})))")
        return "\n".join(lines) + "\n"


def generate(seed: int, trucks: int, cities: int, packages: int, airplanes: int,
             locations_per_city: int = 2, name: Optional[str] = None) -> LogisticsProblem:
    """A random problem, the same for the same arguments (see the module docstring)."""
    if cities < 1 or packages < 1 or locations_per_city < 1:
        raise ValueError("need a city, a package and a place per city")
    if trucks < cities:
        raise ValueError("need a truck per city (trucks >= cities)")
    if cities > 1 and airplanes < 1:
        raise ValueError("need an airplane to link several cities")
    if cities * locations_per_city < 2:
        raise ValueError("need two places, so that a package can move")
    rng = np.random.default_rng([seed, trucks, cities, packages, airplanes, locations_per_city])
    city_names = tuple(f"city{c}" for c in range(cities))
    places: Dict[str, str] = {}
    by_city: List[List[str]] = []
    for c, city in enumerate(city_names):
        mine = [f"apt{c}"] + [f"loc{c}_{k}" for k in range(1, locations_per_city)]
        by_city.append(mine)
        places.update({p: city for p in mine})
    airports = tuple(ps[0] for ps in by_city)
    all_places = list(places)
    truck_map = {}
    for k in range(trucks):
        c = k if k < cities else int(rng.integers(0, cities))
        truck_map[f"truck{k}"] = str(rng.choice(by_city[c]))
    plane_map = {f"plane{k}": str(rng.choice(airports)) for k in range(airplanes)}
    start = {f"pkg{k}": str(rng.choice(all_places)) for k in range(packages)}
    goals = {p: str(rng.choice([w for w in all_places if w != s])) for p, s in start.items()}
    return LogisticsProblem(name or f"logistics_s{seed}_t{trucks}_c{cities}_p{packages}",
                            city_names, places, airports, truck_map, plane_map, start, goals)


def paper_suite(seed: int = 0) -> List[LogisticsProblem]:
    """The 10 vehicle-routing problems of the paper's Table 2, ``logistics_01`` ..
    ``logistics_10`` (same-size problems differ by their position in the list)."""
    return [generate(seed * 100 + k, *size, name=f"logistics_{k + 1:02d}")
            for k, size in enumerate(PAPER_SIZES)]
