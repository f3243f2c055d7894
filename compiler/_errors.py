"""The project's base error, and the compiler's own.

Every error cellsynth raises on bad user input or a failed tool derives from
:class:`CellsynthError`; the command line turns any of them into a one-line
message and exit status 2. Anything else escaping the command line is an
internal failure (exit status 1). Each layer defines its own subclasses:
:class:`MazeError` here, ``SynthesisError`` and ``EquivalenceError`` in
:mod:`cellsynth.hdl`, ``ScenarioError`` in :mod:`cellsynth.sim`.
"""

__all__ = ["CellsynthError", "MazeError"]


class CellsynthError(Exception):
    """Base class of every error cellsynth raises on bad input or a failed tool."""


class MazeError(CellsynthError):
    """A maze file cannot be read, or the maze it describes is not a valid cyclic maze.

    The message names the node, edge or field at fault, or the line and column
    of malformed JSON.
    """
