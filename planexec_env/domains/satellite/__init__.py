"""Numeric Satellite (IPC 2002): a seeded generator and paper 002's perturbations.

Our own generator in the shape of the IPC 2002 numeric instances: ``satellites`` satellites
with 1-2 instruments each, 3 modes, ``directions`` directions (slew times 5-100,
symmetric), each instrument supporting 1-2 modes with a random calibration target; image
sizes 1-20 per (direction, mode); data capacity 60-200 and fuel 150-400 per satellite. Goals:
``images`` images of (direction, mode) pairs some instrument supports, and a final pointing
for some satellites.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..common import pddl_number as _num

DOMAIN_FILE = Path(__file__).parent / "domain.pddl"
MODES = ("thermograph", "spectrograph", "infrared")


@dataclass(frozen=True)
class Sat:
    pointing: str
    fuel: float
    capacity: float
    instruments: Tuple[str, ...]


@dataclass(frozen=True)
class SatelliteProblem:
    name: str
    directions: Tuple[str, ...]
    slew: Dict[Tuple[str, str], int]
    sizes: Dict[Tuple[str, str], int]          # (direction, mode) -> data
    satellites: Dict[str, Sat]
    supports: Dict[str, Tuple[str, ...]]       # instrument -> modes
    targets: Dict[str, str]                    # instrument -> calibration direction
    images: Tuple[Tuple[str, str], ...]        # goal images
    pointing_goals: Dict[str, str]
    changes: Tuple[str, ...] = field(default=())

    def to_pddl(self) -> str:
        instruments = [i for s in self.satellites.values() for i in s.instruments]
        lines = [f"(define (problem {self.name})", "  (:domain satellite)", "  (:objects",
                 f"    {' '.join(self.satellites)} - satellite",
                 f"    {' '.join(instruments)} - instrument", f"    {' '.join(MODES)} - mode",
                 f"    {' '.join(self.directions)} - direction)", "  (:init"]
        for s, sat in self.satellites.items():
            lines.append(f"    (pointing {s} {sat.pointing}) (power_avail {s})"
                         f" (= (fuel {s}) {_num(sat.fuel)})"
                         f" (= (data_capacity {s}) {_num(sat.capacity)})")
            for i in sat.instruments:
                lines.append(f"    (on_board {i} {s}) (calibration_target {i} "
                             f"{self.targets[i]})"
                             + "".join(f" (supports {i} {m})" for m in self.supports[i]))
        for (a, b), t in sorted(self.slew.items()):
            lines.append(f"    (= (slew_time {a} {b}) {t})")
        for (d, m), size in sorted(self.sizes.items()):
            lines.append(f"    (= (data {d} {m}) {size})")
        lines.append("    (= (data-stored) 0) (= (fuel-used) 0))")
        goals = [f"(have_image {d} {m})" for d, m in self.images]
        goals += [f"(pointing {s} {d})" for s, d in sorted(self.pointing_goals.items())]
        lines.append(f"  (:goal (and {' '.join(goals)}))")
        lines.append("  (:metric minimize (fuel-used)))")
        return "\n".join(lines) + "\n"


def generate(seed: int, satellites: int = 2, directions: int = 6, images: int = 4,
             name: Optional[str] = None) -> SatelliteProblem:
    """A random problem, the same for the same arguments."""
    if satellites < 1 or directions < 2 or images < 1:
        raise ValueError("need a satellite, two directions and an image")
    rng = np.random.default_rng([seed, satellites, directions, images])
    dirs = tuple(f"dir{k}" for k in range(directions))
    slew = {}
    for i, a in enumerate(dirs):
        for b in dirs[i + 1:]:
            slew[(a, b)] = slew[(b, a)] = int(rng.integers(5, 101))
    sizes = {(d, m): int(rng.integers(1, 21)) for d in dirs for m in MODES}
    sats, supports, targets = {}, {}, {}
    count = 0
    for k in range(satellites):
        names = []
        for _ in range(int(rng.integers(1, 3))):
            inst = f"instrument{count}"
            count += 1
            modes = rng.choice(MODES, size=int(rng.integers(1, 3)), replace=False)
            supports[inst] = tuple(sorted(str(m) for m in modes))
            targets[inst] = str(rng.choice(dirs))
            names.append(inst)
        sats[f"satellite{k}"] = Sat(str(rng.choice(dirs)), float(rng.integers(150, 401)),
                                    float(rng.integers(60, 201)), tuple(names))
    supported = sorted({m for modes in supports.values() for m in modes})
    pairs = sorted({(str(rng.choice(dirs)), str(rng.choice(supported))) for _ in range(images)})
    pointing = {s: str(rng.choice(dirs)) for s in sats if rng.random() < 0.5}
    return SatelliteProblem(name or f"satellite_s{seed}_n{satellites}_d{directions}", dirs,
                            slew, sizes, sats, supports, targets, tuple(pairs), pointing)


def perturb(problem: SatelliteProblem, rng: np.random.Generator, max_facts: int = 3,
            max_goals: int = 3, name: Optional[str] = None) -> SatelliteProblem:
    """A repair case (paper 002): 1..``max_facts`` changes to the initial state (a satellite
    pointing elsewhere, its fuel or data capacity cut to 30-70%) and 0..``max_goals`` to the
    goal (an image goal replaced by another supported one, or added)."""
    sats = dict(problem.satellites)
    images = list(problem.images)
    changes: List[str] = []
    for _ in range(int(rng.integers(1, max_facts + 1))):
        s = str(rng.choice(list(sats)))
        kind = rng.choice(["pointing", "fuel", "capacity"])
        if kind == "pointing":
            sats[s] = replace(sats[s], pointing=str(rng.choice(problem.directions)))
            changes.append(f"{s} pointing {sats[s].pointing}")
        elif kind == "fuel":
            sats[s] = replace(sats[s], fuel=float(np.floor(sats[s].fuel * rng.uniform(0.3, 0.7))))
            changes.append(f"{s} fuel {sats[s].fuel:g}")
        else:
            sats[s] = replace(sats[s], capacity=float(np.floor(sats[s].capacity *
                                                               rng.uniform(0.3, 0.7))))
            changes.append(f"{s} capacity {sats[s].capacity:g}")
    supported = sorted({m for modes in problem.supports.values() for m in modes})
    for _ in range(int(rng.integers(0, max_goals + 1))):
        new = (str(rng.choice(problem.directions)), str(rng.choice(supported)))
        if images and rng.random() < 0.5:
            images[int(rng.integers(0, len(images)))] = new
        else:
            images.append(new)
        changes.append(f"goal image {new[0]} {new[1]}")
    return replace(problem, satellites=sats, images=tuple(sorted(set(images))),
                   name=name or f"{problem.name}_perturbed", changes=tuple(changes))
