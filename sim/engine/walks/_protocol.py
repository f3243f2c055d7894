"""How cells' ``direction`` outputs become their walks: the protocol of the three ways.

A cell's walk depends on its branch codes at the intersections it visits (each code
taken mod P at its node), so a run asks the cells' logic (:meth:`CellBackend.direction`)
and turns the answers into, per cell, a **walk index** into facts the draws read
(:class:`Walked`): every walk's survival, and per detection slot its detection threshold
and credit set. The three ways give the same facts to the bit:

- :class:`~._tables.TableWalks`: a small maze's every policy tabulated once;
- :class:`~._paths.PathWalks`: the compiler's listing of walks as a decision tree, each
  cell descending it, each walk walked once;
- :class:`~._nodes.NodeWalks`: every cell walked node by node (the walk index is the
  cell's own).

:func:`walks_for` chooses one (``walks = "auto"``: tables for small mazes, paths where the
compiler listed every walk, else nodes). Every probability p is handed on as its integer
threshold ⌈p·2^53⌉ (:func:`thresholds`): a uniform k·2^-53 is below p exactly when k is
below it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numba
import numpy as np

from cellsynth.compiler import NodeId

from .._jit import jit
from ..config._params import WALKS
from ..draws._cells import ExecutionPlan, plan_execution
from ..state._layout import StateLayout, state_dtype

__all__ = ["Walks", "Walked", "Conditions", "WalkFacts", "Direction", "thresholds",
           "prepared", "WALKS", "COMPILED_THRESHOLDS"]

#: A backend's ``direction``: every cell's code with ``region`` driven to an int (every
#: cell alike) or to one region a cell.
Direction = Callable[[np.ndarray | int], np.ndarray]


class Conditions(NamedTuple):
    """What a loop's walks are drawn against: its targets and probabilities."""

    targets: tuple[NodeId, ...]
    p_fp: float
    p_fn: float
    p_lost: float


class Walked(NamedTuple):
    """One loop's walks: cell c took walk ``walk[c]`` ((M,) unsigned), whose facts the
    ``plan`` holds as the draws read them; ``sets[s]`` is the table of credit sets a
    detection in slot s indexes ((K, S) bool, laid out as the success bits, row 0 the empty
    set), the rows no walk takes in that slot cleared, so that a backend sees which success
    bits a slot can set at all."""

    walk: np.ndarray
    plan: ExecutionPlan
    sets: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class WalkFacts:
    """Walks' facts as probabilities, one row a cell (the particle filter's view):
    ``survive`` (M,), ``detect`` (M, slots) and ``credit`` (M, slots) rows of ``masks``
    (K, I) bool, row 0 the empty set."""

    survive: np.ndarray
    detect: np.ndarray
    credit: np.ndarray
    masks: np.ndarray

    def credit_mask(self, slot: int) -> np.ndarray:
        """(M, I) bool: every cell's credit set in ``slot``."""
        return np.take(self.masks, self.credit[:, slot], axis=0)


class Walks(Protocol):
    """What a run asks of its way of walking (see the module docstring)."""

    #: ``tables``, ``paths`` or ``nodes``.
    kind: str
    #: Detection slots per walk.
    slots: int

    def walked(self, direction: Direction, cells: int, now: Conditions) -> Walked:
        """The walks of ``cells`` cells whose logic answers ``direction``."""
        ...

    def facts(self, direction: Direction, cells: int, targets: Sequence[NodeId],
              p_fp: float, p_fn: float) -> WalkFacts:
        """The same walks as probabilities, one row a cell."""
        ...


#: Probabilities from which :func:`thresholds` makes them in compiled code.
COMPILED_THRESHOLDS = 1 << 14


def thresholds(p: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Each probability p·scale as the integer threshold ⌈p·scale·2^53⌉ (uint64, in the
    memory order of ``p``). One compiled pass from :data:`COMPILED_THRESHOLDS` values on
    (on a small table numpy's start is the cheaper); the node walker writes its own, the
    same to the bit.

    >>> thresholds(np.array([0.0, 0.5, 1.0])).tolist() == [0, 1 << 52, 1 << 53]
    True
    """
    if p.size < COMPILED_THRESHOLDS:
        return np.ceil(p * scale * 2.0 ** 53).astype(np.uint64)
    fortran = not p.flags.c_contiguous
    p = np.asfortranarray(p, dtype=np.float64) if fortran else np.ascontiguousarray(
        p, dtype=np.float64)
    out = np.empty(p.shape, dtype=np.uint64, order="F" if fortran else "C")
    _ceil_scaled(p.reshape(-1, order="A"), float(scale), out.reshape(-1, order="A"))
    return out


@jit(parallel=True)
def _ceil_scaled(p, scale, out):  # pragma: no cover
    # (p·scale)·2^53 as numpy evaluates it, left to right: the same threshold to the bit.
    for i in numba.prange(len(p)):
        out[i] = np.uint64(np.ceil(p[i] * scale * 9007199254740992.0))


def prepared(layout: StateLayout, survive: np.ndarray, detect: np.ndarray,
             credit: np.ndarray, masks: np.ndarray
             ) -> tuple[ExecutionPlan, tuple[np.ndarray, ...]]:
    """The draws' plan of walks' thresholds ``survive`` (K,), ``detect`` (K, S) and credit
    rows ``credit`` (K, S) into ``masks`` (n, I) (the credit rows in their narrowest
    unsigned type, a byte a cell for most mazes), and each slot's table of the credit sets
    as success columns, the sets no walk takes there cleared (:class:`Walked`)."""
    sets = np.ascontiguousarray(layout.credit_columns(masks))
    narrow = credit.astype(state_dtype(max(1, int(len(sets) - 1).bit_length())))
    plan = plan_execution(survive, detect, narrow)
    tables: list[np.ndarray] = [sets] * credit.shape[1]
    if sets.size * len(plan.live) <= _TABLES:       # (else every slot reads the whole table)
        for slot in plan.live:
            taken = np.bincount(narrow[:, slot], minlength=len(sets)) > 0
            tables[slot] = np.where(taken[:, None], sets, False)
    return plan, tuple(tables)


#: Entries of the slots' tables of credit sets past which the slots share the one table.
_TABLES = 1 << 24
