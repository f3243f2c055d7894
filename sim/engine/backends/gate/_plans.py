"""The netlist as evaluation plans: one per protocol step, each the least the step needs.

A :class:`GatePlan` is arrays for the compiled kernel (:func:`~._kernels.evaluate`): the
gates to evaluate in order, and the flip-flops a clock edge then copies. A protocol step
drives only some inputs (a direction query its ``region``, a detection edge ``detect``
and ``credit``, an encounter the ``rx`` ports and ``listen``), and every other input is 0
throughout the step. So each step's plan is the netlist **partially evaluated** with
those inputs held at 0 (and the reset edge with ``rst`` at 1): constants are propagated
through the gates (AND with 0 is 0, AND with 1 is its other input, a MUX with a constant
select is one of its inputs, …), a gate whose output is a constant or one of its inputs
disappears and its readers read that net instead, and what is left is the fan-in cone of
the step's outputs. A flip-flop whose D input comes out as its own Q keeps its value and
is not copied. This is exact Boolean simplification: the plan computes, for every input the
step drives, exactly what the whole netlist computes, so a backend's result does not
change, only its cost: a detection edge is an OR and an AND per success bit, an encounter
the policy's multiplexers, a query with a fixed region reads the field's flip-flops.

Faulted nets (:class:`~._backend.StuckAt`) are never simplified through: their values are
forced, so a plan treats them as unknown and keeps their gates.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import NamedTuple

import numpy as np

from cellsynth.hdl import Netlist

__all__ = ["GatePlan", "Faults", "GATE_CODES", "WORD_OPS", "plan_of", "specialized", "extent"]

#: Gate kinds by their code in a plan.
GATE_CODES = {"NOT": 0, "AND": 1, "NAND": 2, "OR": 3, "NOR": 4, "XOR": 5, "XNOR": 6,
              "ANDNOT": 7, "ORNOT": 8, "MUX": 9}

#: Word operations each gate kind costs (MUX, S ? B : A, as A ^ ((A ^ B) & S)).
WORD_OPS = {"NOT": 1, "AND": 1, "NAND": 2, "OR": 1, "NOR": 2, "XOR": 1, "XNOR": 2,
            "ANDNOT": 2, "ORNOT": 2, "MUX": 3}


class GatePlan(NamedTuple):
    """Gates and a clock edge as the kernel runs them.

    kind, a, b, s, y : (G,) int64, each gate's code (:data:`GATE_CODES`), inputs (0 where
    unused) and output net, in evaluation order; fault_of : (G,) int64, the gate's row
    among the faulted nets (-1: none); d, q : (F,) int64, the clock edge's copies of D
    nets into Q nets (none: no clock edge); rows : the rows of lanes it touches (one past
    the highest).
    """

    kind: np.ndarray
    a: np.ndarray
    b: np.ndarray
    s: np.ndarray
    y: np.ndarray
    fault_of: np.ndarray
    d: np.ndarray
    q: np.ndarray
    rows: int = 2

    @property
    def gates(self) -> int:
        return len(self.kind)

    def without_clock(self) -> GatePlan:
        """The same gates with no clock edge."""
        return self._replace(d=self.d[:0], q=self.q[:0])


class Faults(NamedTuple):
    """Faulted nets as the kernel forces them: ``nets`` (F,) int64 and, per net and lane
    word, ``clear`` (F, W) the lanes kept and ``set`` (F, W) the lanes stuck at 1."""

    nets: np.ndarray
    clear: np.ndarray
    set: np.ndarray


def plan_of(gates: Iterable[tuple[str, tuple[int, ...], int]],
            flops: Iterable[tuple[int, int]] = (),
            faulted: Mapping[int, int] | None = None) -> GatePlan:
    """A :class:`GatePlan` of (kind, inputs, output) gates in evaluation order and (d, q)
    flip-flops, ``faulted`` mapping a net to its row among the faulted nets."""
    faulted = faulted or {}
    rows = [(GATE_CODES[k], *ins, *(0,) * (3 - len(ins)), out) for k, ins, out in gates]
    table = np.array(rows, dtype=np.int64).reshape(len(rows), 5).T.copy()
    fault_of = np.array([faulted.get(r[4], -1) for r in rows], dtype=np.int64)
    pairs = np.array(list(flops), dtype=np.int64).reshape(-1, 2)
    kind, a, b, s, y = table
    return GatePlan(kind, a, b, s, y, fault_of, pairs[:, 0].copy(), pairs[:, 1].copy(),
                    extent(table[1:], pairs))


def extent(*nets: np.ndarray) -> int:
    """One past the highest row of ``nets`` (arrays of rows), at least past the constants."""
    return max([2, *(int(n.max()) + 1 for n in nets if n.size)])


# A net's value while a plan is made: (net, inverted), the value of that net or its
# complement; the constants are nets 0 and 1, never inverted.
Value = tuple[int, bool]
_ZERO: Value = (0, False)
_ONE: Value = (1, False)


def _not(v: Value) -> Value:
    return (1 - v[0], False) if v[0] < 2 else (v[0], not v[1])


def specialized(netlist: Netlist, held: Mapping[int, int], outputs: Iterable[int],
                flops: bool, faulted: Mapping[int, int] | None = None,
                gates: Iterable[int] | None = None) -> tuple[GatePlan, dict[int, int]]:
    """The plan of a step that holds input nets ``held`` (net → 0 or 1) and needs nets
    ``outputs``, with a clock edge when ``flops`` (see the module docstring). Returns it
    and, for every output net, the net that holds its value after the plan runs (itself,
    another net, or a constant 0 or 1 net). ``gates``: the gates (indices in evaluation
    order) the outputs depend on, where known (their cone), else every gate is passed.

    A gate's value is a constant, a net, or a net's complement (so that ANDNOT(1, x) is
    NOT x, and NOT NOT x is x); a complement is made a NOT gate, into the net of the gate
    that first gave it, only where a kept gate or an output reads it.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.hdl import synthesized_netlist
    >>> n = synthesized_netlist(compile_maze(load_maze("circulatory"), reset="sync"))
    >>> held = {net: 0 for name in ("rx_valid", "listen", "rst") for net in n.inputs[name]}
    >>> plan, _ = specialized(n, held, [f.d for f in n.flops], flops=True)
    >>> plan.gates, len(plan.d)           # per success bit an AND and an OR; no policy copy
    (4, 2)
    """
    faulted = faulted or {}
    value: dict[int, Value] = {0: _ZERO, 1: _ONE}
    for net, v in held.items():
        if net not in faulted:
            value[net] = _ONE if v else _ZERO
    kept: list[tuple[str, tuple[int, ...], int]] = []
    negated: dict[int, int] = {}          # net x -> a net that holds NOT x, once made
    home: dict[int, int] = {}             # net x -> where NOT x is to be made

    def net_of(v: Value) -> int:
        """A net holding value ``v``: its own, or its complement made by a NOT gate."""
        x, inverted = v
        if not inverted:
            return x
        if x not in negated:
            negated[x] = home[x]
            kept.append(("NOT", (x,), home[x]))
        return negated[x]

    for g in range(len(netlist.gates)) if gates is None else gates:
        gate = netlist.gates[g]
        ins = tuple(value.get(x, (x, False)) for x in gate.inputs)
        out = None if gate.output in faulted else _simplified(gate.kind, ins)
        if out is None:
            kept.append((gate.kind, tuple(net_of(v) for v in ins), gate.output))
            value[gate.output] = (gate.output, False)
        else:
            if out[1]:
                home.setdefault(out[0], gate.output)
            value[gate.output] = out
    resolved = {net: net_of(value.get(net, (net, False))) for net in outputs}
    copies: list[tuple[int, int]] = []
    if flops:
        qs = {f.q for f in netlist.flops}
        for f in netlist.flops:
            d = value.get(f.d, (f.d, False))
            if d != (f.q, False):
                copies.append((net_of(d), f.q))
        # A D that is another flip-flop's Q would be copied after that Q changed: read the
        # D nets of the whole edge first (never so in the synthesized cells).
        if any(d in qs for d, _ in copies):
            raise ValueError("A flip-flop's D input is another flip-flop's Q")
        needed = {d for d, _ in copies} | set(resolved.values())
    else:
        needed = set(resolved.values())
    return plan_of(_cone(kept, needed), copies, faulted), resolved


def _cone(gates: list[tuple[str, tuple[int, ...], int]],
          needed: set[int]) -> list[tuple[str, tuple[int, ...], int]]:
    """The gates that ``needed`` depend on, in order."""
    needed, cone = set(needed), []
    for gate in reversed(gates):
        if gate[2] in needed:
            cone.append(gate)
            needed.update(gate[1])
    return cone[::-1]


def _simplified(kind: str, ins: tuple[Value, ...]) -> Value | None:
    """The value of a gate whose inputs have values ``ins`` where it is a constant, a net
    or a net's complement, else None (the gate stays)."""
    if kind == "NOT":
        return _not(ins[0])
    if kind == "MUX":                     # s ? b : a
        a, b, sel = ins
        if sel[0] < 2:
            return b if sel == _ONE else a
        return a if a == b else None
    p, q = ins
    if kind in ("NAND", "NOR", "XNOR"):
        inner = _simplified({"NAND": "AND", "NOR": "OR", "XNOR": "XOR"}[kind], ins)
        return None if inner is None else _not(inner)
    if kind == "ANDNOT":                  # p & ~q
        kind, q = "AND", _not(q)
    elif kind == "ORNOT":                 # p | ~q
        kind, q = "OR", _not(q)
    if p[0] >= 2 and q[0] < 2:
        p, q = q, p                       # a constant first, if any
    if kind == "AND":
        if p[0] < 2:
            return q if p == _ONE else _ZERO
        return p if p == q else (_ZERO if p == _not(q) else None)
    if kind == "OR":
        if p[0] < 2:
            return _ONE if p == _ONE else q
        return p if p == q else (_ONE if p == _not(q) else None)
    # XOR
    if p[0] < 2:
        return q if p == _ZERO else _not(q)
    return _ZERO if p == q else (_ONE if p == _not(q) else None)
