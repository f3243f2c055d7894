"""The mazes that ship with cellsynth: their names and their files' text.

Apart from the maze reader (:mod:`._load`), so that a command line can tell a bundled
maze's name from a scenario's, or name the closest of them, without loading the graph
library behind a :class:`~cellsynth.compiler.Maze`.
"""

from __future__ import annotations

from importlib import resources

__all__ = ["bundled_mazes", "bundled_text"]


def bundled_mazes() -> tuple[str, ...]:
    """Names of the mazes that ship with cellsynth.

    >>> bundled_mazes()
    ('circulatory', 'four-path', 'two-path', 'vascular')
    """
    folder = resources.files("cellsynth.compiler") / "mazes"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")))


def bundled_text(name: str) -> str:
    """The JSON text of the bundled maze ``name`` (one of :func:`bundled_mazes`)."""
    return (resources.files("cellsynth.compiler") / "mazes" / f"{name}.json").read_text()
