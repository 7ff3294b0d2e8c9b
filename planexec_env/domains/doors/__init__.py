"""The doors domain: a small PDDL2.1 domain with required concurrency, shipped as the example of
bringing your own domain (docs/own-domain.md).

A door is open only while a robot holds it (``hold-door``), and a robot passes a door only while
it is open, so every ``pass`` runs inside another robot's ``hold-door``: no sequential plan
exists. ``problem.pddl``: two robots, r1 must reach room3 through two doors;
``problem_swap.pddl``: both robots must change rooms. ``stochastic.toml``: a world in which
passes fail now and then and doors are held longer or shorter than planned.
"""

from pathlib import Path

HERE = Path(__file__).parent
DOMAIN_FILE = HERE / "domain.pddl"
PROBLEM_FILE = HERE / "problem.pddl"
PROBLEM_SWAP = HERE / "problem_swap.pddl"
STOCHASTIC_FILE = HERE / "stochastic.toml"

__all__ = ["DOMAIN_FILE", "HERE", "PROBLEM_FILE", "PROBLEM_SWAP", "STOCHASTIC_FILE"]
