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

import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId, Walk, check_credit

from ._errors import ScenarioError
from ._state import StateLayout
from ._walker import Execution

__all__ = ["WalkTables", "walk_tables", "tables_for", "MAX_WALK_INDEX", "TABLE_POLICIES"]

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
                  p_fn: float) -> Execution:
        """The :class:`~._walker.Execution` of cells whose walk indices are ``walk``."""
        masks, index = self.credit_sets
        # np.take gathers rows several times faster than fancy indexing does.
        detect = np.take(self.detect_table(targets, p_fp, p_fn), walk, axis=0)
        return Execution(self.survive[walk], detect, np.take(index, walk, axis=0), masks)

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
