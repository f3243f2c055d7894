"""How far the netlist is from minimal: exact-synthesis lower bounds per output cone.

Every output of the cell's logic — each ``direction`` bit and each flip-flop's next
state — is a Boolean function of the few nets in its cone's support (ports and
register bits). For a function f of n inputs, SAT-based exact synthesis (the
encoding of Kojevnikov, Kulikov and Yaroslavtsev, as in Knuth's TAOCP 7.1.2) asks
whether r gates with two inputs each, of any of the 16 functions, compute f; the
least r for which the answer is yes is the cone's exact minimum.

Against the netlist: in its cone, every two-input gate counts 1, a MUX 3 (it is
three two-input gates), a NOT 0 (a two-input gate absorbs an inverter on its input
or output); any network of the library so rewritten is a two-input network, so
the exact minimum is a lower bound on the cone's gate equivalents, and the report
states the gap. Searches stop deterministically at a conflict budget
(:data:`CONFLICT_BUDGET` per SAT call) or at :data:`MAX_EXACT_INPUTS` inputs; where
one stops, every smaller r was proved impossible, so "at least r" still holds.
Cones share gates in the netlist, so the per-cone figures do not add up to the
netlist's size.
"""

from __future__ import annotations

import functools
import itertools
import json
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from cellsynth.compiler import cache_dir

from ._netlist import Netlist

__all__ = ["Cone", "output_cones", "exact_minimum", "exact_report", "essential_inputs",
           "MAX_EXACT_INPUTS", "CONFLICT_BUDGET"]

#: Cones with more support inputs are not searched.
MAX_EXACT_INPUTS = 7
#: Cones with more support inputs get no truth table, so not even the inputs' bound.
_TABLE_INPUTS = 16
#: SAT conflicts allowed per call (deterministic, unlike a time limit).
CONFLICT_BUDGET = 20_000
#: Two-input gate equivalents of each gate of the library.
_EQUIVALENTS = {"NOT": 0, "MUX": 3}


@dataclass(frozen=True)
class Cone:
    """One output of the logic: its name, support nets, gate count and truth table."""

    name: str
    support: tuple[int, ...]
    equivalents: int
    table: np.ndarray          # bool, row t = the support's bits of t, support[0] the LSB


def output_cones(netlist: Netlist) -> list[Cone]:
    """Every ``direction`` bit and flip-flop input as a :class:`Cone`."""
    driver = {g.output: g for g in netlist.gates}
    named = {q: f"{name}[{bit}]" for name, nets in netlist.registers.items()
             for bit, q in enumerate(nets)}
    outputs = [(f"direction[{b}]", net) for b, net in enumerate(netlist.outputs.get(
        "direction", ()))]
    outputs += [(f"next {named.get(f.q, f.q)}", f.d) for f in netlist.flops]
    order = {g.output: j for j, g in enumerate(netlist.gates)}
    return [_cone(name, net, driver, order) for name, net in outputs]


def _cone(name: str, net: int, driver: dict, order: dict[int, int]) -> Cone:
    gates, support, stack, seen = [], set(), [net], set()
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        if n in driver:
            gates.append(driver[n])
            stack.extend(driver[n].inputs)
        elif n > 1:                          # nets 0 and 1 are the constants
            support.add(n)
    inputs = tuple(sorted(support))
    size = sum(_EQUIVALENTS.get(g.kind, 1) for g in gates)
    if len(inputs) > _TABLE_INPUTS:               # no truth table: too many rows
        return Cone(name, inputs, size, np.zeros(0, bool))
    rows = 1 << len(inputs)
    values = {0: np.zeros(rows, bool), 1: np.ones(rows, bool)}
    for j, n in enumerate(inputs):
        values[n] = (np.arange(rows) >> j) & 1 == 1
    for gate in sorted(gates, key=lambda g: order[g.output]):   # the netlist's own order
        values[gate.output] = _evaluate(gate.kind, [values[i] for i in gate.inputs])
    return Cone(name, inputs, size, values[net])


def _evaluate(kind: str, ins: list[np.ndarray]) -> np.ndarray:
    a = ins[0]
    b = ins[1] if len(ins) > 1 else a
    return {"NOT": lambda: ~a, "AND": lambda: a & b, "NAND": lambda: ~(a & b),
            "OR": lambda: a | b, "NOR": lambda: ~(a | b), "XOR": lambda: a ^ b,
            "XNOR": lambda: ~(a ^ b), "ANDNOT": lambda: a & ~b, "ORNOT": lambda: a | ~b,
            "MUX": lambda: np.where(ins[2], b, a)}[kind]()


def exact_minimum(table: np.ndarray, most: int) -> tuple[int, bool]:
    """See :func:`_exact_minimum`; cones with the same truth table are searched once per
    process, and the answers kept in :func:`~cellsynth.compiler.cache_dir` (``exact.json``,
    keyed by the table, ``most`` and the budget) for the next."""
    key = f"{table.astype(np.uint8).tobytes().hex()}:{most}:{CONFLICT_BUDGET}"
    cache = _disk()
    if key not in cache:
        cache[key] = list(_exact_minimum(table.tobytes(), len(table), most))
        _save(cache)
    bound, exact = cache[key]
    return int(bound), bool(exact)


