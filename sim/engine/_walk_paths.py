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
integer arrays (ppsim-style): ``inter[t]`` the intersection tree node t asks (row k − 1 of
the codes), ``child[t, x]`` where code x leads, for every code the ``direction`` port can
show (leaves lead to themselves), and ``walk_of[t]`` a leaf's walk. :func:`descend` then
gives every cell its walk index in compiled code, the tree's depth steps a cell, every
cell of a block a step at a time (so their chains of look-ups overlap), blocks on
several threads.

A walk's facts for one loop's targets (survival, each slot's detection and credit set) are
those of any cell that takes it: :meth:`WalkPaths.codes` holds one such policy a walk
(its choices, every other intersection 0), walked node by node (:mod:`._walker`) as the
cells would be. So a run's draws see the same thresholds and sets, to the bit, as walking
every cell node by node; only the cost differs: cells × the tree's depth look-ups, not
cells × walk length steps.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze

from ._jit import jit
from ._state import state_dtype
from ._walk_tables import TABLE_POLICIES

__all__ = ["WalkPaths", "walk_paths", "paths_for", "auto_walks", "descend", "PATH_WALKS"]

#: Walks a maze may have for runs to number them by path (at most the compiler's listing,
#: 1 024 walks by default); past it, or where the listing is incomplete, cells walk node by
#: node.
PATH_WALKS = 1 << 16


@dataclass(frozen=True)
class WalkPaths:
    """A maze's walks as a decision tree over intersections (see the module docstring):
    ``inter`` (T,), ``child`` (T, C) and ``walk_of`` (T,) over its T tree nodes (node 0
    the root), ``depth`` the most decisions a walk takes, and ``codes`` (I, K): column w
    a policy's codes that take walk w."""

    inter: np.ndarray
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
    >>> paths.walks, paths.depth, paths.inter[:2].tolist()
    (28, 2, [0, 1])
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
    # A leaf asks row 0 (any row: it leads to itself); no intersection at all, no rows.
    inter = np.array([max(k - 1, 0) for k in asked], dtype=np.int64)
    return WalkPaths(inter, child, np.array(leaf, dtype=np.int64), depth, codes)


#: Paths built so far, by compiled maze (held weakly): None where it has none.
_BUILT: weakref.WeakKeyDictionary[CompiledMaze, WalkPaths | None] = weakref.WeakKeyDictionary()


def paths_for(compiled: CompiledMaze) -> WalkPaths | None:
    """:func:`walk_paths` of ``compiled``, built once per compiled maze (a study runs many
    ensembles of one maze)."""
    if compiled not in _BUILT:
        _BUILT[compiled] = walk_paths(compiled)
    return _BUILT[compiled]


def auto_walks(compiled: CompiledMaze) -> str:
    """How ``walks = "auto"`` makes ``compiled``'s walks: ``tables`` for a maze of at most
    :data:`~._walk_tables.TABLE_POLICIES` policies, else ``paths`` where it has a tree of
    walks (:func:`paths_for`), else ``nodes``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> auto_walks(compile_maze(load_maze("circulatory"))), auto_walks(
    ...     compile_maze(load_maze("vascular")))
    ('tables', 'paths')
    """
    if compiled.counts.total_policies <= TABLE_POLICIES:
        return "tables"
    return "paths" if paths_for(compiled) is not None else "nodes"


def descend(paths: WalkPaths, codes: np.ndarray) -> np.ndarray:
    """Every cell's walk index from its codes ``codes`` (I, M), row k − 1 the cell's
    ``direction(k)``: unsigned, in the narrowest type that numbers the walks.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> paths = walk_paths(compile_maze(load_maze("four-path")))
    >>> descend(paths, np.array([[3, 0, 2]], dtype=np.uint8)).tolist()
    [3, 0, 2]
    """
    M = codes.shape[1]
    out = np.zeros(M, dtype=state_dtype(max(1, (paths.walks - 1).bit_length())))
    if paths.depth and M:
        if _descend(codes, paths.inter, paths.child, paths.walk_of, paths.depth, out):
            raise ValueError(f"A direction answered a branch code past the port's "
                             f"{paths.child.shape[1]} codes")
    elif M:
        out[:] = paths.walk_of[0]
    return out


#: Cells per block of :func:`descend` (their tree nodes and walk indices stay in L1).
_CELLS = 1 << 11


@jit(parallel=True)
def _descend(codes, inter, child, walk_of, depth, out):  # pragma: no cover
    # Whether a code lay past the table (every such code is read as the last one).
    M = len(out)
    blocks = (M + _CELLS - 1) // _CELLS
    over = np.zeros(blocks, dtype=np.bool_)
    for blk in numba.prange(blocks):
        lo = blk * _CELLS
        over[blk] = _descend_block(codes, inter, child, walk_of, depth, lo,
                                   out[lo:min(M, lo + _CELLS)])
    return over.any()


@jit()
def _descend_block(codes, inter, child, walk_of, depth, lo, out):  # pragma: no cover
    # A step of every cell of the block at a time: the cells' chains of look-ups overlap.
    # Branch-free: a walk that has ended sits on its leaf, which leads to itself.
    n, C = len(out), np.uint64(child.shape[1])
    t = np.zeros(n, dtype=np.int32)
    top = np.uint64(0)                                # the largest code read
    for _ in range(depth):
        for c in range(n):
            u = t[c]
            x = np.uint64(codes[inter[u], lo + c])    # a negative code wraps past C
            top = max(top, x)
            t[c] = child[u, min(x, C - np.uint64(1))]
    for c in range(n):
        out[c] = walk_of[t[c]]
    return top >= C
