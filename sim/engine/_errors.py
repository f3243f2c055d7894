"""The simulation engine's error."""

from cellsynth.compiler import CellsynthError

__all__ = ["ScenarioError"]


class ScenarioError(CellsynthError):
    """A simulation scenario, its parameters or a backend's inputs are invalid."""