@functools.lru_cache(maxsize=1)
def _disk() -> dict[str, list]:
    path = cache_dir() / "exact.json"
    try:
        data = json.loads(path.read_text())
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _save(cache: dict[str, list]) -> None:
    path = cache_dir() / "exact.json"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        scratch = path.with_suffix(f".{os.getpid()}.tmp")
        scratch.write_text(json.dumps(cache, sort_keys=True))
        scratch.replace(path)                  # atomic: a reader sees the old or the new
    except OSError:
        pass                                   # a cache that cannot be written costs time only


@functools.lru_cache(maxsize=4096)
def _exact_minimum(key: bytes, rows: int, most: int) -> tuple[int, bool]:
    """(r, exact): the least number of two-input gates computing ``table`` found by trying
    r = 0, 1, …, ``most``; ``exact`` is false when a search hit the conflict budget or
    ``most`` was reached unsolved (r is then a lower bound: every smaller r is impossible).
    """
    from pysat.solvers import Solver

    table = np.frombuffer(key, dtype=bool, count=rows)
    n = int(np.log2(len(table)))
    if table.all() or not table.any():
        return 0, True
    columns = [(np.arange(len(table)) >> j) & 1 == 1 for j in range(n)]
    if any((table == c).all() for c in columns):
        return 0, True
    if any((table == ~c).all() for c in columns):
        return 1, True                        # one inverter, which a gate can be
    for r in range(1, most + 1):
        with Solver(name="cadical153") as solver:
            for clause in _clauses(table, n, r):
                solver.add_clause(clause)
            solver.conf_budget(CONFLICT_BUDGET)
            answer = solver.solve_limited()
        if answer is None:
            return r, False                   # unknown at r: every r' < r was impossible
        if answer:
            return r, True
    return most + 1, False


def _clauses(table: np.ndarray, n: int, r: int):
    """CNF: r gates after the n inputs, the last one the output, computing ``table``."""
    rows = len(table)
    counter = itertools.count(1)
    x = {(i, t): next(counter) for i in range(n, n + r) for t in range(rows)}
    f = {(i, p, q): next(counter) for i in range(n, n + r) for p in (0, 1) for q in (0, 1)}
    s = {(i, j, k): next(counter) for i in range(n, n + r) for j in range(i)
         for k in range(j + 1, i)}

    def value(node: int, t: int):
        """A literal for node's value on row t, or the constant itself for an input."""
        return bool(t >> node & 1) if node < n else x[(node, t)]
    for i in range(n, n + r):
        yield [s[(i, j, k)] for j in range(i) for k in range(j + 1, i)]
        for j in range(i):
            for k in range(j + 1, i):
                for t in range(rows):
                    for p, q in itertools.product((0, 1), repeat=2):
                        clause = [-s[(i, j, k)]]
                        skip = False
                        for node, want in ((j, p), (k, q)):
                            v = value(node, t)
                            if isinstance(v, bool):
                                if v != bool(want):
                                    skip = True     # this row never has that input value
                            else:
                                clause.append(-v if want else v)
                        if skip:
                            continue
                        out = x[(i, t)]
                        yield clause + [-out, f[(i, p, q)]]
                        yield clause + [out, -f[(i, p, q)]]
    last = n + r - 1
    for t in range(rows):
        yield [x[(last, t)] if table[t] else -x[(last, t)]]


def essential_inputs(table: np.ndarray) -> int:
    """How many inputs the function with truth table ``table`` (row t: input j is bit j of
    t) depends on: input j where flipping it changes some row.

    >>> t = np.arange(8)
    >>> essential_inputs(((t & 1) ^ (t >> 2 & 1)) == 1)      # x0 xor x2: x1 is no input
    2
    """
    rows = np.arange(len(table))
    return sum(bool((table != table[rows ^ (1 << j)]).any())
               for j in range(int(len(table)).bit_length() - 1))


def exact_report(netlist: Netlist) -> list[dict[str, Any]]:
    """Per output cone: support size, the inputs it depends on, the netlist's two-input
    gate equivalents, the lower bound, whether it is exact, the gap, and whether the cone
    is proved minimal (docs/cell.md).

    The bound is the larger of two proved ones: SAT's (every smaller gate count shown
    impossible) and the inputs' (a function of m inputs it depends on needs at least m − 1
    two-input gates, each gate joining two parts). Where it meets the netlist's own count,
    that count is the minimum, whatever SAT left open."""
    rows = []
    for cone in output_cones(netlist):
        row: dict[str, Any] = {"output": cone.name, "inputs": len(cone.support),
                               "netlist": cone.equivalents}
        if not len(cone.table):
            row.update(essential=None, bound=None, exact=False, gap=None, minimal=False)
            rows.append(row)
            continue
        essential = essential_inputs(cone.table)
        bound, exact = max(essential - 1, 0), False
        if len(cone.support) <= MAX_EXACT_INPUTS:
            found, exact = exact_minimum(cone.table, cone.equivalents)
            bound = max(bound, found)
        bound = min(bound, cone.equivalents)
        minimal = bound == cone.equivalents
        row.update(essential=essential, bound=bound, exact=exact or minimal,
                   gap=cone.equivalents - bound, minimal=minimal)
        rows.append(row)
    return rows
