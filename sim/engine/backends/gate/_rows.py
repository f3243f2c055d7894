"""A plan's nets moved onto as few rows of lanes as their lifetimes allow.

Without this, the gate backend holds a row of lanes for every net of the netlist, though
most nets are a gate's output that only later gates of the same plan read: their values
need not outlive the plan, and two nets whose lifetimes do not overlap can share a row.
:func:`packed` gives a plan's nets rows the way a compiler allocates registers, by one
linear scan over the plan's gates in evaluation order: the nets that outlive a plan (the
constants, the flip-flops, the step's input ports) keep the rows the caller fixes; every
other net takes the lowest free row when its gate writes it, and gives it back after the
last gate that reads it (a gate may write the row an input of its own frees: every kernel
reads a word's inputs before it writes that word's output).

Any order in which every gate follows the gates it reads computes the same values, and
the order decides how many nets live at once: the netlist's levels evaluate every gate of
a level before the next, so that a detection edge's AND per success bit all live until
the ORs after them. So the gates are first put in depth-first order from the nets the
plan is for (each D net, then each net read after the plan): each output's cone is
evaluated just before it is needed, as a compiler orders an expression tree's operations.
Then a flip-flop whose D net is a gate's output and whose Q no later gate reads takes its
next value in place: the gate writes the Q row itself, and the clock edge has one copy
fewer.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Mapping

import numpy as np

from ._plans import GatePlan, extent

__all__ = ["packed"]


def packed(plan: GatePlan, fixed: Mapping[int, int], first: int,
           keep: Iterable[int] = ()) -> tuple[GatePlan, dict[int, int]]:
    """``plan`` with its nets on rows: a net of ``fixed`` on its row there, every other on a
    row from ``first`` on, shared with nets whose lifetimes do not overlap its own; the nets
    of ``keep`` (read after the plan runs) and the clock edge's D nets live to the end.
    Returns the plan and every net's row. ``plan`` must have no faulted gates (a faulted
    net is forced on the plan's entry, so it outlives its gate).

    >>> from ._plans import plan_of
    >>> plan = plan_of([("NOT", (2,), 3), ("NOT", (3,), 4), ("AND", (3, 4), 5)])
    >>> rows, where = packed(plan, {0: 0, 1: 1, 2: 2}, 3, keep=[5])
    >>> rows.y.tolist(), where[5]            # nets 3 and 5 share a row; 4 another
    ([3, 4, 3], 3)
    """
    if (plan.fault_of >= 0).any():
        raise ValueError("A plan with faulted gates keeps a row a net")
    keep = [int(n) for n in keep]
    order = _depth_first(plan, [*(int(d) for d in plan.d), *keep])
    plan = plan._replace(kind=plan.kind[order], a=plan.a[order], b=plan.b[order],
                         s=plan.s[order], y=plan.y[order], fault_of=plan.fault_of[order])
    G, kept = len(plan.kind), set(keep)
    last = _last_reads(plan, kept)
    in_place = _in_place(plan, _writers(plan), last, kept)
    where = dict(fixed)
    free: list[int] = []
    top = first
    y = np.empty(G, dtype=np.int64)
    for g in range(G):
        for n in {int(plan.a[g]), int(plan.b[g]), int(plan.s[g])}:
            if n not in where:
                raise ValueError(f"Gate {g} reads net {n!r}, which nothing before it writes")
            if last[n] == g and n not in fixed:
                heapq.heappush(free, where[n])
        out = int(plan.y[g])
        if out in in_place:
            where[out] = fixed[in_place[out]]
        elif out not in fixed:
            if free:
                where[out] = heapq.heappop(free)
            else:
                where[out], top = top, top + 1
            if last.get(out, -1) <= g:          # no one reads it: its row is free again
                heapq.heappush(free, where[out])
        y[g] = where[out]
    rows = np.array([[where[int(n)] for n in column] for column in (plan.a, plan.b, plan.s)],
                    dtype=np.int64).reshape(3, G)
    copies = [(where[int(d)], fixed[int(q)]) for d, q in zip(plan.d, plan.q)
              if int(d) not in in_place]
    d, q = (np.array(c, dtype=np.int64) for c in zip(*copies)) if copies else (plan.d[:0],
                                                                                plan.q[:0])
    return plan._replace(a=rows[0].copy(), b=rows[1].copy(), s=rows[2].copy(), y=y,
                         d=d, q=q, rows=extent(rows, y, d, q)), where


def _depth_first(plan: GatePlan, roots: list[int]) -> np.ndarray:
    """The plan's gates in depth-first order from the nets ``roots``: each root's gate
    after the gates it reads, those not yet placed, the first input's first; gates no
    root needs after them, in their own order."""
    writer = _writers(plan)
    placed = np.zeros(len(plan.kind), dtype=bool)
    order: list[int] = []
    for root in roots:
        stack = [(writer[root], False)] if root in writer else []
        while stack:                     # (a stack, not recursion: cones can be deep)
            g, expanded = stack.pop()
            if placed[g]:
                continue
            if expanded:
                placed[g] = True
                order.append(g)
                continue
            stack.append((g, True))
            for n in (int(plan.s[g]), int(plan.b[g]), int(plan.a[g])):
                if n in writer and not placed[writer[n]]:
                    stack.append((writer[n], False))
    order.extend(np.flatnonzero(~placed).tolist())
    return np.array(order, dtype=np.int64)


def _last_reads(plan: GatePlan, kept: set[int]) -> dict[int, int]:
    """Every net's last reading gate (len(plan.kind): read after the plan)."""
    last: dict[int, int] = {}
    for g in range(len(plan.kind)):
        for column in (plan.a, plan.b, plan.s):
            last[int(column[g])] = g
    for n in (*kept, *(int(d) for d in plan.d)):
        last[n] = len(plan.kind)
    return last


def _writers(plan: GatePlan) -> dict[int, int]:
    """Each net a gate writes, to that gate's index."""
    return {int(out): g for g, out in enumerate(plan.y)}


def _in_place(plan: GatePlan, writer: dict[int, int], last: dict[int, int],
              kept: set[int]) -> dict[int, int]:
    """The D nets that can be written into their Q rows (D net → Q net): a gate's output
    (``writer``: net → gate) that feeds one flip-flop alone, read after the plan by nothing
    else, whose Q no gate after that one reads."""
    feeds: dict[int, int] = {}
    for d in plan.d:
        feeds[int(d)] = feeds.get(int(d), 0) + 1
    moves = {}
    for d, q in zip(plan.d, plan.q):
        d, q = int(d), int(q)
        g = writer.get(d)
        if g is not None and feeds[d] == 1 and d not in kept and last.get(q, -1) <= g:
            moves[d] = q
    return moves
