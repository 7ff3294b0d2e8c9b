"""The Robot Delivery domain of paper 000: domain file, generator and the paper suite."""

from pathlib import Path

from .generator import DeliveryProblem, generate

HERE = Path(__file__).parent
DOMAIN_FILE = HERE / "domain.pddl"
EXAMPLES = HERE / "examples"
SUITE_DIR = HERE / "suite"
RUNNING_EXAMPLE = EXAMPLES / "running_example.pddl"

__all__ = ["DOMAIN_FILE", "DeliveryProblem", "EXAMPLES", "RUNNING_EXAMPLE", "SUITE_DIR",
           "generate"]
