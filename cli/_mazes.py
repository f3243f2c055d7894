"""``cellsynth maze``: mazes a user has, generated as files in cellsynth's JSON format."""

from __future__ import annotations

import argparse
from typing import Any

from cellsynth import compiler

from ._options import count, output_file, wholes

__all__ = ["add_maze"]


def add_maze(maze: argparse.ArgumentParser) -> None:
    kinds = maze.add_subparsers(dest="kind", metavar="KIND", parser_class=type(maze))
    kinds.required = True
    tree = kinds.add_parser("vascular", help="arteries splitting DEPTH times, capillary beds, "
                            "veins merging back")
    tree.add_argument("depth", type=count())
    tree.add_argument("--branching", default="2",
                      help="branches per artery: one number, or one per level (2,3,2)")
    tree.add_argument("--p-lost", type=float, default=0.0,
                      help="loss probability in each capillary bed")
    network = kinds.add_parser("network", help="the paper's authors' random networks, drawn "
                               "as their code draws them (or a spine of forward links)")
    network.add_argument("nodes", type=count())
    network.add_argument("--family", choices=("authors", "spine"), default="authors",
                         help="authors: their create_graph, exactly, for numpy.random."
                              "seed(SEED); spine: a forward spine with --successors links a "
                              "node (default: authors)")
    network.add_argument("--successors", type=count(), default=None,
                         help="links a node draws, spine family only (default 2)")
    network.add_argument("--seed", type=count(0), default=0, help="seed of the draws")
    rand = kinds.add_parser("random", help="forward jumps and optional inner cycles")
    rand.add_argument("nodes", type=count())
    rand.add_argument("intersections", type=count(0))
    rand.add_argument("--seed", type=count(0), default=0, help="seed of the draws")
    rand.add_argument("--inner-cycles", type=count(0), default=0,
                      help="cycles that avoid start (cells caught in one are trapped)")
    rand.add_argument("--max-branches", type=count(), default=4,
                      help="most branches an intersection has")
    for parser in (tree, network, rand):
        parser.add_argument("--targets", default=None, help="default target nodes, "
                            "comma-separated")
        parser.add_argument("--name", default=None, help="the maze's name")
        parser.add_argument("-o", "--output", metavar="FILE", type=output_file, default=None,
                            help="write the maze here (default: standard output)")
        parser.set_defaults(handler=run_maze, json=None)


def _build(args: argparse.Namespace) -> compiler.Maze:
    if args.kind == "vascular":
        levels = wholes(args.branching, "--branching")
        branching = levels[0] if len(levels) == 1 else levels
        return compiler.vascular_tree(args.depth, branching, p_lost=args.p_lost)
    if args.kind == "network" and args.family == "authors":
        if args.successors is not None:
            raise compiler.MazeError("--successors shapes the spine family; the authors' networks "
                                     "draw their own links (give --family spine)")
        return compiler.authors_network(args.nodes, seed=args.seed)
    if args.kind == "network":
        return compiler.random_network(args.nodes, args.successors or 2, seed=args.seed)
    return compiler.random_maze(args.nodes, args.intersections, seed=args.seed,
                                inner_cycles=args.inner_cycles, max_branches=args.max_branches)


def run_maze(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth maze``."""
    maze = _build(args)
    if args.targets is not None:
        maze = maze.with_targets(t.strip() for t in args.targets.split(",") if t.strip())
    if args.name is not None:
        maze = maze.with_name(args.name)
    text = compiler.dump_maze_json(maze)
    cm = compiler.compile_maze(maze)
    data = {"maze": maze.name, "nodes": len(maze.nodes), "intersections": cm.I, "B": cm.B}
    if args.output is None:
        return text, data
    try:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text + "\n")
    except OSError as error:
        raise compiler.MazeError(f"Cannot write {str(args.output)!r}: {error.strerror}") from None
    return (f"Wrote maze {maze.name!r} to {args.output}: {len(maze.nodes)} nodes, "
            f"{cm.I} intersections, B = {cm.B}"), data
