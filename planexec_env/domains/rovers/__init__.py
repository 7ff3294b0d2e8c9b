"""Numeric Rovers (IPC 2002): a seeded generator and paper 002's perturbations.

Our own generator in the shape of the IPC 2002 numeric instances: ``waypoints`` waypoints on
a random connected map (a spanning tree plus extra edges; every rover may traverse every
edge, and waypoints on an edge see each other); a third of them in the sun; soil and rock
samples at random waypoints; ``objectives`` objectives each visible from 1-3 waypoints;
``rovers`` rovers, each with a store, soil and rock equipment (the first rover has both), a
camera supporting 1-2 of 3 modes with a random calibration target, and 50-100 energy; one
lander. Goals: soil and rock data from sampled waypoints, images of (objective, mode) pairs.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Dict, List, Optional, Set, Tuple

import numpy as np

from ..common import connected_edges

DOMAIN_FILE = Path(__file__).parent / "domain.pddl"
MODES = ("colour", "high_res", "low_res")


@dataclass(frozen=True)
class Rover:
    at: str
    energy: float
    soil: bool
    rock: bool
    camera_modes: Tuple[str, ...]
    camera_target: str


@dataclass(frozen=True)
class RoversProblem:
    name: str
    waypoints: Tuple[str, ...]
    edges: Tuple[Tuple[str, str], ...]     # undirected
    sunny: Tuple[str, ...]
    soil: Tuple[str, ...]
    rock: Tuple[str, ...]
    objectives: Dict[str, Tuple[str, ...]]  # objective -> waypoints it is visible from
    rovers: Dict[str, Rover]
    lander: str
    goals: Tuple[str, ...]                  # PDDL atoms
    changes: Tuple[str, ...] = field(default=())

    def to_pddl(self) -> str:
        r = list(self.rovers)
        lines = [f"(define (problem {self.name})", "  (:domain rover)", "  (:objects",
                 f"    {' '.join(r)} - rover", f"    {' '.join(self.waypoints)} - waypoint",
                 f"    {' '.join(f'store{k}' for k in range(len(r)))} - store",
                 f"    {' '.join(f'camera{k}' for k in range(len(r)))} - camera",
                 f"    {' '.join(MODES)} - mode", "    general - lander",
                 f"    {' '.join(self.objectives)} - objective)", "  (:init",
                 f"    (at_lander general {self.lander}) (= (recharges) 0)"]
        for a, b in self.edges:
            lines.append(f"    (visible {a} {b}) (visible {b} {a})")
        for w in self.sunny:
            lines.append(f"    (in_sun {w})")
        lines += [f"    (at_soil_sample {w})" for w in self.soil]
        lines += [f"    (at_rock_sample {w})" for w in self.rock]
        for o, where in self.objectives.items():
            lines += [f"    (visible_from {o} {w})" for w in where]
        for k, (name, rover) in enumerate(self.rovers.items()):
            lines.append(f"    (at {name} {rover.at}) (= (energy {name}) {int(rover.energy)})"
                         f" (store_of store{k} {name}) (empty store{k})"
                         f" (equipped_for_imaging {name}) (on_board camera{k} {name})"
                         f" (calibration_target camera{k} {rover.camera_target})")
            lines += [f"    (supports camera{k} {m})" for m in rover.camera_modes]
            if rover.soil:
                lines.append(f"    (equipped_for_soil_analysis {name})")
            if rover.rock:
                lines.append(f"    (equipped_for_rock_analysis {name})")
            for a, b in self.edges:
                lines.append(f"    (can_traverse {name} {a} {b}) (can_traverse {name} {b} {a})")
        lines.append("  )")
        lines.append(f"  (:goal (and {' '.join(self.goals)})))")
        return "\n".join(lines) + "\n"


def generate(seed: int, rovers: int = 2, waypoints: int = 6, objectives: int = 2,
             goals: int = 4, name: Optional[str] = None) -> RoversProblem:
    """A random problem, the same for the same arguments."""
    if rovers < 1 or waypoints < 2 or objectives < 1 or goals < 1:
        raise ValueError("need a rover, two waypoints, an objective and a goal")
    rng = np.random.default_rng([seed, rovers, waypoints, objectives, goals])
    wps = tuple(f"waypoint{k}" for k in range(waypoints))
    edges: Set[Tuple[str, str]] = set()
    for i, j in connected_edges(rng, waypoints, waypoints // 2):
        a, b = sorted((wps[i], wps[j]))
        edges.add((a, b))
    sunny = tuple(sorted(rng.choice(wps, size=max(1, waypoints // 3), replace=False).tolist()))
    soil = tuple(sorted(rng.choice(wps, size=max(1, waypoints // 2), replace=False).tolist()))
    rock = tuple(sorted(rng.choice(wps, size=max(1, waypoints // 2), replace=False).tolist()))
    objs = {f"objective{k}": tuple(sorted(rng.choice(wps, size=int(rng.integers(1, 4)),
                                                     replace=False).tolist()))
            for k in range(objectives)}
    rover_map = {}
    for k in range(rovers):
        modes = tuple(sorted(str(m) for m in rng.choice(MODES, size=int(rng.integers(1, 3)),
                                                        replace=False)))
        rover_map[f"rover{k}"] = Rover(str(rng.choice(wps)), float(rng.integers(50, 101)),
                                       k == 0 or bool(rng.random() < 0.5),
                                       k == 0 or bool(rng.random() < 0.5), modes,
                                       str(rng.choice(list(objs))))
    supported = sorted({m for r in rover_map.values() for m in r.camera_modes})
    pool = [f"(communicated_soil_data {w})" for w in soil]
    pool += [f"(communicated_rock_data {w})" for w in rock]
    pool += [f"(communicated_image_data {o} {m})" for o in objs for m in supported]
    chosen = tuple(sorted(rng.choice(pool, size=min(goals, len(pool)), replace=False).tolist()))
    return RoversProblem(name or f"rovers_s{seed}_r{rovers}_w{waypoints}", wps,
                         tuple(sorted(edges)), sunny, soil, rock, objs, rover_map,
                         str(rng.choice(wps)), chosen)


def perturb(problem: RoversProblem, rng: np.random.Generator, max_facts: int = 3,
            max_goals: int = 3, name: Optional[str] = None) -> RoversProblem:
    """A repair case (paper 002): 1..``max_facts`` changes to the initial state (a rover
    elsewhere, its energy cut to 30-70%, a soil or rock sample gone from an ungoaled
    waypoint) and 0..``max_goals`` to the goal (a data goal replaced by another)."""
    rovers = dict(problem.rovers)
    soil, rock, goals = list(problem.soil), list(problem.rock), list(problem.goals)
    changes: List[str] = []
    for _ in range(int(rng.integers(1, max_facts + 1))):
        r = str(rng.choice(list(rovers)))
        kind = rng.choice(["at", "energy", "sample"])
        if kind == "at":
            rovers[r] = replace(rovers[r], at=str(rng.choice(problem.waypoints)))
            changes.append(f"{r} at {rovers[r].at}")
        elif kind == "energy":
            rovers[r] = replace(rovers[r], energy=float(np.floor(rovers[r].energy *
                                                                 rng.uniform(0.3, 0.7))))
            changes.append(f"{r} energy {rovers[r].energy:g}")
        else:
            spare = [w for w in soil if f"(communicated_soil_data {w})" not in goals]
            if spare:
                w = str(rng.choice(spare))
                soil.remove(w)
                changes.append(f"no soil at {w}")
    pool = [f"(communicated_soil_data {w})" for w in soil]
    pool += [f"(communicated_rock_data {w})" for w in rock]
    supported = sorted({m for r in rovers.values() for m in r.camera_modes})
    pool += [f"(communicated_image_data {o} {m})" for o in problem.objectives
             for m in supported]
    for _ in range(int(rng.integers(0, max_goals + 1))):
        new = str(rng.choice(pool))
        if goals and rng.random() < 0.5:
            goals[int(rng.integers(0, len(goals)))] = new
        else:
            goals.append(new)
        changes.append(f"goal {new}")
    return replace(problem, rovers=rovers, soil=tuple(soil), rock=tuple(rock),
                   goals=tuple(sorted(set(goals))), name=name or f"{problem.name}_perturbed",
                   changes=tuple(changes))
