"""Dense integer tables of a maze's walks, compiled once per simulation (ppsim-style).

A cell's walk depends only on the branch codes its ``direction`` output shows
in each region, taken mod P_i. The codes are packed into one mixed-radix
*walk index* j = Σ_k c_k · W_k (W_k = Π_{i>k} P_i); :meth:`WalkTables.raw_index`
maps the raw codes, packed as a policy word, to j. Every per-walk fact a
simulator needs is an array over j:

- ``survive[j]``: probability of not being lost at the nodes walk j enters,
  Π (1 − p_lost(node)); 0 for a trapped walk (docs/mazes.md: lost in that loop);
- ``region_nodes[j][k−1]``: the nodes walk j enters in region k (which walks pass
  a target);
- the detection **slots** of walk j, one per segment with a non-empty credit
  set (docs/mazes.md): ``slot_credit[j, s]`` is slot s's credit set as a mask
  laid out as the success bits (0: no such slot), ``slot_nodes[j][s]`` its
  nodes. Under ``credit = "region"`` slot k−1 is region k, so a run draws
  exactly as before the credit rule existed; under ``scope`` the slots are the
  walk's credited segments in order. Every walk has :attr:`WalkTables.slots`
  slots, so a run's draws have a shape fixed by the maze.
  :meth:`WalkTables.detect_probability` gives P(detect in slot s) = 1 − p_fn if
  a target is among its nodes, else p_fp (0 for an absent slot), and
  :meth:`WalkTables.success_probability` P(success bit k set after the walk).

The graph reasoning stays in the compiler (:meth:`CompiledMaze.walk`,
:meth:`CompiledMaze.segments`); these tables only record its answers as
integers and floats.
"""

from __future__ import annotations

import functools
import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId, Walk, check_credit

from .._errors import ScenarioError
from .._execution import shares
from .._jit import jit, shared
from ..state._layout import StateLayout, state_dtype
from ._protocol import Conditions, Direction, Walked, WalkFacts, prepared, thresholds

__all__ = ["WalkTables", "walk_tables", "tables_for", "clear_tables", "TableWalks",
           "MAX_WALK_INDEX", "TABLE_POLICIES"]

#: Simulators tabulate every valid policy; past this many the tables would not fit.
MAX_WALK_INDEX = 1 << 20
#: Runs tabulate walks up to this many policies (Π P_i); past it cells walk node by node.
TABLE_POLICIES = 1 << 12


@dataclass(frozen=True)
class WalkTables:
    """Per-walk-index arrays for one compiled maze and credit rule (see the module
    docstring)."""

    credit: str
    radix: np.ndarray          # P_k per intersection
    weights: np.ndarray        # W_k per intersection
    survive: np.ndarray        # float64, per walk index
    edges: tuple[tuple[tuple[NodeId, NodeId, int], ...], ...]   # per walk: (u, v, code) taken
    region_nodes: tuple[tuple[frozenset[NodeId], ...], ...]
    slot_credit: np.ndarray    # int64, (walks, slots): credit masks, success layout
    slot_nodes: tuple[tuple[frozenset[NodeId], ...], ...]

    @property
    def walks(self) -> int:
        """Number of walk indices, Π P_i."""
        return len(self.survive)

    @property
    def slots(self) -> int:
        """Detection slots per walk (the most credited segments any walk has)."""
        return self.slot_credit.shape[1]

    def index(self, codes: np.ndarray) -> np.ndarray:
        """Walk index of cells whose ``direction`` codes are ``codes`` (M, I), each taken
        mod P_k."""
        codes = np.asarray(codes, dtype=np.int64)
        return ((codes % self.radix) * self.weights).sum(axis=1)

    def raw_index(self, layout: StateLayout) -> np.ndarray:
        """Walk index of every policy word (fields read raw, each code taken mod P_k)."""
        words = np.arange(1 << int(sum(layout.widths)), dtype=np.int64)
        j = np.zeros_like(words)
        for k, (shift, width) in enumerate(zip(layout.shifts, layout.widths)):
            code = (words >> (shift - layout.S)) & ((1 << width) - 1)
            j += (code % int(self.radix[k])) * int(self.weights[k])
        return j

    def detect_probability(self, targets: Sequence[NodeId], p_fp: float,
                           p_fn: float) -> np.ndarray:
        """P(detect in slot s) per walk index, shape (walks, slots), float64."""
        wanted = frozenset(targets)
        hit = np.array([[bool(nodes & wanted) for nodes in walk] for walk in self.slot_nodes],
                       dtype=bool).reshape(self.walks, self.slots)
        return np.where(self.slot_credit != 0, np.where(hit, 1.0 - p_fn, p_fp), 0.0)

    def detect_table(self, targets: Sequence[NodeId], p_fp: float, p_fn: float) -> np.ndarray:
        """:meth:`detect_probability`, kept while a run asks for the same targets."""
        key = (tuple(targets), p_fp, p_fn)
        if key not in self._detect:          # a run asks again every loop its targets hold
            self._detect.clear()
            self._detect[key] = self.detect_probability(targets, p_fp, p_fn)
        return self._detect[key]

    def execution(self, walk: np.ndarray, targets: Sequence[NodeId], p_fp: float,
                  p_fn: float) -> WalkFacts:
        """The :class:`~._protocol.WalkFacts` of cells whose walk indices are ``walk``."""
        masks, index = self.credit_sets
        # np.take gathers rows several times faster than fancy indexing does.
        detect = np.take(self.detect_table(targets, p_fp, p_fn), walk, axis=0)
        return WalkFacts(self.survive[walk], detect, np.take(index, walk, axis=0), masks)

    @functools.cached_property
    def _detect(self) -> dict[tuple, np.ndarray]:
        return {}

    @functools.cached_property
    def credit_sets(self) -> tuple[np.ndarray, np.ndarray]:
        """The distinct credit masks as (K, I) bool rows (row 0 empty) and every slot's
        row index, (walks, slots) int64."""
        I = len(self.radix)
        values, index = np.unique(np.concatenate([[0], self.slot_credit.ravel()]),
                                  return_inverse=True)
        masks = (values[:, None] >> (I - 1 - np.arange(I))) & 1 == 1
        return masks, index.ravel()[1:].reshape(self.slot_credit.shape).astype(np.int64)

    def success_probability(self, targets: Sequence[NodeId], p_fp: float,
                            p_fn: float) -> np.ndarray:
        """P(success bit k set by the walk) per walk index, shape (walks, I): slots draw
        independently, and a bit is set when any slot crediting it detects."""
        p = self.detect_probability(targets, p_fp, p_fn)
        I = len(self.radix)
        miss = np.ones((self.walks, I))
        for k in range(I):
            credits = (self.slot_credit >> (I - 1 - k)) & 1 == 1
            miss[:, k] = np.where(credits, 1.0 - p, 1.0).prod(axis=1)
        return 1.0 - miss


