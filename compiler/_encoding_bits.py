"""Encodings of the policy compared: is the paper's Σ⌈log₂ P_i⌉ the least?

Three ways to store a policy, each with the same success bits (I, or one under the
``whole`` and ``teach`` rules; a timer's bits a field with one):

- ``fields`` (the paper's, the default): one binary field per intersection,
  w_i = ⌈log₂ P_i⌉ bits, so Σ w_i policy bits.
- ``packed``: the whole policy as one mixed-radix number in 0..Π P_i − 1, so
  ⌈log₂ Π P_i⌉ bits. Never more than ``fields``; fewer when several P_i are far
  from a power of two (three 3-way intersections: 5 bits, not 6), at the price
  of division-like decode logic to find a branch.
- ``one-hot``: one bit per branch, Σ P_i bits; decoding is a wire, and a
  single upset leaves an invalid (detectable) word.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._compile import CompiledMaze, field_bits
from ._errors import CellsynthError

__all__ = ["Encoding", "ENCODING_NAMES", "compare_encodings", "encoding_of", "packing_note"]

#: The policy encodings, the paper's first (the default everywhere).
ENCODING_NAMES = ("fields", "packed", "one-hot")


@dataclass(frozen=True)
class Encoding:
    """One way to store a cell's state: its name and bit counts."""

    name: str
    policy_bits: int
    success_bits: int

    @property
    def B(self) -> int:
        """Total state bits."""
        return self.policy_bits + self.success_bits


def compare_encodings(compiled: CompiledMaze) -> tuple[Encoding, Encoding, Encoding]:
    """The ``fields``, ``packed`` and ``one-hot`` encodings of ``compiled``'s policy.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> [(e.name, e.B) for e in compare_encodings(compile_maze(load_maze("circulatory")))]
    [('fields', 7), ('packed', 7), ('one-hot', 13)]
    """
    ps = [i.P for i in compiled.intersections]
    I = compiled.success_bits
    return (Encoding("fields", sum(field_bits(p) for p in ps), I),
            Encoding("packed", (math.prod(ps) - 1).bit_length(), I),
            Encoding("one-hot", sum(ps), I))


def encoding_of(compiled: CompiledMaze, name: str) -> Encoding:
    """The encoding called ``name`` (one of :data:`ENCODING_NAMES`) of ``compiled``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> encoding_of(compile_maze(load_maze("circulatory")), "one-hot").policy_bits
    11
    """
    if name not in ENCODING_NAMES:
        raise CellsynthError(f"Unknown encoding {name!r}; expected one of "
                             f"{', '.join(ENCODING_NAMES)}")
    return compare_encodings(compiled)[ENCODING_NAMES.index(name)]


def packing_note(compiled: CompiledMaze) -> str:
    """One sentence: does the packed encoding save bits over the paper's fields?"""
    fields, packed, _ = compare_encodings(compiled)
    saved = fields.B - packed.B
    if saved <= 0:
        return (f"Packing saves no bits: the paper's fields are already the least "
                f"({fields.B} bits).")
    return (f"Packing saves {saved} bit{'s' * (saved != 1)}: {packed.B} instead of "
            f"{fields.B}, at the cost of mixed-radix decode logic.")
