"""The project's error hierarchy.

Every error that cellsynth raises on bad user input derives from
:class:`CellsynthError`; the command line turns any of them into a one-line
message and exit status 2. Anything else escaping the command line is an
internal failure (exit status 1).
"""

__all__ = [
    "CellsynthError",
    "MazeError",
    "ScenarioError",
    "SynthesisError",
    "EquivalenceError",
]


class CellsynthError(Exception):
    """Base class of every error cellsynth raises on bad input or a failed tool."""


class MazeError(CellsynthError):
    """A maze file cannot be read, or the maze it describes is not a valid cyclic maze.

    The message names the node, edge or field at fault, or the line and column
    of malformed JSON.
    """


class ScenarioError(CellsynthError):
    """A simulation scenario or its parameters are invalid."""


class SynthesisError(CellsynthError):
    """Yosys could not be run, or it rejected the design; carries Yosys' own message."""


class EquivalenceError(SynthesisError):
    """The gate netlist could not be proved equivalent to the Amaranth design."""
