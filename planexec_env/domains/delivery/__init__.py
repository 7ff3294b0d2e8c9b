"""The Robot Delivery domain of paper 000: domain file, generator and the paper suite."""

from pathlib import Path

from .generator import DeliveryProblem, generate

HERE = Path(__file__).parent
DOMAIN_FILE = HERE / "domain.pddl"
EXAMPLES = HERE / "examples"
SUITE_DIR = HERE / "suite"
RUNNING_EXAMPLE = EXAMPLES / "running_example.pddl"
STOCHASTIC_FILE = HERE / "stochastic.toml"


def resolve_stochastic(value):
    """A ``stochastic=`` argument with ``"default"`` read as the domain's stochastic.toml;
    anything else (a path, a StochasticModel, None) as given."""
    return STOCHASTIC_FILE if isinstance(value, str) and value == "default" else value

__all__ = ["DOMAIN_FILE", "DeliveryProblem", "EXAMPLES", "RUNNING_EXAMPLE", "STOCHASTIC_FILE",
           "SUITE_DIR", "generate", "resolve_stochastic"]
