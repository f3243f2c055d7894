"""The cell's rule with success timers and fresh codes, for the model backend.

The model's compiled kernels of :mod:`._model` hold one success bit a field; a cell with a
timer (docs/cell.md, "The authors' features") holds a count of ⌈log₂(L + 1)⌉ bits a field,
and the model then keeps the counts themselves, ``counts`` (M, F) int64, beside the field
codes, and runs these functions. Each is the hardware's clock edge, for every cell at once
(the pairs of one encounter share no cell), and reads the success fields from before the
edge, as the cell does:

- a detection loads L into every field its credit sets;
- an encounter: field k is taken from the partner successful on it when one's own is
  not, or (``successful_listen``) when listening — under ``teach`` only where the two
  policies differ; with the charge, each field taken loads δ into its success field;
- a tick counts every field not at 0 down by one;
- home: a cell takes the given code for every field it is unsuccessful on (rerandomize).
"""

from __future__ import annotations

import numpy as np

from cellsynth.compiler import CompiledMaze

from .._jit import jit

__all__ = ["timer_decay", "timer_detect", "timer_encounter", "timer_tick", "timer_home"]


def timer_decay(counts: np.ndarray, clear: np.ndarray) -> None:
    """Clear the success fields set in ``clear``, (M, F) bool or (1, F) for every cell."""
    counts[np.broadcast_to(np.atleast_2d(np.asarray(clear, dtype=bool)), counts.shape)] = 0


def timer_detect(counts: np.ndarray, credit: np.ndarray, sets: np.ndarray, L: int) -> None:
    """Load L into the success fields of each cell's credit set, row ``credit[c]`` of
    ``sets`` (K, F) bool."""
    counts[np.asarray(sets, dtype=bool)[np.asarray(credit, dtype=np.int64)]] = L


def timer_tick(counts: np.ndarray) -> None:
    """Count every success field not at 0 down by one."""
    np.maximum(counts - 1, 0, out=counts)


def timer_home(fields: np.ndarray, counts: np.ndarray, columns: np.ndarray,
               cells: np.ndarray, codes: np.ndarray) -> None:
    """The cells ``cells`` take ``codes[i, k]`` (n, I) for every field k whose success
    field (column ``columns[k]``) is at 0."""
    cells = np.asarray(cells, dtype=np.int64)
    unsuccessful = counts[cells][:, columns] == 0
    fields[cells] = np.where(unsuccessful, np.asarray(codes), fields[cells]).astype(
        fields.dtype)


def timer_encounter(compiled: CompiledMaze, fields: np.ndarray, counts: np.ndarray,
                    columns: np.ndarray, a: np.ndarray, b: np.ndarray,
                    listen_a: np.ndarray) -> None:
    """Cells ``a[i]`` and ``b[i]`` meet, ``a[i]`` listening when ``listen_a[i]``, ``b[i]``
    when not (see the module docstring)."""
    if len(a):
        _pairs(fields, counts, columns, np.asarray(a), np.asarray(b),
               np.asarray(listen_a, dtype=np.bool_), compiled.successful_listen,
               compiled.rule == "teach", compiled.charge, compiled.charge_load,
               np.zeros((2, counts.shape[1]), dtype=np.bool_))


@jit()
def _pairs(fields, counts, columns, a, b, listen, successful_listen, teach, charge, load,
           charged):  # pragma: no cover
    # Pair by pair: every field's take from the counts before the pair met, then the
    # charge's loads (``charged`` (2, F) the scratch of the two cells' charged fields).
    I = fields.shape[1]
    for i in range(len(a)):
        x, y = a[i], b[i]
        lx = successful_listen and listen[i]
        ly = successful_listen and not listen[i]
        if teach:
            differ = False
            for k in range(I):
                differ |= fields[x, k] != fields[y, k]
            lx, ly = lx and differ, ly and differ
        for k in range(I):
            c = columns[k]
            sx, sy = counts[x, c] > 0, counts[y, c] > 0
            fx, fy = fields[x, k], fields[y, k]
            if sy and (not sx or lx):
                fields[x, k] = fy
                charged[0, c] = True
            if sx and (not sy or ly):
                fields[y, k] = fx
                charged[1, c] = True
        if charge:
            for c in range(counts.shape[1]):
                if charged[0, c]:
                    counts[x, c] = load
                if charged[1, c]:
                    counts[y, c] = load
        charged[:] = False
