"""Numeric DriverLog with fuel: a seeded generator and paper 002's perturbations.

Paper 002 uses "DriverLog with fuel threshold"; we could not find those files, so the domain
here is IPC 2002's numeric DriverLog (drive and walk times as fluents) with trucks that burn
``burn-rate * time-to-drive`` fuel per drive, may only drive with enough fuel left, and
refuel to capacity at fuel stations. Our own generator: ``locations`` places on a random
connected road network (a spanning tree plus extra links; drive times 5-40), walking paths
between linked places (2-4 times the drive time), 1-2 fuel stations, trucks with capacity
60-150, burn rate 1-2 and 40-100% fuel; packages and drivers with random destinations (the
goal), some trucks with one too.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..common import pddl_number as _num

DOMAIN_FILE = Path(__file__).parent / "domain.pddl"


@dataclass(frozen=True)
class Truck:
    at: str
    fuel: float
    capacity: float
    burn: float


@dataclass(frozen=True)
class DriverLogProblem:
    name: str
    locations: Tuple[str, ...]
    links: Dict[Tuple[str, str], int]        # both directions, drive time
    walks: Dict[Tuple[str, str], int]        # both directions, walk time
    stations: Tuple[str, ...]
    trucks: Dict[str, Truck]
    drivers: Dict[str, str]
    packages: Dict[str, str]
    goals: Dict[str, str]
    changes: Tuple[str, ...] = field(default=())

    def to_pddl(self) -> str:
        lines = [f"(define (problem {self.name})", "  (:domain driverlog)", "  (:objects",
                 f"    {' '.join(self.trucks)} - truck", f"    {' '.join(self.drivers)} - driver",
                 f"    {' '.join(self.packages)} - obj",
                 f"    {' '.join(self.locations)} - location)", "  (:init"]
        for t, truck in self.trucks.items():
            lines.append(f"    (at {t} {truck.at}) (empty {t}) (= (fuel {t}) {_num(truck.fuel)})"
                         f" (= (fuel-capacity {t}) {_num(truck.capacity)})"
                         f" (= (burn-rate {t}) {_num(truck.burn)})")
        for d, at in self.drivers.items():
            lines.append(f"    (at {d} {at})")
        for p, at in self.packages.items():
            lines.append(f"    (at {p} {at})")
        for (a, b), drive in sorted(self.links.items()):
            lines.append(f"    (link {a} {b}) (= (time-to-drive {a} {b}) {drive})")
        for (a, b), walk in sorted(self.walks.items()):
            lines.append(f"    (path {a} {b}) (= (time-to-walk {a} {b}) {walk})")
        for s in self.stations:
            lines.append(f"    (fuel-station {s})")
        lines.append("    (= (driven) 0) (= (walked) 0) (= (fuel-used) 0))")
        goals = " ".join(f"(at {x} {at})" for x, at in sorted(self.goals.items()))
        lines.append(f"  (:goal (and {goals}))")
        lines.append("  (:metric minimize (+ (driven) (walked))))")
        return "\n".join(lines) + "\n"


def generate(seed: int, locations: int = 5, trucks: int = 2, drivers: int = 2,
             packages: int = 3, name: Optional[str] = None) -> DriverLogProblem:
    """A random problem, the same for the same arguments."""
    if locations < 2 or trucks < 1 or drivers < 1 or packages < 1:
        raise ValueError("need 2 locations and at least one truck, driver and package")
    rng = np.random.default_rng([seed, locations, trucks, drivers, packages])
    names = tuple(f"s{k}" for k in range(locations))
    links: Dict[Tuple[str, str], int] = {}

    def connect(a, b):
        t = int(rng.integers(5, 41))
        links[(a, b)] = links[(b, a)] = t

    for k in range(1, locations):       # a random spanning tree: the network is connected
        connect(names[k], names[int(rng.integers(0, k))])
    for _ in range(locations // 2):     # and a few more roads
        a, b = rng.choice(locations, size=2, replace=False)
        if (names[a], names[b]) not in links:
            connect(names[a], names[b])
    walks = {pair: int(t * rng.integers(2, 5)) for pair, t in links.items() if pair[0] < pair[1]}
    walks.update({(b, a): t for (a, b), t in list(walks.items())})
    stations = tuple(sorted(rng.choice(names, size=min(2, locations), replace=False).tolist()))
    truck_map = {}
    for k in range(trucks):
        capacity = float(rng.integers(60, 151))
        truck_map[f"truck{k}"] = Truck(str(rng.choice(names)),
                                       float(np.floor(capacity * rng.uniform(0.4, 1.0))),
                                       capacity, float(rng.integers(1, 3)))
    driver_map = {f"driver{k}": str(rng.choice(names)) for k in range(drivers)}
    package_map = {f"package{k}": str(rng.choice(names)) for k in range(packages)}
    goals = {p: str(rng.choice(names)) for p in package_map}
    goals.update({d: str(rng.choice(names)) for d in driver_map})
    for t in truck_map:
        if rng.random() < 0.5:
            goals[t] = str(rng.choice(names))
    return DriverLogProblem(name or f"driverlog_s{seed}_l{locations}_t{trucks}", names, links,
                            walks, stations, truck_map, driver_map, package_map, goals)


def perturb(problem: DriverLogProblem, rng: np.random.Generator, max_facts: int = 3,
            max_goals: int = 3, name: Optional[str] = None) -> DriverLogProblem:
    """A repair case (paper 002): 1..``max_facts`` changes to the initial state (a package,
    driver or truck elsewhere, a truck's fuel cut to 0-50% of its capacity) and
    0..``max_goals`` to the goal (a package's or driver's destination)."""
    trucks, drivers, packages = dict(problem.trucks), dict(problem.drivers), dict(problem.packages)
    goals = dict(problem.goals)
    changes: List[str] = []
    for _ in range(int(rng.integers(1, max_facts + 1))):
        kind = rng.choice(["package", "driver", "truck", "fuel"])
        where = str(rng.choice(problem.locations))
        if kind == "package":
            p = str(rng.choice(list(packages)))
            packages[p] = where
            changes.append(f"{p} at {where}")
        elif kind == "driver":
            d = str(rng.choice(list(drivers)))
            drivers[d] = where
            changes.append(f"{d} at {where}")
        elif kind == "truck":
            t = str(rng.choice(list(trucks)))
            trucks[t] = replace(trucks[t], at=where)
            changes.append(f"{t} at {where}")
        else:
            t = str(rng.choice(list(trucks)))
            fuel = float(np.floor(rng.uniform(0.0, 0.5) * trucks[t].capacity))
            trucks[t] = replace(trucks[t], fuel=fuel)
            changes.append(f"{t} fuel {fuel:g}")
    for _ in range(int(rng.integers(0, max_goals + 1))):
        x = str(rng.choice(list(packages) + list(drivers)))
        goals[x] = str(rng.choice(problem.locations))
        changes.append(f"goal {x} at {goals[x]}")
    return replace(problem, trucks=trucks, drivers=drivers, packages=packages, goals=goals,
                   name=name or f"{problem.name}_perturbed", changes=tuple(changes))
