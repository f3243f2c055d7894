"""Dense integer tables of a maze's walks, compiled once per simulation (ppsim-style).

A cell's walk depends only on the branch codes its ``direction`` output shows
in each region, taken mod P_i. The codes are packed into one mixed-radix
*walk index* j = Σ_k c_k · W_k (W_k = Π_{i>k} P_i); :meth:`WalkTables.raw_index`
maps the raw codes, packed as a policy word, to j. Every per-walk fact a
simulator needs is an array over j:

- ``survive[j]``: probability of not being lost at the nodes walk j enters,
  Π (1 − p_lost(node)); 0 for a trapped walk (docs/mazes.md: lost in that loop);
- ``visits[j, k−1]``: walk j passes through region k;
- ``region_nodes[j][k−1]``: the nodes walk j enters in region k, from which
  :meth:`WalkTables.detect_probability` builds the per-target-set table of
  P(detect in region k) = 1 − p_fn if a target is among them, else p_fp (0 for
  a region not visited).

The graph reasoning stays in the compiler (:meth:`CompiledMaze.walk`); these
tables only record its answers as integers and floats.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId

from ._errors import ScenarioError

__all__ = ["WalkTables", "walk_tables", "MAX_WALK_INDEX"]

#: Simulators tabulate every valid policy; past this many the tables would not fit.
MAX_WALK_INDEX = 1 << 20


@dataclass(frozen=True)
class WalkTables:
    """Per-walk-index arrays for one compiled maze (see the module docstring)."""

    radix: np.ndarray          # P_k per intersection
    weights: np.ndarray        # W_k per intersection
    survive: np.ndarray        # float64, per walk index
    visits: np.ndarray         # bool, (walks, I)
    edges: tuple[tuple[tuple[NodeId, NodeId, int], ...], ...]   # per walk: (u, v, code) taken
    region_nodes: tuple[tuple[frozenset, ...], ...]

    @property
    def walks(self) -> int:
        """Number of walk indices, Π P_i."""
        return len(self.survive)

    def raw_index(self, layout) -> np.ndarray:
        """Walk index of every policy word (fields read raw, each code taken mod P_k)."""
        words = np.arange(1 << int(sum(layout.widths)), dtype=np.int64)
        j = np.zeros_like(words)
        for k, (shift, width) in enumerate(zip(layout.shifts, layout.widths)):
            code = (words >> (shift - layout.I)) & ((1 << width) - 1)
            j += (code % int(self.radix[k])) * int(self.weights[k])
        return j

    def detect_probability(self, targets: Sequence[NodeId], p_fp: float,
                           p_fn: float) -> np.ndarray:
        """P(detect in region k) per walk index, shape (walks, I), float64."""
        wanted = frozenset(targets)
        hit = np.array([[bool(nodes & wanted) for nodes in walk] for walk in self.region_nodes],
                       dtype=bool).reshape(self.walks, len(self.radix))
        return np.where(self.visits, np.where(hit, 1.0 - p_fn, p_fp), 0.0)


def walk_tables(compiled: CompiledMaze) -> WalkTables:
    """Tabulate every walk of ``compiled`` by walk index.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> t = walk_tables(compile_maze(load_maze("four-path")))
    >>> t.walks, t.survive.tolist()
    (4, [1.0, 1.0, 0.5, 1.0])
    """
    radix = [i.P for i in compiled.intersections]
    total = math.prod(radix)
    if total > MAX_WALK_INDEX:
        raise ScenarioError(f"Maze {compiled.maze.name!r} has {total} policies; simulation "
                            f"tabulates at most {MAX_WALK_INDEX}")
    weights = [math.prod(radix[k + 1:]) for k in range(len(radix))]
    p_lost = dict(zip(compiled.maze.nodes, compiled.maze.p_lost))
    survive, visits, edges, region_nodes = [], [], [], []
    for j in range(total):
        codes = [(j // w) % p for w, p in zip(weights, radix)]
        walk = compiled.walk(compiled.policy_word(codes))
        survive.append(0.0 if walk.trapped else math.prod(1.0 - p_lost[n] for n in walk.nodes))
        visits.append([k in walk.visited_regions() for k in range(1, len(radix) + 1)])
        region_nodes.append(tuple(frozenset(walk.nodes_in_region(k))
                                  for k in range(1, len(radix) + 1)))
        edges.append(compiled.edges(walk))
    return WalkTables(np.array(radix, dtype=np.int64), np.array(weights, dtype=np.int64),
                      np.array(survive), np.array(visits, dtype=bool).reshape(total, len(radix)),
                      tuple(edges), tuple(region_nodes))
