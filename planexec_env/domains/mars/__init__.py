"""Mars exploration (paper 003): STRIPS Rovers with reconnaissance, and a seeded generator.

Adapted from IPC 2002, as the paper did ("we adapted the PDDL files of the rovers domain from
the IPC to endow rovers with reconnaissance abilities"): ``domain.pddl`` is the IPC 2002
STRIPS Rovers domain (navigate, sample_soil, sample_rock, drop, calibrate, take_image,
communicate_soil_data / _rock_data / _image_data, with the IPC's ``available`` and
``channel_free`` delete-then-add pairs) plus two actions of ours in the shape the paper names:
``(seek_soil ?r ?w)`` / ``(seek_rock ?r ?w)``, a rover equipped for the analysis and standing
at a ``soil_seekable`` / ``rock_seekable`` waypoint finds a new sample there
(``(at_soil_sample ?w)`` / ``(at_rock_sample ?w)``), e.g. after losing the one it was about to
analyse (the paper's failures of type B).

The generator is ours (the paper's problem files are not published): ``waypoints`` waypoints
on a random connected map (a spanning tree plus up to ``waypoints // 2`` extra edges; every
rover may traverse every edge both ways and the two ends of an edge see each other); soil
and rock samples at ``max(goals, ceil(waypoints / 2))`` random waypoints each; a waypoint with
a sample is seekable for that kind, any other one with probability 1/4; ``max(1,
image_goals)`` objectives, each visible from 1-2 waypoints; one lander at a random waypoint
(rovers communicate from its neighbours); ``rovers`` rovers at random waypoints, each equipped
for soil, rock and imaging (paper: "rovers are equipped with all functionalities"), with one
store and one camera supporting the three modes, calibrated on a random objective. Goals:
soil (rock) data from ``soil_goals`` (``rock_goals``) of the sampled waypoints, and images of
the first ``image_goals`` objectives in a random mode.

:data:`PAPER_SIZES` are the 12 Mars problems of the paper's Table 2 (rovers, locations, soil
goals, rock goals, image goals); :func:`paper_suite` generates them as ``mars_01`` .. ``mars_12``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..common import connected_edges

DOMAIN_FILE = Path(__file__).parent / "domain.pddl"
MODES = ("colour", "high_res", "low_res")
LANDER = "general"

#: Table 2 of paper 003, Mars exploration: (rovers, locations, soil goals, rock goals, image
#: goals). The fifth column's header is lost in the paper's text (values 1 .. 3, the only
#: difference between problems 9 and 10); we read it as image goals.
PAPER_SIZES: Tuple[Tuple[int, int, int, int, int], ...] = (
    (1, 3, 1, 0, 1), (1, 3, 1, 0, 1), (1, 3, 1, 1, 1), (1, 4, 1, 1, 1), (1, 4, 2, 1, 1),
    (2, 4, 2, 1, 1), (2, 4, 3, 1, 1), (2, 5, 2, 2, 1), (2, 6, 3, 3, 1), (2, 6, 3, 3, 2),
    (4, 10, 2, 4, 3), (4, 10, 3, 4, 3),
)


@dataclass(frozen=True)
class MarsProblem:
    name: str
    waypoints: Tuple[str, ...]
    edges: Tuple[Tuple[str, str], ...]        # undirected, traversable by every rover
    soil: Tuple[str, ...]                     # waypoints with a soil sample
    rock: Tuple[str, ...]
    soil_seekable: Tuple[str, ...]
    rock_seekable: Tuple[str, ...]
    objectives: Dict[str, Tuple[str, ...]]    # objective -> waypoints it is visible from
    rovers: Dict[str, str]                    # rover -> start waypoint
    calibration: Dict[str, str]               # rover's camera -> calibration target
    lander: str                               # the lander's waypoint
    goals: Tuple[str, ...]                    # PDDL atoms

    @property
    def soil_goals(self) -> int:
        return sum(g.startswith("(communicated_soil_data") for g in self.goals)

    @property
    def rock_goals(self) -> int:
        return sum(g.startswith("(communicated_rock_data") for g in self.goals)

    @property
    def image_goals(self) -> int:
        return sum(g.startswith("(communicated_image_data") for g in self.goals)

    def to_pddl(self) -> str:
        r = list(self.rovers)
        lines = [f"(define (problem {self.name})", "  (:domain rover)", "  (:objects",
                 f"    {' '.join(r)} - rover", f"    {' '.join(self.waypoints)} - waypoint",
                 f"    {' '.join(f'store{k}' for k in range(len(r)))} - store",
                 f"    {' '.join(f'camera{k}' for k in range(len(r)))} - camera",
                 f"    {' '.join(MODES)} - mode", f"    {LANDER} - lander",
                 f"    {' '.join(self.objectives)} - objective)", "  (:init",
                 f"    (at_lander {LANDER} {self.lander}) (channel_free {LANDER})"]
        for a, b in self.edges:
            lines.append(f"    (visible {a} {b}) (visible {b} {a})")
        lines += [f"    (at_soil_sample {w})" for w in self.soil]
        lines += [f"    (at_rock_sample {w})" for w in self.rock]
        lines += [f"    (soil_seekable {w})" for w in self.soil_seekable]
        lines += [f"    (rock_seekable {w})" for w in self.rock_seekable]
        for o, where in self.objectives.items():
            lines += [f"    (visible_from {o} {w})" for w in where]
        for k, (name, at) in enumerate(self.rovers.items()):
            lines.append(f"    (at {name} {at}) (available {name})"
                         f" (store_of store{k} {name}) (empty store{k})")
            lines.append(f"    (equipped_for_soil_analysis {name})"
                         f" (equipped_for_rock_analysis {name}) (equipped_for_imaging {name})")
            lines.append(f"    (on_board camera{k} {name})"
                         f" (calibration_target camera{k} {self.calibration[name]}) "
                         + " ".join(f"(supports camera{k} {m})" for m in MODES))
            for a, b in self.edges:
                lines.append(f"    (can_traverse {name} {a} {b}) (can_traverse {name} {b} {a})")
        lines.append("  )")
        lines.append(f"  (:goal (and {' '.join(self.goals)})))")
        return "\n".join(lines) + "\n"


def generate(seed: int, rovers: int, waypoints: int, soil_goals: int, rock_goals: int,
             image_goals: int = 0, name: Optional[str] = None) -> MarsProblem:
    """A random problem, the same for the same arguments (see the module docstring)."""
    if rovers < 1 or waypoints < 2:
        raise ValueError("need a rover and two waypoints")
    if not (0 <= soil_goals <= waypoints and 0 <= rock_goals <= waypoints and image_goals >= 0):
        raise ValueError("soil and rock goals must be between 0 and the number of waypoints")
    if soil_goals + rock_goals + image_goals < 1:
        raise ValueError("need a goal")
    rng = np.random.default_rng([seed, rovers, waypoints, soil_goals, rock_goals, image_goals])
    wps = tuple(f"waypoint{k}" for k in range(waypoints))
    edges = tuple(sorted({(wps[i], wps[j])
                          for i, j in connected_edges(rng, waypoints, waypoints // 2)}))
    half = (waypoints + 1) // 2

    def some(count: int) -> List[str]:
        return sorted(rng.choice(wps, size=count, replace=False).tolist())

    soil = some(max(soil_goals, half))
    rock = some(max(rock_goals, half))
    soil_seek = tuple(w for w in wps if w in soil or rng.random() < 0.25)
    rock_seek = tuple(w for w in wps if w in rock or rng.random() < 0.25)
    objectives = {f"objective{k}": tuple(some(int(rng.integers(1, min(2, waypoints) + 1))))
                  for k in range(max(1, image_goals))}
    rover_map = {f"rover{k}": str(rng.choice(wps)) for k in range(rovers)}
    calibration = {r: str(rng.choice(list(objectives))) for r in rover_map}
    lander = str(rng.choice(wps))
    goals = [f"(communicated_soil_data {w})" for w in
             sorted(rng.choice(soil, size=soil_goals, replace=False).tolist())]
    goals += [f"(communicated_rock_data {w})" for w in
              sorted(rng.choice(rock, size=rock_goals, replace=False).tolist())]
    goals += [f"(communicated_image_data objective{k} {MODES[int(rng.integers(0, 3))]})"
              for k in range(image_goals)]
    return MarsProblem(name or f"mars_s{seed}_r{rovers}_w{waypoints}", wps, edges,
                       tuple(soil), tuple(rock), soil_seek, rock_seek, objectives, rover_map,
                       calibration, lander, tuple(goals))


def paper_suite(seed: int = 0) -> List[MarsProblem]:
    """The 12 Mars problems of the paper's Table 2, ``mars_01`` .. ``mars_12``; problems of
    the same size (1-2) differ by their position in the list."""
    return [generate(seed * 100 + k, *size, name=f"mars_{k + 1:02d}")
            for k, size in enumerate(PAPER_SIZES)]
