"""Walks by path: a maze's distinct walks numbered by the branches they take, for mazes
whose policies are too many to tabulate but whose walks are few.

A cell's walk depends only on the codes its ``direction`` output shows at the
intersections the walk visits, each once: after a branch the walk is determined up to the
next intersection it has not visited, or back at start, or (a node reached twice) trapped.
So the walks form a **decision tree**: a node of it is an intersection k, asked at that
point of every walk through it, and its P_k children are the walks' continuations by code
mod P_k; each leaf is one walk. A vascular tree of 29 intersections has 2^30 policies
but 32 walks, one of 304 intersections 480.

The walks are the compiler's listing (:attr:`CompiledMaze.loops` and ``trapped``, each
with its (intersection, code) ``choices``); :func:`walk_paths` only records them as
integer arrays (ppsim-style): ``region[t]`` the intersection tree node t asks (0 at a
leaf), ``child[t, x]`` where code x leads, for every code the ``direction`` port can show
(leaves lead to themselves), and ``walk_of[t]`` a leaf's walk. :func:`descend` then takes
every cell down the tree as a cell takes its walk: at each of the tree's depth steps,
every cell's logic is asked once, with its ``region`` the intersection it is at
(``direction`` with one region a cell), so a loop asks the depth of the tree, not every
intersection.

A walk's facts for one loop's targets (survival, each slot's detection and credit set) are
those of any cell that takes it: :attr:`WalkPaths.codes` holds one such policy a walk
(its choices, every other intersection 0), walked node by node (:mod:`._nodes`) as the
cells would be. So a run's draws see the same thresholds and sets, to the bit, as walking
every cell node by node; only the cost differs: cells × the tree's depth look-ups, not
cells × walk length steps.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId

from .._execution import shares
from .._jit import jit, shared
from ..state._layout import StateLayout, state_dtype
from ._nodes import MazeArrays, walk_cells, walk_thresholds
from ._protocol import Conditions, Direction, Walked, WalkFacts, prepared, thresholds

__all__ = ["WalkPaths", "walk_paths", "paths_for", "clear_paths", "descend", "PathWalks",
           "PATH_WALKS"]

#: Walks a maze may have for runs to number them by path (at most the compiler's listing,
#: 1 024 walks by default); past it, or where the listing is incomplete, cells walk node by
#: node.
PATH_WALKS = 1 << 16


@dataclass(frozen=True)
class WalkPaths:
    """A maze's walks as a decision tree over intersections (see the module docstring):
    ``region`` (T,) the intersection tree node t asks (its number, 0 at a leaf), ``child``
    (T, C) where each code leads, ``walk_of`` (T,) a leaf's walk over its T tree nodes
    (node 0 the root), ``depth`` the most decisions a walk takes, and ``codes`` (I, K):
    column w a policy's codes that take walk w."""

    region: np.ndarray
    child: np.ndarray
    walk_of: np.ndarray
    depth: int
    codes: np.ndarray

    @property
    def walks(self) -> int:
        """Number of walks, K."""
        return self.codes.shape[1]


def walk_paths(compiled: CompiledMaze, limit: int | None = None) -> WalkPaths | None:
    """The decision tree of ``compiled``'s walks, or None where the compiler's listing of
    them is incomplete or longer than ``limit`` (default :data:`PATH_WALKS`).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> paths = walk_paths(compile_maze(load_maze("circulatory")))
    >>> paths.walks, paths.depth, paths.region[:2].tolist()
    (28, 2, [1, 2])
    """
    walks = compiled.loops + compiled.trapped
    if not compiled.listing_complete or len(walks) > (PATH_WALKS if limit is None else limit):
        return None
    I = compiled.I
    radix = [i.P for i in compiled.intersections]
    # Tree node -> intersection asked (0: a leaf) and children by code mod P.
    asked: list[int] = [0]
    children: list[list[int]] = [[]]
    leaf: list[int] = [-1]
    # A walk's codes are branch numbers, below the widest intersection's P.
    codes = np.zeros((I, len(walks)), dtype=state_dtype(
        max(1, (max(radix, default=2) - 1).bit_length())))
    for w, walk in enumerate(walks):
        t = 0
        for k, code in walk.choices:
            if asked[t] == 0:
                if leaf[t] >= 0 or children[t]:
                    return None            # a walk's prefix ends another: not a listing
                asked[t], children[t] = k, [-1] * radix[k - 1]
            elif asked[t] != k:
                return None
            codes[k - 1, w] = code
            if children[t][code] < 0:
                children[t][code] = len(asked)
                asked.append(0)
                children.append([])
                leaf.append(-1)
            t = children[t][code]
        if asked[t] or leaf[t] >= 0:
            return None                    # two walks with the same choices
        leaf[t] = w
    if any(-1 in c for c in children):
        return None                        # a branch no listed walk takes
    depth = max((len(walk.choices) for walk in walks), default=0)
    return _tables(compiled, asked, children, leaf, codes, depth)


def _tables(compiled: CompiledMaze, asked: list[int], children: list[list[int]],
            leaf: list[int], codes: np.ndarray, depth: int) -> WalkPaths:
    # Every code the direction port can show, each taken mod P at its tree node.
    C = max(1 << (compiled.direction_bits if compiled.I else 0),
            max((len(c) for c in children), default=1))
    T = len(asked)
    child = np.empty((T, C), dtype=np.int32)
    for t, branches in enumerate(children):
        child[t] = np.array(branches)[np.arange(C) % len(branches)] if branches else t
    region = np.array(asked, dtype=state_dtype(max(1, compiled.I.bit_length())))
    return WalkPaths(region, child, np.array(leaf, dtype=np.int64), depth, codes)


