"""The same cell in two other policy encodings, to weigh bits against decode logic.

- :class:`PackedCell` stores the policy as one mixed-radix number
  N = Σ_k f_k · W_k with W_k = Π_{j>k} P_j, in ⌈log₂ Π P_i⌉ bits; field k is
  ⌊N / W_k⌋ mod P_k (so a word past Π P_i − 1, after an upset, still decodes
  to some branch). An encounter rebuilds N from the adopted and kept fields.
- :class:`OneHotCell` stores field k as P_k bits with bit c set for branch c.
  ``direction`` ORs together the codes of the set bits: exact for a one-hot
  field, and the cheapest encoder, at the price of an arbitrary branch for a
  corrupted word.

Ports are docs/cell.md's with the policy ports as wide as the encoding needs; the
success bits, ``direction`` and the encounter rule are unchanged. The paper's
:class:`Cell` stays the default everywhere; simulators use only it.
"""

from __future__ import annotations

import math
from typing import Any

from amaranth.hdl import Cat, Module, Mux, Value

from cellsynth.compiler import ENCODING_NAMES, CellsynthError, CompiledMaze

from ._cell import Cell

__all__ = ["PackedCell", "OneHotCell", "ENCODINGS", "make_cell"]


class PackedCell(Cell):
    """The cell with its policy packed into one mixed-radix word.

    >>> from cellsynth.compiler import compile_maze, parse_maze_json
    >>> import json
    >>> three = parse_maze_json(json.dumps({"start": "s", "nodes": [{"id": "s"}, {"id": "a"},
    ...     {"id": "b"}], "edges": [["s", "a"]] * 3 + [["a", "b"]] * 3 + [["b", "s"]] * 3}))
    >>> len(PackedCell(compile_maze(three)).policy)
    5
    """

    encoding = "packed"

    def weights(self) -> list[int]:
        """W_k = Π_{j>k} P_j, the place value of field k."""
        ps = [i.P for i in self.compiled.intersections]
        return [math.prod(ps[k + 1:]) for k in range(len(ps))]

    def layout(self) -> str:
        parts = [f"field {i.number} (node {i.node!r}, {i.P} branches) x {w}"
                 for i, w in zip(self.compiled.intersections, self.weights())]
        return "policy = " + " + ".join(parts) + "\nsuccess as in the paper's cell"

    def decode(self, word: Value, k: int) -> Value:
        inter = self.compiled.intersections[k - 1]
        value = word // self.weights()[k - 1] if self.weights()[k - 1] > 1 else word
        return (value % inter.P)[:inter.bits]

    def update_policy(self, m: Module, adopt: list[Any]) -> None:
        total = 0
        for k, (condition, weight) in enumerate(zip(adopt, self.weights()), start=1):
            total = total + Mux(condition, self.decode(self.rx.policy, k),
                                self.decode(self.policy, k)) * weight
        any_adopt = adopt[0]
        for condition in adopt[1:]:
            any_adopt = any_adopt | condition
        with m.If(any_adopt):
            m.d.sync += self.policy.eq(total)


class OneHotCell(Cell):
    """The cell with one flip-flop per branch.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> len(OneHotCell(compile_maze(load_maze("circulatory"))).policy)
    11
    """

    encoding = "one-hot"

    def _slice(self, k: int) -> tuple[int, int]:
        after = sum(i.P for i in self.compiled.intersections[k:])
        return after, after + self.compiled.intersections[k - 1].P

    def layout(self) -> str:
        lines = []
        for i in self.compiled.intersections:
            lo, hi = self._slice(i.number)
            lines.append(f"policy[{lo}:{hi}]  one-hot field {i.number} (node {i.node!r}, "
                         f"bit c = branch c)")
        return "\n".join(lines) + "\nsuccess as in the paper's cell"

    def field(self, word: Value, k: int) -> Value:
        lo, hi = self._slice(k)
        return word[lo:hi]

    def decode(self, word: Value, k: int) -> Value:
        inter = self.compiled.intersections[k - 1]
        hot = self.field(word, k)
        bits = []
        for j in range(inter.bits):
            codes = [c for c in range(inter.P) if (c >> j) & 1]
            bits.append(Cat(*(hot[c] for c in codes)).any())
        return Cat(*bits)


#: The cell generators by encoding name; ``fields`` (the paper's) is the default.
ENCODINGS: dict[str, type[Cell]] = dict(zip(ENCODING_NAMES, (Cell, PackedCell, OneHotCell)))


def make_cell(compiled: CompiledMaze, encoding: str = "fields") -> Cell:
    """The cell for ``compiled`` in the named encoding.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> make_cell(compile_maze(load_maze("four-path")), "one-hot").encoding
    'one-hot'
    """
    if encoding not in ENCODINGS:
        raise CellsynthError(f"Unknown encoding {encoding!r}; expected one of "
                             f"{', '.join(ENCODING_NAMES)}")
    if encoding == "packed" and compiled.rerandomize:
        raise CellsynthError("A cell that rerandomizes takes fresh codes field by field; the "
                             "packed encoding has no fields (use fields or one-hot)")
    return ENCODINGS[encoding](compiled)