def _slots(compiled: CompiledMaze, walk: Walk, credit: str) -> list[tuple[int, frozenset]]:
    """(credit mask, nodes) per detection slot of ``walk``."""
    I = compiled.I
    if credit == "region":
        mask = [0] * I
        nodes: list[frozenset[NodeId]] = [frozenset()] * I
        for segment in compiled.segments(walk, "region"):
            for k in segment.credit:
                mask[k - 1], nodes[k - 1] = 1 << (I - k), frozenset(segment.nodes)
        return list(zip(mask, nodes))
    return [(sum(1 << (I - k) for k in s.credit), frozenset(s.nodes))
            for s in compiled.segments(walk, "scope") if s.credit]


def walk_tables(compiled: CompiledMaze, credit: str = "scope") -> WalkTables:
    """Tabulate every walk of ``compiled`` by walk index, with its slots under ``credit``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> t = walk_tables(compile_maze(load_maze("four-path")))
    >>> t.walks, t.survive.tolist(), t.slots
    (4, [1.0, 1.0, 0.5, 1.0], 1)
    """
    check_credit(credit)
    radix = [i.P for i in compiled.intersections]
    total = math.prod(radix)
    if total > MAX_WALK_INDEX:
        raise ScenarioError(f"Maze {compiled.maze.name!r} has {total} policies; simulation "
                            f"tabulates at most {MAX_WALK_INDEX}")
    weights = [math.prod(radix[k + 1:]) for k in range(len(radix))]
    p_lost = dict(zip(compiled.maze.nodes, compiled.maze.p_lost))
    survive, edges, region_nodes, slots = [], [], [], []
    for j in range(total):
        codes = [(j // w) % p for w, p in zip(weights, radix)]
        walk = compiled.walk(compiled.policy_word(codes))
        survive.append(0.0 if walk.trapped else math.prod(1.0 - p_lost[n] for n in walk.nodes))
        region_nodes.append(tuple(frozenset(walk.nodes_in_region(k))
                                  for k in range(1, len(radix) + 1)))
        edges.append(compiled.edges(walk))
        slots.append(_slots(compiled, walk, credit))
    width = max(len(s) for s in slots)
    masks = np.zeros((total, width), dtype=np.int64)
    nodes = []
    for j, walk_slots in enumerate(slots):
        masks[j, :len(walk_slots)] = [m for m, _ in walk_slots]
        padded = [n for _, n in walk_slots] + [frozenset()] * (width - len(walk_slots))
        nodes.append(tuple(padded))
    return WalkTables(credit, np.array(radix, dtype=np.int64),
                      np.array(weights, dtype=np.int64), np.array(survive), tuple(edges),
                      tuple(region_nodes), masks, tuple(nodes))


#: Tables built so far, by compiled maze (held weakly) and rule.
_BUILT: weakref.WeakKeyDictionary[CompiledMaze, dict[str, WalkTables]] = (
    weakref.WeakKeyDictionary())


def clear_tables() -> None:
    """Forget the walk tables built so far."""
    _BUILT.clear()


def tables_for(compiled: CompiledMaze, credit: str, tables: WalkTables | None) -> WalkTables:
    """``tables`` when given (checked to be built for ``credit``), else the maze's own,
    built once per compiled maze and rule (a study runs many small ensembles of one maze,
    and building the tables can cost more than such a run)."""
    if tables is None:
        built = _BUILT.setdefault(compiled, {})
        if credit not in built:
            built[credit] = walk_tables(compiled, credit)
        return built[credit]
    if tables.credit != credit:
        raise ScenarioError(f"The walk tables were built for credit {tables.credit!r}, the "
                            f"run asks for {credit!r}")
    return tables


class TableWalks:
    """Walks looked up in a maze's :class:`WalkTables`: every cell's walk index
    j = Σ (code_k mod P_k) · W_k from one ``direction`` query per intersection, every cell
    at once (a byte a cell and query for most mazes), and the walks' facts from the tables,
    made once while a run's targets and probabilities hold.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("four-path"))
    >>> walks = TableWalks(cm, walk_tables(cm))
    >>> walked = walks.walked(lambda k: np.array([1, 2], np.uint8), 2,
    ...                       Conditions(("T",), 0.1, 0.1, 0.0))
    >>> walked.walk.tolist(), walks.slots
    ([1, 2], 1)
    """

    kind = "tables"

    def __init__(self, compiled: CompiledMaze, tables: WalkTables) -> None:
        self.compiled, self.tables, self.slots = compiled, tables, tables.slots
        self._layout = StateLayout(compiled)
        # (I, codes): what each value of the direction output adds to the walk index at
        # intersection k, in the index's type.
        codes = np.arange(1 << compiled.direction_bits)
        self._shares = np.array([(codes % tables.radix[k]) * tables.weights[k]
                                 for k in range(compiled.I)],
                                dtype=state_dtype(max(1, (tables.walks - 1).bit_length()))
                                ).reshape(compiled.I, len(codes))
        self._kept: tuple[Conditions, Any] | None = None

    def walked(self, direction: Direction, cells: int, now: Conditions) -> Walked:
        return Walked(self._index(direction, cells), *self._plan(now))

    def facts(self, direction: Direction, cells: int, targets: Sequence[NodeId],
              p_fp: float, p_fn: float) -> WalkFacts:
        return self.tables.execution(self._index(direction, cells), targets, p_fp, p_fn)

    def _index(self, direction: Direction, cells: int) -> np.ndarray:
        walk = (np.empty if self.compiled.I else np.zeros)(cells, dtype=self._shares.dtype)
        for k in range(self.compiled.I):
            add_codes(walk, np.ascontiguousarray(direction(k + 1)), self._shares[k], k == 0)
        return walk

    def _plan(self, now: Conditions) -> Any:
        # A run asks again every loop: the plan is kept while its conditions hold.
        if self._kept is None or self._kept[0] != now:
            tables = self.tables
            masks, credit = tables.credit_sets
            self._kept = now, prepared(
                self._layout, thresholds(tables.survive, 1.0 - now.p_lost),
                thresholds(tables.detect_table(now.targets, now.p_fp, now.p_fn)), credit,
                masks)
        return self._kept[1]


#: Cells per block of :func:`add_codes`.
_BLOCK = 2048
#: Codes up to which :func:`add_codes` selects each code's share by comparisons.
_SELECTED = 16


def add_codes(walk: np.ndarray, code: np.ndarray, share: np.ndarray, first: bool) -> None:
    """``walk[c] += share[code[c]]`` (``=`` when ``first``, so that the index needs no
    zeroing): one intersection's share of the walk index, (code mod P_k) · W_k, looked up
    for every code the ``direction`` output can show. walk, code : (M,) unsigned."""
    _add_codes(walk, code, share, first, shares(len(walk), _BLOCK))


@shared
def _add_codes(walk, code, share, first, parts):  # pragma: no cover
    blocks = (len(walk) + _BLOCK - 1) // _BLOCK
    for f in numba.prange(parts):
        for blk in range(f * blocks // parts, (f + 1) * blocks // parts):
            lo, hi = blk * _BLOCK, (blk + 1) * _BLOCK
            _add_block(walk[lo:hi], code[lo:hi], share, first)


@jit()
def _add_block(walk, code, share, first):  # pragma: no cover
    # A short table is a pass per code, each a compare and a multiply that vectorize
    # (LLVM leaves the look-up scalar).
    if len(share) <= _SELECTED:
        if first:
            walk[:] = 0
        for v in range(len(share)):
            s, at = share[v], code.dtype.type(v)
            for c in range(len(walk)):
                walk[c] += s * (code[c] == at)
        return
    if first:
        for c in range(len(walk)):
            walk[c] = share[np.uint64(code[c])]
    else:
        for c in range(len(walk)):
            walk[c] += share[np.uint64(code[c])]
