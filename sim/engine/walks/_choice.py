"""Which way of walking a run takes (:data:`~._protocol.WALKS`), and the walks' caches."""

from __future__ import annotations

from cellsynth.compiler import CompiledMaze

from .._errors import ScenarioError
from ._nodes import NodeWalks, clear_arrays, maze_arrays
from ._paths import PATH_WALKS, PathWalks, clear_paths, paths_for
from ._protocol import WALKS, Walks
from ._tables import TABLE_POLICIES, TableWalks, WalkTables, clear_tables, tables_for

__all__ = ["walks_for", "auto_walks", "check_walks", "clear_walk_caches", "no_paths"]


def auto_walks(compiled: CompiledMaze) -> str:
    """How ``walks = "auto"`` makes ``compiled``'s walks: ``tables`` for a maze of at most
    :data:`~._tables.TABLE_POLICIES` policies, else ``paths`` where the compiler listed a
    tree of walks (:func:`~._paths.paths_for`), else ``nodes``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> auto_walks(compile_maze(load_maze("circulatory"))), auto_walks(
    ...     compile_maze(load_maze("vascular")))
    ('tables', 'paths')
    """
    if compiled.counts.total_policies <= TABLE_POLICIES:
        return "tables"
    return "paths" if paths_for(compiled) is not None else "nodes"


def check_walks(walks: str) -> str:
    """``walks`` itself when it is one of :data:`~._protocol.WALKS`; raises otherwise."""
    if walks not in WALKS:
        raise ScenarioError(f"Walks {walks!r} is not one of {', '.join(WALKS)}")
    return walks


def walks_for(compiled: CompiledMaze, credit: str, walks: str = "auto",
              tables: WalkTables | None = None) -> Walks:
    """The way of walking of a run under credit rule ``credit``: by ``tables`` when they
    are given, else as ``walks`` says (``auto``: :func:`auto_walks`).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> walks_for(compile_maze(load_maze("circulatory")), "scope", "nodes").kind
    'nodes'
    """
    kind = auto_walks(compiled) if check_walks(walks) == "auto" else walks
    if tables is not None or kind == "tables":
        return TableWalks(compiled, tables_for(compiled, credit, tables))
    if kind == "nodes":
        return NodeWalks(compiled, credit)
    paths = paths_for(compiled)
    if paths is None:
        raise ScenarioError(f"Maze {compiled.maze.name!r} {no_paths(compiled)}. "
                            f"Use walks 'nodes'")
    return PathWalks(compiled, paths, maze_arrays(compiled, credit))


def no_paths(compiled: CompiledMaze) -> str | None:
    """Why the cells of ``compiled`` cannot walk by path ("has 1494 walks; …", to follow
    the maze's name), or None where they can."""
    if paths_for(compiled) is not None:
        return None
    listed = len(compiled.loops) + len(compiled.trapped)
    return (f"has {listed} walks; runs number at most {PATH_WALKS} by path"
            if compiled.listing_complete else
            f"has more walks than the {listed} its compilation listed")


def clear_walk_caches() -> None:
    """Forget the walk tables, trees and maze arrays built so far (each is built once per
    compiled maze, and held only while the maze is)."""
    clear_tables()
    clear_paths()
    clear_arrays()