#: Paths built so far, by compiled maze (held weakly): None where it has none.
_BUILT: weakref.WeakKeyDictionary[CompiledMaze, WalkPaths | None] = weakref.WeakKeyDictionary()


def clear_paths() -> None:
    """Forget the trees of walks built so far."""
    _BUILT.clear()


def paths_for(compiled: CompiledMaze) -> WalkPaths | None:
    """:func:`walk_paths` of ``compiled``, built once per compiled maze (a study runs many
    ensembles of one maze)."""
    if compiled not in _BUILT:
        _BUILT[compiled] = walk_paths(compiled)
    return _BUILT[compiled]


def descend(paths: WalkPaths, direction: Direction, cells: int) -> np.ndarray:
    """Every cell's walk index, as cells take their walks: at each step of the tree's
    depth every cell's ``region`` is driven to the intersection its tree node asks (0 at a
    leaf, whose every code leads to itself) and its code taken to the child it names. (M,)
    unsigned, in the narrowest type that numbers the walks.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> paths = walk_paths(compile_maze(load_maze("four-path")))
    >>> descend(paths, lambda region: np.array([3, 0, 2], np.uint8) * (region > 0), 3).tolist()
    [3, 0, 2]
    """
    out = np.zeros(cells, dtype=state_dtype(max(1, (paths.walks - 1).bit_length())))
    node = np.zeros(cells, dtype=np.int32)
    region = np.full(cells, paths.region[0], dtype=paths.region.dtype)
    for depth in range(paths.depth):
        # Every cell at the root asks one intersection: the query with one region for all.
        ask = int(paths.region[0]) if depth == 0 else region
        codes = np.ascontiguousarray(direction(ask))
        if codes.dtype.kind != "u":
            if codes.size and int(codes.min()) < 0:
                raise ValueError("A direction answered a negative branch code")
            codes = codes.astype(np.uint64)
        if _step(node, codes, paths.child, paths.region, region, shares(cells, _CELLS)):
            raise ValueError(f"A direction answered a branch code past the port's "
                             f"{paths.child.shape[1]} codes")
    _leaves(node, paths.walk_of, out)
    return out


#: Cells per block of :func:`descend`'s steps.
_CELLS = 1 << 14


@shared
def _step(node, codes, child, asks, region, parts):  # pragma: no cover
    """Every cell's tree node to the child its code names, and its region to the
    intersection that node asks; whether a code lay past the table (every such code is
    read as the last one)."""
    M = len(node)
    blocks = (M + _CELLS - 1) // _CELLS
    over = np.zeros(parts, dtype=np.bool_)
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            lo, hi = blk * _CELLS, min(M, (blk + 1) * _CELLS)
            over[f] |= _step_block(node[lo:hi], codes[lo:hi], child, asks, region[lo:hi])
    return over.any()


@jit()
def _step_block(node, codes, child, asks, region):  # pragma: no cover
    C = np.uint64(child.shape[1])
    top = np.uint64(0)
    for c in range(len(node)):
        x = np.uint64(codes[c])
        top = max(top, x)
        t = child[node[c], min(x, C - np.uint64(1))]
        node[c] = t
        region[c] = asks[t]
    return top >= C


@jit()
def _leaves(node, walk_of, out):  # pragma: no cover
    for c in range(len(node)):
        out[c] = walk_of[node[c]]


class PathWalks:
    """Walks by path (see the module docstring): every cell descends the walks' decision
    tree (:func:`descend`), and each walk's facts are those of one policy that takes it,
    walked node by node once (:func:`~._nodes.walk_thresholds`) while a run's targets and
    probabilities hold.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from ._nodes import maze_arrays
    >>> cm = compile_maze(load_maze("vascular"))
    >>> walks = PathWalks(cm, paths_for(cm), maze_arrays(cm))
    >>> walks.kind, walks.slots, walks.paths.walks
    ('paths', 7, 32)
    """

    kind = "paths"

    def __init__(self, compiled: CompiledMaze, paths: WalkPaths, arrays: MazeArrays) -> None:
        self.compiled, self.paths, self.arrays = compiled, paths, arrays
        self.slots = arrays.slots
        self._layout = StateLayout(compiled)
        self._kept: tuple[Conditions, Any] | None = None

    def _policy(self, region: np.ndarray | int) -> np.ndarray:
        # The direction of the walks' own policies, one a walk: column w takes walk w.
        return self.paths.codes[int(region) - 1]

    def walked(self, direction: Direction, cells: int, now: Conditions) -> Walked:
        if self._kept is None or self._kept[0] != now:
            hit, miss = thresholds(np.array([1.0 - now.p_fn, now.p_fp])).tolist()
            ex = walk_thresholds(self.arrays, self._policy, self.paths.walks, now.targets,
                                 hit, miss, 1.0 - now.p_lost)
            self._kept = now, prepared(self._layout, ex.survive, ex.detect, ex.credit,
                                       ex.masks)
        return Walked(descend(self.paths, direction, cells), *self._kept[1])

    def facts(self, direction: Direction, cells: int, targets: Sequence[NodeId],
              p_fp: float, p_fn: float) -> WalkFacts:
        walk = descend(self.paths, direction, cells)
        ex = walk_cells(self.arrays, self._policy, self.paths.walks, targets, p_fp, p_fn)
        return WalkFacts(ex.survive[walk], np.take(ex.detect, walk, axis=0),
                         np.take(ex.credit, walk, axis=0), ex.masks)
