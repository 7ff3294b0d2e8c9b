"""Seeded generator of Robot Delivery problems (paper 000, "Experiment Description").

Waypoints are points in the plane: ``wp0`` (the robots' start, a charging station),
delivery locations ``wp1..wpW`` and machines ``m0..m{M-1}``. Distances are symmetric,
rounded Euclidean, clipped to 1..36 (points are drawn in a 25 x 25 square, whose diagonal
is 35.4). All robots start localised at ``wp0``, all machines are off. The goal is to
deliver one order to each of G distinct delivery locations; an optional deadline per order is
a TIL that removes the location from the delivery destinations at that time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..common import pddl_number as _num

SQUARE = 25.0
MIN_DISTANCE, MAX_DISTANCE = 1, 36


def deadline_at(factor: float, makespan: float) -> float:
    """``factor * makespan`` rounded up to the millisecond (plans come at that resolution)."""
    return math.ceil(factor * makespan * 1000) / 1000


@dataclass
class DeliveryProblem:
    """A generated problem: its layout, goals and the PDDL text."""

    name: str
    robots: List[str]
    waypoints: List[str]          # wp0 and the delivery locations
    machines: List[str]
    positions: Dict[str, Tuple[float, float]]
    distances: Dict[Tuple[str, str], int]
    destinations: List[str]       # the delivery locations of the goal
    deadlines: Dict[str, float] = field(default_factory=dict)
    battery: float = 1000.0
    battery_capacity: float = 1000.0
    energy_per_distance: float = 1.0
    charging_stations: Tuple[str, ...] = ("wp0",)

    def with_deadlines(self, deadlines: Dict[str, float], name: Optional[str] = None
                       ) -> "DeliveryProblem":
        return replace(self, deadlines=dict(deadlines), name=name or self.name)

    def due_at(self, factor: float, makespan: float, name: Optional[str] = None
               ) -> Tuple["DeliveryProblem", float]:
        """Every order due at :func:`deadline_at` ``(factor, makespan)`` (the suites' rule), and
        that due time."""
        deadline = deadline_at(factor, makespan)
        return self.with_deadlines({w: deadline for w in self.destinations}, name), deadline

    def to_pddl(self) -> str:
        places = self.waypoints + self.machines
        lines = [f"(define (problem {self.name})", "  (:domain robot_delivery)", "  (:objects",
                 f"    {' '.join(self.robots)} - robot",
                 f"    {' '.join(self.waypoints)} - waypoint",
                 f"    {' '.join(self.machines)} - machine)", "  (:init"]
        for r in self.robots:
            lines.append(f"    (robot_at {r} wp0) (localised {r})")
        for w in self.waypoints[1:]:
            lines.append(f"    (delivery_destination {w})")
        for w in self.charging_stations:
            lines.append(f"    (charging_station {w})")
        for a in places:
            for b in places:
                if a != b:
                    lines.append(f"    (= (distance {a} {b}) {self.distances[(a, b)]})")
        for r in self.robots:
            lines.append(f"    (= (battery {r}) {_num(self.battery)})"
                         f" (= (battery_capacity {r}) {_num(self.battery_capacity)})")
        lines.append(f"    (= (energy_per_distance) {_num(self.energy_per_distance)})")
        for w, t in sorted(self.deadlines.items()):
            lines.append(f"    (at {_num(t)} (not (delivery_destination {w})))")
        lines.append("  )")
        goals = " ".join(f"(order_delivered {w})" for w in self.destinations)
        lines.append(f"  (:goal (and {goals}))")
        lines.append("  (:metric minimize (total-time)))")
        return "\n".join(lines) + "\n"


def generate(seed: int, *, robots: int = 3, machines: int = 3, locations: int = 4,
             orders: int = 2, battery: float = 1000.0, battery_capacity: float = 1000.0,
             energy_per_distance: float = 1.0, name: Optional[str] = None) -> DeliveryProblem:
    """A random problem, the same for the same arguments (numpy's PCG64 seeded by ``seed``)."""
    if not 1 <= orders <= locations:
        raise ValueError(f"orders must be in 1..locations ({locations}), got {orders}")
    if robots < 2:
        raise ValueError("loading an order needs two robots: robots must be >= 2")
    if machines < 1:
        raise ValueError("machines must be >= 1")
    rng = np.random.default_rng(seed)
    waypoints = [f"wp{i}" for i in range(locations + 1)]
    machine_names = [f"m{i}" for i in range(machines)]
    places = waypoints + machine_names
    points = rng.uniform(0.0, SQUARE, size=(len(places), 2))
    positions = {p: (float(x), float(y)) for p, (x, y) in zip(places, points)}
    distances = {}
    for i, a in enumerate(places):
        for j, b in enumerate(places):
            if i < j:
                d = math.dist(points[i], points[j])
                d = int(min(MAX_DISTANCE, max(MIN_DISTANCE, round(d))))
                distances[(a, b)] = distances[(b, a)] = d
    destinations = sorted(rng.choice(waypoints[1:], size=orders, replace=False).tolist(),
                          key=lambda w: int(w[2:]))
    return DeliveryProblem(
        name=name or f"delivery_s{seed}_r{robots}_m{machines}_w{locations}_g{orders}",
        robots=[f"r{i}" for i in range(robots)], waypoints=waypoints, machines=machine_names,
        positions=positions, distances=distances, destinations=destinations,
        battery=battery, battery_capacity=battery_capacity,
        energy_per_distance=energy_per_distance)
