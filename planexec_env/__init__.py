"""planexec: robust execution of temporal plans as Gymnasium and PettingZoo environments."""

__version__ = "0.1.0"
