"""The Robot Delivery domain of paper 000: domain file, generator and the paper suite."""

from pathlib import Path

from .generator import DeliveryProblem, generate

HERE = Path(__file__).parent
DOMAIN_FILE = HERE / "domain.pddl"
EXAMPLES = HERE / "examples"
SUITE_DIR = HERE / "suite"
RUNNING_EXAMPLE = EXAMPLES / "running_example.pddl"
STOCHASTIC_FILE = HERE / "stochastic.toml"
#: the hard tier's world (failure probabilities about 4x, heavier duration tails)
STOCHASTIC_HARD = HERE / "stochastic_hard.toml"


def resolve_stochastic(value, suite=None):
    """A ``stochastic=`` argument with ``"default"`` read as the suite's world: the hard
    tier's ``stochastic_hard.toml`` for ``suite="hard"``, else the domain's
    ``stochastic.toml``; anything else (a path, a StochasticModel, None) as given."""
    if isinstance(value, str) and value == "default":
        return STOCHASTIC_HARD if suite == "hard" else STOCHASTIC_FILE
    return value

__all__ = ["DOMAIN_FILE", "DeliveryProblem", "EXAMPLES", "RUNNING_EXAMPLE", "STOCHASTIC_FILE",
           "STOCHASTIC_HARD", "SUITE_DIR", "generate", "resolve_stochastic"]
