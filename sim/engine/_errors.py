"""The simulation engine's errors."""

from cellsynth.compiler import CellsynthError

__all__ = ["ScenarioError", "ClusterError"]


class ScenarioError(CellsynthError):
    """A simulation scenario, its parameters or a backend's inputs are invalid."""


class ClusterError(CellsynthError):
    """A distributed run cannot start or go on: no cluster at an address, a worker lost,
    a checkpoint folder of another run."""
